"""The self-contained HTML viewer: no network reference, frames and species in the
header, and a headless-Chromium screenshot that shows the spheres (skipped without
Chromium: apt-get install chromium)."""
from __future__ import annotations

import json
import re
import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

from taichi_dem.cli import main
from taichi_dem.errors import UserError
from taichi_dem.render import html_export, palette

from render_runs import random_bed, write_run_folder

CHROMIUM = next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome")
                 if shutil.which(n)), None)


def header_of(page: str) -> dict:
    match = re.search(r'<script id="header" type="application/json">(.*?)</script>', page, re.S)
    return json.loads(match.group(1))


def test_page_is_self_contained(bed_run):
    out = html_export.export_html(bed_run)
    page = out.read_text()
    assert out == bed_run / "view.html"
    assert not re.search(r"(https?:)?//[a-z0-9.-]+\.[a-z]{2,}/", page, re.I), "no network reference"
    assert "<script src" not in page and "<link" not in page
    header = header_of(page)
    assert header["times"] == [0.0, 1.0, 2.0] and header["counts"] == [200, 200, 200]
    assert [s["name"] for s in header["species"]] == ["fine", "coarse"]


def test_encoding_round_trips_within_display_precision():
    snap = random_bed(300, seed=4)
    box = {"lower": [0, 0, 0], "upper": [0.1, 0.1, 0.1]}
    lower, extent = html_export.quantisation_range(box, snap)
    unit = float(snap["radius"].max())
    data = html_export.encode_frame(snap, lower, extent, unit)
    n = len(snap["x"])
    assert len(data) == html_export.BYTES_PER_SPHERE * n
    q = np.frombuffer(data[: 6 * n], "<u2").reshape(n, 3)
    r = np.frombuffer(data[6 * n: 8 * n], "<f2").astype(float) * unit
    s = np.frombuffer(data[8 * n:], np.uint8)
    np.testing.assert_allclose(lower + q / 65535 * extent, snap["x"], atol=extent.max() / 65535)
    np.testing.assert_allclose(r, snap["radius"], rtol=1e-3)
    np.testing.assert_array_equal(s, snap["species"])


def test_frame_picking_and_budget(tmp_path):
    assert html_export.pick_frames(5, 60) == [0, 1, 2, 3, 4]
    picks = html_export.pick_frames(101, 5)
    assert picks[0] == 0 and picks[-1] == 100 and len(picks) == 5
    with pytest.raises(UserError):
        html_export.pick_frames(3, 0)
    frames = [(float(t), random_bed(100, seed=t)) for t in range(6)]
    run = write_run_folder(tmp_path / "six", frames, indices=False)
    out = html_export.export_html(run, out=tmp_path / "small.html", max_bytes=100 * 9 * 3)
    assert len(header_of(out.read_text())["times"]) == 3


def test_command_and_bad_folder(bed_run, not_a_run, tmp_path, capsys):
    assert main(["export-html", str(bed_run), "--out", str(tmp_path / "v.html")]) == 0
    assert (tmp_path / "v.html").is_file()
    assert main(["export-html", str(not_a_run)]) == 2
    assert "not a taichi_dem run folder" in capsys.readouterr().err


def screenshot(page, png, query=""):
    subprocess.run([CHROMIUM, "--headless=new", "--no-sandbox", "--use-angle=swiftshader",
                    "--enable-unsafe-swiftshader", "--window-size=640,480", "--hide-scrollbars",
                    "--virtual-time-budget=2000", f"--screenshot={png}", page.as_uri() + query],
                   check=True, capture_output=True, timeout=60)
    return np.asarray(Image.open(png).convert("RGB")).astype(int)


def species_pixel_count(image, species):
    """Pixels whose colour is the species colour times a lighting factor."""
    expected = np.array(palette.species_rgb(species)) * 255
    flat = image.reshape(-1, 3).astype(float)
    norms = np.linalg.norm(flat, axis=1) + 1e-9
    cosine = flat @ expected / (norms * np.linalg.norm(expected))
    return int(((cosine > 0.995) & (norms > 0.3 * np.linalg.norm(expected))).sum())


@pytest.mark.skipif(CHROMIUM is None, reason="needs Chromium (apt-get install chromium)")
def test_headless_chromium_shows_the_spheres(two_sphere_run, tmp_path):
    page = html_export.export_html(two_sphere_run)
    last = screenshot(page, tmp_path / "last.png")
    first = screenshot(page, tmp_path / "first.png", "?frame=1")
    assert last.shape == (480, 640, 3)
    assert last.std() > 10, "screenshot is blank"
    for image in (first, last):
        assert species_pixel_count(image, 0) > 500
        assert species_pixel_count(image, 1) > 2000
    # the coarse sphere grows 20 % between frame 1 and the last: about 1.44 x the area
    ratio = species_pixel_count(last, 1) / species_pixel_count(first, 1)
    assert 1.25 < ratio < 1.65
