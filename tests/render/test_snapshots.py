"""Snapshot renders: a known two-sphere scene has its spheres where and as large as
the camera says, in the species colours, with nothing clipped."""
from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from taichi_dem.errors import UserError
from taichi_dem.io.run_folder import RunFolder
from taichi_dem.render import palette, snapshots

from render_runs import random_bed, snapshot, write_run_folder

SIZE = (400, 300)
CENTRES = np.array([[0.03, 0.05, 0.02], [0.07, 0.05, 0.05]])
RADII = np.array([0.01, 0.02])
WHITE = np.array([255, 255, 255])


def load(path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGB")).astype(int)


def ring(centre_px, radius_px, fraction, count=12):
    """Pixel (col, row) integer positions at ``fraction`` of the radius around a centre."""
    angles = np.linspace(0, 2 * np.pi, count, endpoint=False)
    cols = centre_px[0] + fraction * radius_px * np.cos(angles)
    rows = centre_px[1] + fraction * radius_px * np.sin(angles)
    return np.stack([cols, rows], axis=1).astype(int)


def assert_species_colour(pixel, species):
    """Shaded sphere pixel: the species colour times a lighting factor."""
    expected = np.array(palette.species_rgb(species)) * 255
    cosine = pixel @ expected / (np.linalg.norm(pixel) * np.linalg.norm(expected))
    brightness = np.linalg.norm(pixel) / np.linalg.norm(expected)
    assert cosine > 0.99, (pixel, expected)
    assert 0.6 < brightness < 1.15, (pixel, expected)


def test_front_camera_matches_hand_projection():
    framing = snapshots.frame_bounds([snapshot(CENTRES, RADII, [0, 1])],
                                     {"lower": [0, 0, 0], "upper": [0.1, 0.1, 0.1]})
    assert framing.bounds == (0, 0.1, 0, 0.1, 0, 0.1)
    camera = snapshots.frame_camera(framing.bounds, "front", SIZE)
    # 0.1 m box in a 4:3 picture: height limits; half height 0.05 m x margin 1.2.
    assert camera.parallel_scale == pytest.approx(0.06)
    assert camera.pixels_per_metre == pytest.approx(2500.0)
    px = camera.world_to_pixel(CENTRES)
    np.testing.assert_allclose(px, [[150, 225], [250, 150]])


def test_two_spheres_front_view_positions_sizes_colours(two_sphere_run, tmp_path):
    out = snapshots.render_frame(two_sphere_run, 1, tmp_path / "front.png", view="front", size=SIZE)
    image = load(out)
    assert image.shape == (SIZE[1], SIZE[0], 3)
    run = RunFolder(two_sphere_run)
    snap = run.load_frame(1)
    camera = snapshots.frame_camera(snapshots.frame_bounds([snap], run.meta["box"]).bounds, "front", SIZE)
    centres = camera.world_to_pixel(CENTRES)
    for species, (centre, radius) in enumerate(zip(centres, RADII * camera.pixels_per_metre)):
        for col, row in ring(centre, radius, 0.4):
            assert_species_colour(image[row, col], species)
        for col, row in ring(centre, radius, 0.9):          # still sphere near the rim
            assert np.abs(image[row, col] - WHITE).max() > 60
        for col, row in ring(centre, radius + 3, 1.0, count=24):   # background just outside
            assert (image[row, col] == WHITE).all(), (species, col, row, image[row, col])


def test_nothing_clipped_and_border_is_background(two_sphere_run, tmp_path):
    for view in snapshots.VIEWS:
        image = load(snapshots.render_frame(two_sphere_run, -1, tmp_path / f"{view}.png", view=view, size=SIZE))
        border = np.concatenate([image[:2].reshape(-1, 3), image[-2:].reshape(-1, 3),
                                 image[:, :2].reshape(-1, 3), image[:, -2:].reshape(-1, 3)])
        assert (border == WHITE).all(), view
        run = RunFolder(two_sphere_run)
        snap = run.load_frame(-1)
        camera = snapshots.frame_camera(snapshots.frame_bounds([snap], run.meta["box"]).bounds, view, SIZE)
        px = camera.world_to_pixel(snap["x"])
        r_px = snap["radius"] * camera.pixels_per_metre
        assert (px[:, 0] - r_px > 0).all() and (px[:, 0] + r_px < SIZE[0]).all()
        assert (px[:, 1] - r_px > 0).all() and (px[:, 1] + r_px < SIZE[1]).all()
        # The sphere centres are drawn in their species colours in every view.
        for species, ((col, row), radius) in enumerate(zip(px, r_px)):
            assert_species_colour(image[int(row), int(col + 0.45 * radius)], species)


def test_defaults_pair_is_at_one_scale_and_shows_growth(two_sphere_run):
    paths = snapshots.render_defaults(two_sphere_run, size=SIZE)
    assert [p.name for p in paths] == ["initial.png", "final.png", "initial_final.png"]
    pair = load(paths[2])
    assert pair.shape == (SIZE[1], 2 * SIZE[0] + 8, 3)
    left, right = pair[:, :SIZE[0]], pair[:, -SIZE[0]:]
    run = RunFolder(two_sphere_run)
    # initial = first frame with t >= 0 (frame 1, not the preparation frame 0)
    snaps = [run.load_frame(1), run.load_frame(2)]
    camera = snapshots.frame_camera(snapshots.frame_bounds(snaps, run.meta["box"]).bounds, "front", SIZE)
    for centre, radius in zip(camera.world_to_pixel(CENTRES), RADII * camera.pixels_per_metre):
        # 1.1 r0: outside the initial sphere, inside the final one (grown 20 %).
        for col, row in ring(centre, radius, 1.1):
            assert (left[row, col] == WHITE).all()
            assert np.abs(right[row, col] - WHITE).max() > 60


def bed_rows(image) -> tuple[int, int]:
    """First and last picture rows holding a species colour (the spheres), left of the
    legend (which starts at 70 % of the width)."""
    image = image[:, :int(0.68 * image.shape[1])]
    rows = set()
    for species in (0, 1):
        colour = np.array(palette.species_rgb(species)) * 255
        cosine = image @ colour / (np.linalg.norm(image, axis=2) * np.linalg.norm(colour) + 1e-9)
        brightness = np.linalg.norm(image, axis=2) / np.linalg.norm(colour)
        rows |= set(np.nonzero(((cosine > 0.99) & (brightness > 0.5) & (brightness < 1.2)).sum(axis=1) > 3)[0])
    return min(rows), max(rows)


def test_initial_and_final_are_each_framed_on_their_own_bed(tmp_path):
    # A settled bed a fifth of the swollen one's height, in a column five times as tall
    # as the swollen bed (the study's beds): the initial picture is framed on its bed.
    box = ((0, 0, 0), (0.1, 0.1, 1.0))
    settled = random_bed(150, box=box, height=0.04, seed=1)
    swollen = random_bed(150, box=box, height=0.2, seed=2)
    run = write_run_folder(tmp_path / "beds", [(0.0, settled), (20.0, swollen)], box=box, indices=False)
    initial, final, pair = (load(p) for p in snapshots.render_defaults(run, size=SIZE))
    heights = {}
    for name, image in (("initial", initial), ("final", final), ("pair initial", pair[:, :SIZE[0]]),
                        ("pair final", pair[:, -SIZE[0]:])):
        top, bottom = bed_rows(image)
        heights[name] = bottom - top
    # On its own each bed fills most of its picture's height ...
    assert heights["initial"] > 0.5 * SIZE[1] and heights["final"] > 0.5 * SIZE[1]
    # ... the two frames differ (the settled bed is drawn larger alone than in the pair) ...
    assert heights["initial"] > 2.5 * heights["pair initial"]
    # ... and in the pair, at one scale, the beds' heights keep their true ratio.
    top = lambda snap: float((snap["x"][:, 2] + snap["radius"]).max())
    assert heights["pair initial"] / heights["pair final"] == pytest.approx(top(settled) / top(swollen), rel=0.1)


@pytest.mark.parametrize("grows", [True, False])
def test_pair_reuses_the_picture_of_the_bed_that_sets_the_frame(tmp_path, monkeypatch, grows):
    """The bed whose own frame is the pair's (the taller) is drawn once, for its own
    picture and its half of the pair; the other half is drawn in the pair's frame.
    A growing bed reuses the final picture, a shrinking one the initial."""
    box = ((0, 0, 0), (0.1, 0.1, 1.0))
    low, tall = random_bed(150, box=box, height=0.04, seed=1), random_bed(150, box=box, height=0.2, seed=2)
    frames = [(0.0, low), (20.0, tall)] if grows else [(0.0, tall), (20.0, low)]
    run = write_run_folder(tmp_path / "beds", frames, box=box, indices=False)
    captures = []
    capture = snapshots.SnapshotScene.capture
    monkeypatch.setattr(snapshots.SnapshotScene, "capture", lambda self: captures.append(1) or capture(self))
    (initial, final), pair = snapshots.initial_and_final(RunFolder(run), SIZE, "front", ("initial", "final"))
    assert len(captures) == 3
    reused, redrawn = (final, initial) if grows else (initial, final)
    halves = {"initial": pair[:, :SIZE[0]], "final": pair[:, -SIZE[0]:]}
    same_half, other_half = (halves["final"], halves["initial"]) if grows else (halves["initial"], halves["final"])
    assert np.array_equal(same_half, reused)
    # the other half: that bed drawn afresh in the pair's frame, not its own picture
    folder = RunFolder(run)
    snaps = [folder.load_frame(0), folder.load_frame(1)]
    scene = snapshots.SnapshotScene(folder.meta, size=SIZE, view="front")
    other = snaps[0] if grows else snaps[1]
    scene.show(other, framing=snapshots.frame_bounds(snaps, folder.meta["box"]), label="initial" if grows else "final")
    expected = capture(scene)
    scene.close()
    assert np.array_equal(other_half, expected)
    assert not np.array_equal(other_half, redrawn)


def test_defaults_single_frame_and_no_frame(tmp_path):
    one = write_run_folder(tmp_path / "one", [(0.0, random_bed(50))], indices=False)
    paths = snapshots.render_defaults(one, size=(160, 120))
    assert len(paths) == 3 and all(p.is_file() for p in paths)
    empty = write_run_folder(tmp_path / "empty", [], indices=False)
    assert snapshots.render_defaults(empty, size=(160, 120)) == []


def test_cutaway_removes_the_near_quarter(tmp_path):
    # One sphere in the removed quarter (x > mid, y < mid), one outside it.
    x = [[0.075, 0.025, 0.05], [0.025, 0.075, 0.05]]
    run = write_run_folder(tmp_path / "cut", [(0.0, snapshot(x, [0.01, 0.01], [0, 1]))], indices=False)
    iso = load(snapshots.render_frame(run, 0, tmp_path / "iso.png", view="iso", size=SIZE))
    cut = load(snapshots.render_frame(run, 0, tmp_path / "cut.png", view="cutaway", size=SIZE))
    meta = RunFolder(run).meta
    camera = snapshots.frame_camera(snapshots.frame_bounds([snapshot(x, [0.01, 0.01], [0, 1])],
                                                           meta["box"]).bounds, "iso", SIZE)
    offset = 0.45 * 0.01 * camera.pixels_per_metre  # off the specular highlight
    (c0, r0), (c1, r1) = (camera.world_to_pixel(x) + [offset, 0]).astype(int)
    assert_species_colour(iso[r0, c0], 0)
    assert np.abs(cut[r0, c0] - WHITE).max() < 80  # gone (background or outline)
    assert_species_colour(cut[r1, c1], 1)


def test_tall_box_is_cut_above_the_bed():
    bed = random_bed(100, box=((0, 0, 0), (0.1, 0.1, 1.0)), height=0.1)
    framing = snapshots.frame_bounds([bed], {"lower": [0, 0, 0], "upper": [0.1, 0.1, 1.0]})
    top = float((bed["x"][:, 2] + bed["radius"]).max())
    assert not framing.is_box_closed
    assert framing.outline_top == pytest.approx(1.1 * top)
    assert framing.bounds[5] == pytest.approx(1.1 * top)


def test_bad_inputs_are_user_errors(two_sphere_run, tmp_path):
    with pytest.raises(UserError, match="view"):
        snapshots.render_frame(two_sphere_run, 0, tmp_path / "x.png", view="top", size=SIZE)
    with pytest.raises(UserError, match="frame 7 does not exist"):
        snapshots.render_frame(two_sphere_run, 7, tmp_path / "x.png", size=SIZE)
    with pytest.raises(UserError, match="WIDTHxHEIGHT"):
        snapshots.parse_size("big")
    assert snapshots.parse_size("800x600") == (800, 600)


@pytest.mark.parametrize("target, expected", [(0.023, 0.02), (0.06, 0.05), (0.15, 0.1), (1.3, 1.0)])
def test_scale_bar_length_is_round(target, expected):
    assert snapshots.nice_length(target) == pytest.approx(expected)
    assert snapshots.format_length(0.02) == "20 mm"


def test_frame_without_spheres_still_renders_the_box(tmp_path):
    run = write_run_folder(tmp_path / "none", [(0.0, snapshot(np.zeros((0, 3)), [], []))], indices=False)
    image = load(snapshots.render_frame(run, 0, tmp_path / "none.png", view="front", size=SIZE))
    assert (image < 200).any()  # the outline and the text are there
    for species in (0, 1):
        expected = np.array(palette.species_rgb(species)) * 255
        assert not (np.abs(image[40:-40, 40:-120] - expected).max(axis=2) < 20).any()
