"""Shared fixtures: Taichi initialised once on the CPU arch (f64) for the session."""
import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))


@pytest.fixture(scope="session", autouse=True)
def taichi_cpu():
    from taichi_dem.runtime import ensure_taichi

    ensure_taichi("cpu")
    yield
