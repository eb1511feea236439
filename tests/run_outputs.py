"""Helpers for the tests that stop or starve a real ``taichi-dem run`` process
(test_disk_faults.py, test_kill_outputs.py): the small case, starting the process,
waiting on what it writes, and the check that a run folder stays readable."""
import csv
import json
import subprocess
import sys
import time
from pathlib import Path

import tomli_w

from builders import generated_case

WAIT_LIMIT = 300.0  # s: a guard against a hung process, never a pass condition
TABLES = ("diagnostics.csv", "indices.csv")
SPHERES = 46


def case_file(folder: Path, soak: float = 1.0, checkpoint_interval: float = 0.0, **output) -> Path:
    """The 46-sphere bed of test_checkpoint.py, as a case file in ``folder``."""
    case = generated_case(counts=(40, 6), soak=soak, output=0.1)
    case["output"].update(checkpoint_interval=checkpoint_interval, **output)
    path = folder / "case.toml"
    path.write_text(tomli_w.dumps(case))
    return path


def run_command(case: Path, out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "taichi_dem", "run", str(case), "--out", str(out), "--no-progress", *extra]


def start(command: list[str], **popen) -> subprocess.Popen:
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **popen)


def finish(process: subprocess.Popen) -> tuple[int, str]:
    _, err = process.communicate(timeout=WAIT_LIMIT)
    return process.returncode, err


def listed_frames(out: Path) -> int:
    """How many frames particles.pvd lists now (0 before the first)."""
    pvd = out / "particles.pvd"
    try:
        return pvd.read_text().count("<DataSet")
    except (FileNotFoundError, UnicodeDecodeError):
        return 0


def wait_for_frames(out: Path, count: int, process: subprocess.Popen) -> None:
    """Until particles.pvd lists ``count`` frames; fails if the process ends first."""
    deadline = time.monotonic() + WAIT_LIMIT
    while time.monotonic() < deadline:
        if listed_frames(out) >= count:
            return
        assert process.poll() is None, f"the run ended before frame {count}: {process.stderr.read()}"
        time.sleep(0.005)
    raise AssertionError(f"no frame {count} within the wait limit")


def one_error_line(err: str) -> str:
    """The run's stderr holds no traceback and its last line is the error; returns it."""
    assert "Traceback" not in err and "Logging error" not in err, err
    lines = [line for line in err.splitlines() if line.strip() and not line.startswith("[Taichi]")]
    assert lines and lines[-1].startswith("taichi-dem run: error: "), err
    return lines[-1]


def assert_readable(out: Path, analyze_into: Path, cut_row: str | None = None, spheres: int = SPHERES) -> int:
    """What a stopped run left in ``out`` reads back whole: run.json (if any) parses,
    every frame particles.pvd lists opens with VTK's reader and holds every sphere and
    array, each CSV table's lines are whole rows (no partial last line), and
    ``taichi-dem analyze`` reads the folder once it lists a frame.  ``cut_row``: the
    table a kill cut inside the write of a row (one write(2) per row: only a kill
    inside that system call does this); its partial last line is not read as a row.
    ``spheres``: how many each frame holds.  Returns the number of frames listed."""
    from taichi_dem.cli import main
    from taichi_dem.io.run_folder import read_csv
    from taichi_dem.io.vtk_series import POINT_ARRAYS, read_pvd

    if (out / "run.json").exists():
        assert isinstance(json.loads((out / "run.json").read_text()), dict)
    frames = read_pvd(out / "particles.pvd") if (out / "particles.pvd").exists() else []
    for _, frame in frames:
        assert_whole_frame(frame, POINT_ARRAYS, spheres)
    for table in TABLES:
        path = out / table
        if not path.exists():
            continue
        text = path.read_text()
        if cut_row is not None and Path(cut_row).resolve() == path.resolve():
            assert not text.endswith("\n")
            text = text[:text.rfind("\n") + 1]
        assert text == "" or text.endswith("\n"), f"{table} ends in a partial line: {text[-80:]!r}"
        rows = list(csv.reader(text.splitlines()))
        assert all(len(row) == len(rows[0]) for row in rows), table
        if len(rows) > 1:
            assert len(read_csv(path)["t"]) == len(rows) - 1
    if frames:
        assert main(["analyze", str(out), "--out", str(analyze_into)]) == 0
        assert len(read_csv(analyze_into)["t"]) == len(frames)
    return len(frames)


def assert_whole_frame(path: Path, arrays, spheres: int = SPHERES) -> None:
    """``path`` is whole (it ends with its closing tag, which VTK's reader does not
    need) and VTK's XML reader opens it without an error and finds every sphere."""
    import vtk

    assert path.read_bytes().rstrip().endswith(b"</VTKFile>"), f"{path} is cut short"

    reader = vtk.vtkXMLPolyDataReader()
    reader.SetFileName(str(path))
    errors = _ErrorObserver()
    reader.AddObserver("ErrorEvent", errors)
    reader.GetExecutive().AddObserver("ErrorEvent", errors)
    reader.Update()
    assert not errors.messages, (path, errors.messages)
    poly = reader.GetOutput()
    assert poly.GetNumberOfPoints() == spheres, path
    data = poly.GetPointData()
    for name in arrays:
        assert data.GetArray(name) is not None and data.GetArray(name).GetNumberOfTuples() == spheres, (path, name)


class _ErrorObserver:
    def __init__(self):
        self.messages = []

    def __call__(self, caller, event, data=None):
        self.messages.append(str(event))
