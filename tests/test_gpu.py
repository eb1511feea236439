"""The GPU arch against closed forms and against the CPU (marker ``gpu``: run with
``python -m pytest -m gpu``; docs/gpu.md).

Taichi runs one arch per process, and this session's is the CPU (conftest.py). So
the GPU's half runs in one subprocess for the module (DEVICE_SCRIPT): the elastic
Hertz pair impact of test_impacts.py, and the parity bed soaked there (its walls carry
the wall contacts), both in parallel mode, the one a GPU runs; the CPU reference of the
parity bed runs here while it works. Before anything, a subprocess
asks Taichi for arch=gpu (taichi_dem.devices.probe_gpu): where it finds none, or
crashes trying, every test here skips with the probe's answer as the reason.

TAICHI_DEM_GPU_TEST_ARCH names the arch of the subprocess: ``gpu`` (default), or a
Taichi arch such as ``cuda``; ``cpu:N`` runs it on the CPU with N threads, to check
these tests and their comparisons on a machine without a GPU (the parity test then
compares two CPU runs with different thread counts).
"""
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import taichi_dem
from builders import SAP, brute_force_pairs, explicit_case, sphere
from test_impacts import check_elastic_impact

pytestmark = pytest.mark.gpu

ARCH_ENV = "TAICHI_DEM_GPU_TEST_ARCH"
DEVICE_TIMEOUT_S = 600
# The parity bed: enough spheres that the CPU's parallel loops split over its
# threads (Taichi's CPU backend runs a short loop on one thread, and then the order of
# the atomic sums never changes), few enough steps that round-off, which granular
# contacts amplify, stays far below what any error in the physics would give.
PARITY_SPHERES = 1200
PARITY_STEPS = 300
FINE_RADIUS = 1e-3
# Largest difference allowed between the CPU and GPU beds after PARITY_STEPS, relative
# to the fine radius (positions and radii) or to the largest value on the CPU (speeds,
# spins).  Derivation in docs/gpu.md ("The parity bound"): it is set orders of
# magnitude above round-off amplified over the run (a different order of the atomic
# sums, and a perturbation of every position, velocity and spin by several ulp at every
# step, both measured on the CPU), and orders below the difference a relative change of
# 1e-6 in one contact parameter makes over the same steps.
PARITY_BOUND = 1e-7


def device_arch() -> tuple[str, int | None]:
    """(arch, CPU threads or None) of the subprocess, from TAICHI_DEM_GPU_TEST_ARCH."""
    arch, _, threads = os.environ.get(ARCH_ENV, "gpu").partition(":")
    return arch, int(threads) if threads else None


def parity_case(mode: str = "parallel"):
    """PARITY_SPHERES SAP spheres (a fifth of them 2 mm, the rest 1 mm), at rest at a
    solid fraction of 0.2 in a box walled on five sides, falling under gravity while
    they swell fast (1.5 x diameter, rate 5 /s): within PARITY_STEPS steps most of them
    touch a neighbour or a wall, and their lists are rebuilt many times."""
    from taichi_dem.packing import random_positions

    rng = np.random.default_rng(11)
    coarse = rng.random(PARITY_SPHERES) < 0.2
    radii = np.where(coarse, 2 * FINE_RADIUS, FINE_RADIUS)
    side = 0.04
    height = np.sum(4 / 3 * np.pi * radii ** 3) / 0.2 / side ** 2
    x = random_positions(radii, [0.0, 0.0, 0.0], [side, side, height], rng)
    particles = [sphere(p, species="coarse" if c else "fine") for p, c in zip(x, coarse)]
    swelling = {"law": "exponential", "rate": 5.0, "diameter_ratio": 1.5}
    species = [{"name": "fine", "material": "m", "radius": FINE_RADIUS, "swelling": swelling},
               {"name": "coarse", "material": "m", "radius": 2 * FINE_RADIUS, "swelling": swelling}]
    case = explicit_case(particles, material=SAP, species=species, gravity=(0.0, 0.0, -9.81))
    case["box"] = {"lower": [0.0, 0.0, 0.0], "upper": [side, side, 2 * height],
                   "walls": ["x-", "x+", "y-", "y+", "z-"]}
    return taichi_dem.load_case(case, overrides=[f"execution.mode={mode}"])


def soak_parity_bed(arch: str = "cpu") -> dict:
    """The parity bed after PARITY_STEPS soaking steps: id-ordered x, v, omega, radius
    (lists), the pairs in contact, the largest distance a sphere moved, and the
    engine's mode."""
    sim = taichi_dem.Simulation(parity_case(), arch=arch)
    start = sim.particles()["x"]
    sim.step(PARITY_STEPS)
    p = sim.particles()
    out = {k: p[k].tolist() for k in ("x", "v", "omega", "radius")}
    out["contacts"] = len(brute_force_pairs(p["x"], p["radius"], 0.0))
    out["largest_travel"] = float(np.linalg.norm(p["x"] - start, axis=1).max())
    out["mode"] = sim.engine.mode
    sim.close()
    return out


def differences(reference: dict, other: dict) -> dict:
    """Largest difference per quantity: positions and radii over the fine radius,
    velocities and spins over their largest magnitude in the reference."""
    out = {}
    for key in ("x", "radius", "v", "omega"):
        a, b = np.asarray(reference[key]), np.asarray(other[key])
        scale = FINE_RADIUS if key in ("x", "radius") else float(np.abs(a).max())
        out[key] = float(np.abs(a - b).max() / scale)
    return out


DEVICE_SCRIPT = textwrap.dedent("""
    import json, sys
    sys.path.insert(0, {tests!r})
    import taichi as ti
    from taichi_dem.runtime import ensure_taichi
    import test_gpu, test_impacts

    arch, threads = test_gpu.device_arch()
    ensure_taichi(arch, threads=threads)
    out = {{"taichi_arch": ti.lang.impl.current_cfg().arch.name,
           "pair": test_impacts.elastic_pair_impact(arch, mode="parallel"), "parity": test_gpu.soak_parity_bed(arch)}}
    with open({result!r}, "w") as f:
        json.dump(out, f)
""")


@pytest.fixture(scope="module", autouse=True)
def device():
    """Skip the module where the arch asked for is not there."""
    arch, _ = device_arch()
    if arch != "cpu":
        from taichi_dem.devices import probe_gpu

        probe = probe_gpu(arch)
        if not probe.available:
            pytest.skip(f"no GPU arch: {probe.reason}")
    return arch


@pytest.fixture(scope="module")
def runs(device, tmp_path_factory):
    """(device side's results, the CPU reference of the parity bed)."""
    result = tmp_path_factory.mktemp("gpu") / "device.json"
    script = DEVICE_SCRIPT.format(tests=str(Path(__file__).parent), result=str(result))
    with subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          text=True) as child:
        try:
            reference = soak_parity_bed()  # on this session's CPU while the device works
            output, _ = child.communicate(timeout=DEVICE_TIMEOUT_S)
        except BaseException:
            child.kill()
            raise
    assert child.returncode == 0, f"the {device} side failed:\n{output[-3000:]}"
    return json.loads(result.read_text()), reference


def test_the_device_side_ran_where_it_was_asked(runs, device):
    ran_on = runs[0]["taichi_arch"]
    if device == "cpu":
        assert ran_on in ("x64", "arm64")
    else:
        assert ran_on not in ("x64", "arm64"), f"asked for {device}, Taichi ran on {ran_on}"


def test_elastic_pair_impact_on_the_device_matches_hertz(runs, record_property):
    figures = runs[0]["pair"]
    for key, value in figures.items():
        record_property(f"pair_{key}", value)
    check_elastic_impact(figures)


def test_parity_bed_on_the_device_matches_the_cpu(runs, record_property):
    device_bed, reference = runs[0]["parity"], runs[1]
    assert device_bed["mode"] == reference["mode"] == "parallel"
    # The bed must have done something for the comparison to mean anything: more
    # contacts than spheres, and spheres that moved by several fine radii.
    assert reference["contacts"] > PARITY_SPHERES
    assert reference["largest_travel"] > 3 * FINE_RADIUS
    found = differences(reference, device_bed)
    for key, value in found.items():
        record_property(f"parity_{key}", value)
    record_property("parity_contacts_cpu", reference["contacts"])
    record_property("parity_contacts_device", device_bed["contacts"])
    assert all(value < PARITY_BOUND for value in found.values()), (
        f"device against CPU after {PARITY_STEPS} steps (bound {PARITY_BOUND:g}): {found}")
