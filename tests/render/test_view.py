"""``taichi-dem view``: a clear error without a display; under Xvfb (skipped when it is
not installed: apt-get install xvfb) the window opens and its screenshot shows the bed."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from taichi_dem.cli import main

from test_html_export import species_pixel_count

XVFB = shutil.which("Xvfb")


def test_no_display_is_a_clear_error(bed_run, monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    assert main(["view", str(bed_run)]) == 2
    err = capsys.readouterr().err
    assert "no display" in err and "export-html" in err


def test_not_a_run_folder_is_checked_first(not_a_run, monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    assert main(["view", str(not_a_run)]) == 2
    assert "not a taichi_dem run folder" in capsys.readouterr().err


@pytest.fixture
def xvfb_display():
    read_fd, write_fd = os.pipe()
    proc = subprocess.Popen([XVFB, "-displayfd", str(write_fd), "-screen", "0", "1280x1024x24", "-nolisten", "tcp"],
                            pass_fds=(write_fd,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write_fd)
    with os.fdopen(read_fd) as fh:
        number = fh.readline().strip()
    try:
        yield f":{number}"
    finally:
        proc.terminate()
        proc.wait(timeout=10)


@pytest.mark.skipif(XVFB is None, reason="needs Xvfb (apt-get install xvfb)")
def test_window_under_xvfb_shows_the_bed(bed_run, xvfb_display, tmp_path):
    shot = tmp_path / "window.png"
    env = dict(os.environ, DISPLAY=xvfb_display)
    env.pop("VTK_DEFAULT_OPENGL_WINDOW", None)
    done = subprocess.run([sys.executable, "-m", "taichi_dem.cli", "view", str(bed_run), "--screenshot", str(shot)],
                          env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    image = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    assert image.shape == (900, 1200, 3)
    assert image.std() > 10, "window screenshot is blank"
    assert species_pixel_count(image, 0) > 5000 and species_pixel_count(image, 1) > 5000
