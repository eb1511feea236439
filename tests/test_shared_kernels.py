"""Cases of one shape share their compiled kernels (sizing.py, "shared sizes").

Taichi keys a compiled kernel by its IR, which names every field's shape and every
number a kernel holds as a constant.  The engine keeps the case's numbers (box,
materials, gravity, radii, swelling, skin, capacity) in fields and allocates its
fields in shared sizes, so a run of a case whose numbers all differ from an earlier
run's, but whose shape is the same (species count, grid layout, walls, contact
options, sizes in the same bracket), finds every kernel in the cache.  Each run is
a fresh process on one cache folder, as the runs of a study are.
"""
import os
import subprocess
import sys

import tomli_w

from builders import SAP, WALL, generated_case


def first_case() -> dict:
    case = generated_case(counts=(40, 6), radii=(2e-3, 4e-3), box=(0.03, 0.03, 0.2), soak=0.1, output=0.05)
    case["contact"] = {"grid": "dense", "neighbour_capacity": 40}
    case["output"]["checkpoint_interval"] = 1e-3  # a checkpoint at every output
    return case


def other_numbers() -> dict:
    """Every number of first_case changed, its shape kept."""
    case = generated_case(counts=(55, 9), radii=(1.5e-3, 3.5e-3), box=(0.025, 0.028, 0.15), soak=0.08,
                          output=0.04)
    case["seed"] = 11
    case["gravity"] = [0.0, 0.0, -6.0]
    case["materials"] = {"sap": {**SAP, "youngs_modulus": 8e4, "density": 1300.0, "friction": 0.2,
                                 "restitution": 0.6},
                         "wall": {**WALL, "youngs_modulus": 1e7, "friction": 0.15}}
    for species, rate in zip(case["species"], (0.004, 0.006)):
        species["swelling"].update(rate=rate, diameter_ratio=4.0)
    case["contact"] = {"grid": "dense", "neighbour_capacity": 60, "skin_fraction": 0.5}
    case["output"]["checkpoint_interval"] = 1e-3
    return case


def test_a_case_of_the_same_shape_compiles_nothing_and_another_shape_compiles(tmp_path):
    cache = tmp_path / "cache"
    env = {**os.environ, "TAICHI_DEM_CACHE": str(cache)}

    def run(name: str, case: dict) -> set:
        """The kernels a run of ``case`` added to the cache."""
        before = {p.name for p in cache.glob("*.tic")}
        path = tmp_path / f"{name}.toml"
        path.write_text(tomli_w.dumps({**case, "name": name}))
        # one thread, as a study's runs: an automatic team would follow the idle cores,
        # and the team's size is compile-time
        done = subprocess.run([sys.executable, "-m", "taichi_dem", "run", str(path), "--out", str(tmp_path / name),
                               "--no-progress", "--threads", "1"], env=env, capture_output=True, text=True,
                              timeout=600)
        assert done.returncode == 0, done.stderr[-3000:]
        return {p.name for p in cache.glob("*.tic")} - before

    compiled_first = run("first", first_case())
    assert len(compiled_first) > 10
    assert run("other_numbers", other_numbers()) == set()
    # a contact option is compile-time: the control that the count sees compilation
    increment = first_case()
    increment["contact"]["tangential"] = "increment"
    assert len(run("increment", increment)) > 0


def test_the_studys_cases_are_one_shape():
    """Every case of the study's matrix runs on one grid layout with the same
    allocated sizes, species count and walls, so that a study on an empty cache
    compiles one set of kernels (the run above shows that such cases share them)."""
    from taichi_dem import sizing
    from taichi_dem.catalog import resolve_case
    from taichi_dem.config import estimate_work, load_case
    from taichi_dem.study.matrix import cases_by_group

    shapes = {}
    for specs in cases_by_group().values():
        for spec in specs:
            case = load_case(resolve_case(spec.name))
            work = estimate_work(case)
            shapes[spec.name] = (work.grid_layout, sizing.sphere_slots(work.spheres),
                                 sizing.list_slots(work.neighbour_capacity, work.spheres),
                                 sizing.cell_slots(work.grid_layout, work.grid_cells, work.spheres),
                                 len(case.species), tuple(case.box.walls), case.contact.tangential,
                                 case.contact.clip_normal_force, case.contact.skip_far_walls,
                                 case.execution.precision, case.execution.mode)
    assert len(shapes) == 21
    walls = ("x-", "x+", "y-", "y+", "z-", "z+")
    assert set(shapes.values()) == {("dense", 4096, 256, 65536, 2, walls, "history", False, True, "f64", "auto")}
