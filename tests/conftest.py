"""Shared fixtures: Taichi initialised once on the CPU arch (f64) for the session, and
``mode``: each execution path of the step, for the tests that must hold on both."""
import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))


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
