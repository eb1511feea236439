"""Shared fixtures: Taichi initialised once on the CPU arch (f64) for the session, and
``mode``: each execution path of the step, for the tests that must hold on both.

The suite compiles a kernel for each engine it builds (a kernel's cache key names the
fields it reads, and each engine has fields of its own) and runs each briefly, so it
compiles them quickly (runtime.COMPILE_ENV "quick": Taichi's advanced IR passes
off), here and in the processes it starts; ``TAICHI_DEM_COMPILE=optimised`` in the
environment runs it on the kernels a user runs.  test_compile_modes.py checks that
the two agree."""
import os
import sys

import pytest

from taichi_dem.runtime import COMPILE_ENV  # imports no Taichi; ensure_taichi reads the variable

sys.path.insert(0, os.path.dirname(__file__))
os.environ.setdefault(COMPILE_ENV, "quick")


@pytest.fixture(autouse=True)
def one_idle_core_beside_the_other_test_processes():
    """The suite runs one process per core (pytest-xdist, pyproject.toml), so an
    engine's team (execution.workers = 0: one worker per idle core) would share its
    cores with another test process and stall at its barriers; a test process counts
    one idle core.  Tests of teams ask for their workers."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        from taichi_dem import arguments

        arguments._idle["cores"] = 1
    yield


@pytest.fixture(scope="session", autouse=True)
def taichi_cpu():
    from taichi_dem.runtime import ensure_taichi

    ensure_taichi("cpu")
    yield


@pytest.fixture(params=["fused", "parallel"])
def mode(request):
    """The step's execution mode (engine.py): a test that takes it runs on both paths,
    the fused one (the CPU's default) and the parallel one (a GPU's)."""
    return request.param
