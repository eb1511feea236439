"""Both sides of the measured time-step boundary (docs/stability.md)."""
import pytest

import taichi_dem
from builders import SAP, WALL, explicit_case, sphere
from taichi_dem.config import Material, rayleigh_time

R = 2e-3
TR = rayleigh_time(R, Material(**SAP))


def wall_impact(fraction, speed=0.1, precision="f64"):
    """Rebound speed over impact speed (f32 needs its own process: test_precision.py)."""
    case = explicit_case([sphere((0, 0, -0.05 + 1.0001 * R), v=(0, 0, -speed))], material=SAP, wall_material=WALL,
                         walls=["z-"], box=0.05, time={"step": fraction * TR, "allow_above_rayleigh": True},
                         execution={"precision": precision})
    sim = taichi_dem.Simulation(taichi_dem.load_case(case))
    sim.step(int(0.06 / sim.dt))  # several contact times
    return sim.particles()["v"][0, 2] / speed


def test_default_fraction_of_the_rayleigh_time_is_accurate_for_slow_impacts():
    assert wall_impact(0.2) == pytest.approx(0.5, rel=0.02)


def test_above_the_boundary_an_impact_gains_energy():
    assert wall_impact(0.7) > 1.0  # rebounds faster than it came: energy created


# The study's SR 2 bed (benchmarks/bed_accuracy.py): 0.4 T_R soaks the full 20 s, 0.5 T_R
# blows up (NaN) within the first half second.  Both sides, for 1 s of soaking, from the
# same bed settled at the default step.
@pytest.fixture(scope="module")
def settled_sr2_bed(tmp_path_factory):
    from pathlib import Path

    case = taichi_dem.load_case(Path(__file__).parents[1] / "cases" / "mixed_sr2.toml",
                                overrides=["output.vtk=false", "output.renders=false", "output.plots=false"])
    sim = taichi_dem.Simulation(case)
    sim.prepare()
    path = tmp_path_factory.mktemp("bed") / "bed.csv"
    sim.save_bed(path)
    sim.close()
    return path


def soak_sr2(bed, fraction, tmp_path):
    from pathlib import Path

    case = taichi_dem.load_case(Path(__file__).parents[1] / "cases" / "mixed_sr2.toml", overrides=[
        "preparation.method=explicit", f"preparation.file={bed}", f"time.rayleigh_fraction={fraction}",
        "time.soak=1.0", "output.vtk=false", "output.renders=false", "output.plots=false"])
    sim = taichi_dem.Simulation(case)
    try:
        sim.run(tmp_path / f"f{fraction}", progress=False)
    finally:
        sim.close()


@pytest.mark.slow  # the study's bed settled and soaked: a long run
def test_sr2_bed_soaks_quietly_just_below_its_boundary(settled_sr2_bed, tmp_path):
    soak_sr2(settled_sr2_bed, 0.4, tmp_path)


@pytest.mark.slow  # the study's bed settled and soaked: a long run
def test_sr2_bed_blows_up_just_above_its_boundary(settled_sr2_bed, tmp_path):
    from taichi_dem.errors import StabilityError

    with pytest.raises(StabilityError, match="non-finite|left the box|overlap reached|kinetic energy"):
        soak_sr2(settled_sr2_bed, 0.5, tmp_path)
