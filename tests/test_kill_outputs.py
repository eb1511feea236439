"""A run killed with SIGKILL at any moment leaves a folder that reads back whole: run.json
parses, every frame particles.pvd lists opens with VTK's reader, the CSV tables hold
whole rows, ``taichi-dem analyze`` reads it, and ``--resume`` continues it.

Moments: after a number of frames is seen on disk (a real ``taichi-dem run`` killed from
outside, then resumed and killed again), and inside the run's writes themselves: a
child that runs the same command line kills itself in the middle of its n-th write
(half the bytes written) or just before its n-th rename, so that the kill lands where a
file is half written, whatever the machine's speed."""
import json
import signal
import sys

import pytest

from run_outputs import (assert_readable, case_file, finish, listed_frames, run_command, start,
                         wait_for_frames)

# Runs the command line given after it, killing itself at its N-th os.write (after half
# the bytes: "write") or just before its N-th os.replace ("rename"); it first names the
# file on stderr.  The run folder's files are written through os.write and os.replace
# (taichi_dem.io.atomic); nothing else in the run calls them.
KILLER = r"""
import os, signal, sys
mode, n = sys.argv[1], int(sys.argv[2])
calls = [0]
real_write, real_replace = os.write, os.replace

def die(what):
    sys.stderr.write(f"killed inside {mode} {n}: {what}\n")
    sys.stderr.flush()
    os.kill(os.getpid(), signal.SIGKILL)

def write(fd, data):
    calls[0] += mode == "write"
    if calls[0] == n:
        real_write(fd, bytes(data)[: max(1, len(data) // 2)])
        die(os.readlink(f"/proc/self/fd/{fd}"))
    return real_write(fd, data)

def replace(src, dst, **kw):
    calls[0] += mode == "rename"
    if calls[0] == n:
        die(str(dst))
    return real_replace(src, dst, **kw)

os.write, os.replace = write, replace
from taichi_dem.cli import main
sys.exit(main(sys.argv[3:]))
"""


def killed_inside(mode: str, n: int, case, out) -> str:
    """Run the case, killed inside its n-th write or rename; returns the file it hit."""
    command = [sys.executable, "-c", KILLER, mode, str(n)] + run_command(case, out)[3:]
    code, err = finish(start(command))
    assert code == -signal.SIGKILL, f"the run ended before its {mode} {n}: {err}"
    return err.rsplit("killed inside ", 1)[1].split(": ", 1)[1].strip()


# Which write the n-th is, on the 46-sphere bed with checkpoints off: 2 run.json, 3
# case.toml, 4-7 the preparation frames and their .pvd, 8 box.vtp, then per output a
# frame, particles.pvd, a diagnostics row, an indices row and run.json (9-13, 14-18, ...).
SLOW = pytest.mark.slow


@pytest.mark.parametrize("mode,n", [("write", 2), ("write", 9), ("write", 11), ("write", 23), ("rename", 15),
                                    pytest.param("write", 4, marks=SLOW), pytest.param("write", 14, marks=SLOW),
                                    pytest.param("write", 17, marks=SLOW), pytest.param("write", 20, marks=SLOW),
                                    pytest.param("rename", 6, marks=SLOW)])
def test_a_kill_inside_a_write_leaves_every_file_readable(tmp_path, mode, n):
    case = case_file(tmp_path, soak=0.3)
    out = tmp_path / "run"
    hit = killed_inside(mode, n, case, out)
    table_cut = mode == "write" and hit.endswith(".csv")
    assert_readable(out, tmp_path / "analyzed.csv", cut_row=hit if table_cut else None)
    if (out / "run.json").exists():
        assert json.loads((out / "run.json").read_text())["status"] == "running"  # read as "stale": pid gone


def test_a_run_killed_after_each_of_several_frames_stays_readable_and_resumes(tmp_path):
    """Killed after 2, 4 and 6 frames are listed (resumed from its checkpoint each time),
    then resumed to the end."""
    case = case_file(tmp_path, soak=1.0, checkpoint_interval=0.001)
    out = tmp_path / "run"
    seen = []
    for count in (2, 4, 6):
        process = start(run_command(case, out, *(["--resume"] if seen else [])))
        wait_for_frames(out, count, process)
        process.send_signal(signal.SIGKILL)
        code, err = finish(process)
        assert code == -signal.SIGKILL, err
        seen.append(assert_readable(out, tmp_path / f"analyzed_{count}.csv"))
        assert seen[-1] >= count
    code, err = finish(start(run_command(case, out, "--resume")))
    assert code == 0, err
    assert assert_readable(out, tmp_path / "analyzed.csv") == listed_frames(out) == 11
    assert json.loads((out / "run.json").read_text())["status"] == "complete"
