"""Every render sub-command through ``taichi_dem.cli.main`` on a synthetic run folder,
and a clear message (exit 2) on a folder that is not one."""
from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from taichi_dem.cli import main

COMMANDS_ON_ONE_RUN = [
    (["render", "{run}", "--size", "200x150"], ["images/initial.png", "images/final.png",
                                                 "images/initial_final.png"]),
    (["render", "{run}", "--frame", "-1", "--view", "cutaway", "--size", "200x150"],
     ["images/frame_000002_cutaway.png"]),
    (["render", "{run}", "--time", "0.9", "--view", "front", "--size", "200x150"],
     ["images/frame_000001_front.png"]),
    (["render", "{run}", "--all", "--size", "160x120"], ["images/animation/frame_000000.png",
                                                          "images/animation/frame_000002.png"]),
    (["animate", "{run}", "--fps", "5", "--size", "160x120"], ["images/animation.gif"]),
    (["plot", "{run}"], ["plots/indices.png", "plots/diagnostics.png"]),
]


@pytest.mark.parametrize("argv, outputs", COMMANDS_ON_ONE_RUN, ids=lambda v: " ".join(v) if isinstance(v, list) and v and v[0][0] != "i" else None)
def test_command_writes_its_outputs(bed_run, argv, outputs, capsys):
    assert main([a.format(run=bed_run) for a in argv]) == 0
    printed = capsys.readouterr().out
    for rel in outputs:
        assert (bed_run / rel).is_file(), rel
    assert printed.strip()


def test_animated_gif_has_every_frame(bed_run):
    assert main(["animate", str(bed_run), "--gif", "--size", "160x120"]) == 0
    gif = Image.open(bed_run / "images" / "animation.gif")
    assert gif.n_frames == 3


def test_gallery_names_pictures_after_the_case(bed_run, two_sphere_run, tmp_path, capsys):
    out = tmp_path / "renders"
    assert main(["gallery", str(bed_run), str(two_sphere_run), "--out", str(out), "--size", "200x150"]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(f"{case}_{what}.png" for case in ("random_bed", "two_spheres")
                           for what in ("initial", "swollen", "initial_swollen"))
    image = np.asarray(Image.open(out / "random_bed_swollen.png"))
    assert image.shape == (150, 200, 3)


ALL_COMMANDS = [["render"], ["render", "--all"], ["animate"], ["view"], ["export-html"], ["plot"],
                ["gallery"]]


@pytest.mark.parametrize("argv", ALL_COMMANDS, ids=lambda a: " ".join(a))
def test_not_a_run_folder_is_a_clear_error(argv, not_a_run, capsys):
    code = main([argv[0], str(not_a_run), *argv[1:]])
    err = capsys.readouterr().err
    assert code == 2
    assert "not a taichi_dem run folder" in err and "run.json" in err
    assert "Traceback" not in err


def test_missing_folder_and_bad_options(bed_run, tmp_path, capsys):
    assert main(["render", str(tmp_path / "nowhere")]) == 2
    assert "is not a folder" in capsys.readouterr().err
    assert main(["render", str(bed_run), "--frame", "9"]) == 2
    assert "frame 9 does not exist" in capsys.readouterr().err
    assert main(["render", str(bed_run), "--size", "huge"]) == 2
    assert "WIDTHxHEIGHT" in capsys.readouterr().err
    assert main(["animate", str(bed_run), "--fps", "0"]) == 2
    assert "--fps" in capsys.readouterr().err


def test_mp4_needs_imageio_ffmpeg_or_says_so(bed_run, monkeypatch, capsys):
    import importlib.util
    import sys

    if importlib.util.find_spec("imageio_ffmpeg") is not None:
        assert main(["animate", str(bed_run), "--mp4", "--size", "161x121"]) == 0  # odd size padded
        assert (bed_run / "images" / "animation.mp4").stat().st_size > 1000
        assert not (bed_run / "images" / "animation.gif").exists()
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)
    assert main(["animate", str(bed_run), "--mp4", "--size", "160x120"]) == 2
    assert "imageio" in capsys.readouterr().err
