"""Fixtures of the render tests: synthetic run folders (see render_runs.py)."""
from __future__ import annotations

import pytest

from render_runs import random_bed, snapshot, write_run_folder


@pytest.fixture
def two_sphere_run(tmp_path):
    """Two spheres, species 0 (r 10 mm) and 1 (r 20 mm), in a 0.1 m box; two frames,
    the second with the spheres grown 20 %."""
    x = [[0.03, 0.05, 0.02], [0.07, 0.05, 0.05]]
    frames = [(-0.5, snapshot(x, [0.01, 0.02], [0, 1])),
              (0.0, snapshot(x, [0.01, 0.02], [0, 1])),
              (2.0, snapshot(x, [0.012, 0.024], [0, 1]))]
    return write_run_folder(tmp_path / "two_spheres", frames)


@pytest.fixture
def bed_run(tmp_path):
    """A small random bed (200 spheres) with three soaking frames."""
    frames = [(float(t), random_bed(200, seed=1, height=0.3 + 0.1 * t)) for t in range(3)]
    return write_run_folder(tmp_path / "bed", frames, case_name="random_bed")


@pytest.fixture
def not_a_run(tmp_path):
    d = tmp_path / "not_a_run"
    d.mkdir()
    (d / "hello.txt").write_text("nothing here")
    return d
