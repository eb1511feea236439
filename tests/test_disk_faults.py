"""Disk faults end a run with one line naming the path, exit status 2, run.json marked
"failed" with that line where run.json can still be written, and nothing half
written: a real ``taichi-dem run`` process on the 46-sphere bed, writing into a file,
under a file, onto a read-only file system, and onto a disk that fills up (a file-size
limit, RLIMIT_FSIZE, in the child: writes then fail with EFBIG; and a small tmpfs:
ENOSPC)."""
import json
import resource
import shutil
import signal
import subprocess
from pathlib import Path

import pytest

from run_outputs import assert_readable, case_file, finish, one_error_line, run_command, start


def file_size_limit(limit: int):
    """A child's pre-exec hook: files may not grow beyond ``limit`` bytes, and a write
    past it fails with EFBIG instead of killing the process with SIGXFSZ."""
    def apply():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return apply


def assert_failed_cleanly(out: Path, code: int, err: str, tmp_path: Path) -> str:
    """Exit 2 with one line naming a file of the folder; run.json (if it could be
    written) "failed" with that line; no .tmp left; what was written reads back."""
    assert code == 2, err
    line = one_error_line(err)
    assert str(out) in line, line
    meta_path = out / "run.json"
    if meta_path.exists():
        meta = json.loads(meta_path.read_text())
        if meta["status"] != "running":  # "running": the run.json write that failed was the first
            assert meta["status"] == "failed" and line.endswith(meta["message"]), (meta, line)
    assert not list(out.rglob("*.tmp")), list(out.rglob("*.tmp"))
    assert_readable(out, tmp_path / "analyzed.csv")
    return line


@pytest.mark.parametrize("limit", [1000, 5000, 20000])
def test_a_write_past_the_file_size_limit_is_one_line_and_leaves_whole_files(tmp_path, limit):
    """1000 bytes: run.json's first write fails; 5000: the first frame; 20000: the first
    checkpoint, after frames and rows were written."""
    case = case_file(tmp_path, checkpoint_interval=0.001)
    out = tmp_path / "run"
    code, err = finish(start(run_command(case, out), preexec_fn=file_size_limit(limit)))
    line = assert_failed_cleanly(out, code, err, tmp_path)
    assert "File too large" in line and "ulimit -f" in line
    if limit == 20000:
        assert "checkpoint.npz" in line and (out / "particles.pvd").exists()


def _mount_namespace_works(tmp_path: Path) -> bool:
    if shutil.which("unshare") is None:
        return False
    probe = tmp_path / "probe"
    probe.mkdir()
    done = subprocess.run(["unshare", "-m", "sh", "-c", f"mount -t tmpfs -o ro tmpfs {probe}"],
                          capture_output=True)
    return done.returncode == 0


def run_on_tmpfs(tmp_path: Path, options: str, *extra: str) -> tuple[int, str, Path]:
    """Run the case into a tmpfs mounted with ``options`` in a private mount namespace
    (works as root, where chmod does not stop writes); the folder is copied out before
    the namespace ends.  Returns (exit status, stderr, the copy)."""
    if not _mount_namespace_works(tmp_path):
        pytest.skip("no private mount namespace here (unshare -m needs root or CAP_SYS_ADMIN)")
    case = case_file(tmp_path, *extra)
    mount, copy = tmp_path / "mount", tmp_path / "copy"
    mount.mkdir()
    command = " ".join(f"'{part}'" for part in run_command(case, mount / "run"))
    script = (f"mount -t tmpfs -o {options} tmpfs {mount} || exit 99; {command}; code=$?; "
              f"[ -d {mount}/run ] && cp -a {mount}/run {copy}; exit $code")
    code, err = finish(start(["unshare", "-m", "sh", "-c", script]))
    assert code != 99, err
    return code, err, copy


def test_a_read_only_file_system_is_one_line(tmp_path):
    code, err, _ = run_on_tmpfs(tmp_path, "ro")
    assert code == 2, err
    line = one_error_line(err)
    assert "Read-only file system" in line and str(tmp_path / "mount" / "run") in line


def test_a_disk_that_fills_up_mid_run_is_one_line_and_leaves_whole_files(tmp_path):
    """A 120 KiB tmpfs: the frames (9 kB each, 3 pages) fill it within the soak."""
    code, err, copy = run_on_tmpfs(tmp_path, "size=120k")
    assert code == 2, err
    line = one_error_line(err)
    assert "No space left on device" in line and "free space" in line
    meta = json.loads((copy / "run.json").read_text())
    assert meta["status"] in ("failed", "running"), meta
    assert not list(copy.rglob("*.tmp")), list(copy.rglob("*.tmp"))
    assert assert_readable(copy, tmp_path / "analyzed.csv") >= 1  # it failed after frames were written


@pytest.mark.parametrize("where", ["a file", "under a file"])
def test_out_that_is_a_file_or_under_a_file_is_one_line(tmp_path, capsys, where):
    from taichi_dem.cli import main

    blocker = tmp_path / "blocker"
    blocker.write_text("not a folder")
    out = blocker if where == "a file" else blocker / "run"
    assert main(["run", str(case_file(tmp_path)), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and str(blocker) in err and "Traceback" not in err


def test_run_log_lines_a_full_disk_refuses_are_dropped_without_a_traceback(tmp_path, capsys):
    import errno
    import logging

    from taichi_dem.simulation import _open_log

    handler = _open_log(tmp_path / "run.log")
    logger = logging.getLogger("taichi_dem")

    def full_disk():
        raise OSError(errno.ENOSPC, "No space left on device")

    handler.stream.flush = full_disk
    try:
        logger.info("a line the disk has no room for")
    finally:
        logger.removeHandler(handler)
        handler.close()  # flushes again: must not raise either
    assert capsys.readouterr().err == ""
