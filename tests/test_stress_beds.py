"""Beds that stress the engine end with a result or with one line, and what they wrote
stays readable (issue 12): a size ratio 6 bed, whose coarse spheres touch a hundred
fine ones and outgrow a neighbour capacity sized for its start (the run stops naming
contact.neighbour_capacity and continues from its checkpoint with a larger one), and
a bed that swells until it fills its closed box (stopped with a message that says so).
Real ``taichi-dem run`` processes; slow (about a minute each on 2 cores)."""
import json
from pathlib import Path

import pytest
import tomli_w

from builders import generated_case
from run_outputs import assert_readable, finish, one_error_line, run_command, start

pytestmark = pytest.mark.slow


def size_ratio_6_case(folder: Path) -> Path:
    """400 fine spheres (r = 1 mm) and 3 coarse ones (r = 6 mm), swelling fast (k =
    0.05 /s: 2.8 x the diameter in 2 s)."""
    case = generated_case(counts=(400, 3), radii=(1e-3, 6e-3), box=(0.03, 0.03, 0.12), soak=2.0, output=0.5)
    for species in case["species"]:
        species["swelling"]["rate"] = 0.05
    case["output"]["checkpoint_interval"] = 0.001
    path = folder / "sr6.toml"
    path.write_text(tomli_w.dumps(case))
    return path


def filling_case(folder: Path) -> Path:
    """70 spheres in a closed 3 cm cube (a top wall) swelling 6.18-fold in diameter at
    k = 0.05 /s: their volume passes the box's within the first second."""
    case = generated_case(counts=(60, 10), radii=(2e-3, 4e-3), box=(0.03, 0.03, 0.03), soak=3.0, output=0.25)
    case["box"]["walls"] = ["x-", "x+", "y-", "y+", "z-", "z+"]
    for species in case["species"]:
        species["swelling"]["rate"] = 0.05
    path = folder / "fill.toml"
    path.write_text(tomli_w.dumps(case))
    return path


def most_neighbours(frame: dict) -> int:
    """The most spheres touching one sphere of a frame."""
    import numpy as np

    x, r = frame["x"], frame["radius"]
    distance = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2)
    touching = distance < r[:, None] + r[None, :]
    np.fill_diagonal(touching, False)
    return int(touching.sum(axis=1).max())


def test_a_size_ratio_6_bed_outgrows_its_lists_stops_in_one_line_and_continues_with_larger_ones(tmp_path):
    from taichi_dem.io.run_folder import RunFolder

    case = size_ratio_6_case(tmp_path)
    out = tmp_path / "run"
    code, err = finish(start(run_command(case, out, "--set", "contact.neighbour_capacity=60")))
    assert code == 2, err
    line = one_error_line(err)
    assert "contact.neighbour_capacity" in line and "--resume" in line, line
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "failed" and line.endswith(meta["message"])
    written = assert_readable(out, tmp_path / "analyzed_stopped.csv", spheres=403)
    assert 1 <= written < 5
    code, err = finish(start(run_command(case, out, "--resume", "--set", "contact.neighbour_capacity=400")))
    assert code == 0, err
    assert json.loads((out / "run.json").read_text())["status"] == "complete"
    assert assert_readable(out, tmp_path / "analyzed.csv", spheres=403) == 5
    assert most_neighbours(RunFolder(out).load_frame(-1)) > 60  # what the first lists could not hold


def test_a_bed_that_fills_its_closed_box_stops_with_one_line_that_says_so(tmp_path):
    out = tmp_path / "run"
    code, err = finish(start(run_command(filling_case(tmp_path), out)))
    assert code == 2, err
    line = one_error_line(err)
    assert "the bed has filled its box" in line and "z+" in line, line
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "failed" and line.endswith(meta["message"])
    assert assert_readable(out, tmp_path / "analyzed.csv", spheres=70) >= 4
