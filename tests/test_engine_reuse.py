"""An engine takes over another case of its shape (engine.Engine.take_case) exactly
as an engine built for that case would run it, and refuses a case of another shape.

A run server (batch/task.py) runs a batch's runs one after another on one engine, so
that a run of a shape already compiled in the process loads no kernel again; these
tests hold it to the fresh engine, bit for bit."""
import numpy as np

from builders import SAP, generated_case
from taichi_dem.config import load_case
from taichi_dem.simulation import Simulation

STATE_KEYS = ("x", "v", "omega", "radius", "mass", "f")


def first() -> dict:
    case = generated_case(counts=(40, 6), radii=(2e-3, 4e-3), box=(0.03, 0.03, 0.2), soak=0.1, output=0.05)
    case["contact"] = {"grid": "dense", "neighbour_capacity": 40}
    return case


def second() -> dict:
    """Every number of ``first`` changed, its shape kept (as test_shared_kernels.py)."""
    case = generated_case(counts=(55, 9), radii=(1.5e-3, 3.5e-3), box=(0.025, 0.028, 0.15), soak=0.1, output=0.05)
    case["seed"] = 11
    case["gravity"] = [0.0, 0.0, -6.0]
    case["materials"]["sap"] = {**SAP, "youngs_modulus": 8e4, "density": 1300.0, "friction": 0.2,
                                "restitution": 0.6}
    for species, rate in zip(case["species"], (0.004, 0.006)):
        species["swelling"].update(rate=rate, diameter_ratio=4.0)
    case["contact"] = {"grid": "dense", "neighbour_capacity": 60, "skin_fraction": 0.5}
    return case


def prepared_and_soaked(simulation: Simulation, steps: int = 150) -> dict:
    simulation.prepare()
    simulation.step(steps)
    state = simulation.particles()
    pairs, springs = simulation.engine.pairs()
    return {**{k: state[k] for k in STATE_KEYS}, "pairs": pairs, "springs": springs,
            "rebuilds": int(simulation.engine.grid.rebuild_count[None])}


def test_a_taken_engine_runs_a_case_bit_for_bit_as_a_new_one():
    earlier = Simulation(load_case(first()))
    prepared_and_soaked(earlier)  # lists, springs, counters and swelling all used
    engine = earlier.engine
    taken = Simulation(load_case(second()), engine=engine)
    assert taken.engine is engine
    reused = prepared_and_soaked(taken)
    fresh = prepared_and_soaked(Simulation(load_case(second())))
    assert reused["rebuilds"] == fresh["rebuilds"] > 1
    assert len(fresh["pairs"]) > 50
    for key in (*STATE_KEYS, "pairs", "springs"):
        np.testing.assert_array_equal(reused[key], fresh[key], err_msg=key)


def shape_changes() -> dict:
    """A case of ``first``'s numbers but another shape, by what differs."""
    changes = {}
    for change in ("walls", "tangential", "species", "layout", "list_bracket", "slots"):
        other = first()
        if change == "walls":
            other["box"]["walls"] = ["x-", "x+", "y-", "y+", "z-"]
        elif change == "tangential":
            other["contact"]["tangential"] = "increment"
        elif change == "species":
            other["species"] = other["species"][:1]
        elif change == "layout":
            other["contact"]["grid"] = "hashed"
        elif change == "list_bracket":
            other["contact"]["neighbour_capacity"] = 4000  # above the shared bracket of 256 entries
        elif change == "slots":
            other["species"][0].update(count=5000, radius=5e-4)  # past 4096 sphere slots
        changes[change] = load_case(other)
    return changes


def test_a_case_of_another_shape_is_refused_and_the_engine_kept():
    from taichi_dem.engine import Engine

    base = load_case(first())
    engine = Engine(base, base.particle_count())
    for change, case in shape_changes().items():
        assert engine.shape_for(case, case.particle_count()) != engine.shape, change
        assert not engine.take_case(case, case.particle_count()), change
        assert engine.case is base and engine.state.count == base.particle_count(), change
    other_numbers = load_case(second())
    assert engine.take_case(other_numbers, other_numbers.particle_count())
    assert engine.case is other_numbers and engine.state.count == other_numbers.particle_count()
