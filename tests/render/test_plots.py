"""Charts: PNGs from the run's tables, graceful skips, the index-change formula."""
from __future__ import annotations

import math

import numpy as np
import pytest
from PIL import Image

from taichi_dem.errors import UserError
from taichi_dem.io.run_folder import CsvLog
from taichi_dem.render import plots

from render_runs import random_bed, write_run_folder


def is_png_with_content(path) -> bool:
    image = np.asarray(Image.open(path).convert("L"))
    return image.shape[0] > 100 and image.std() > 5


def test_plot_run_writes_indices_bed_and_diagnostics(bed_run):
    paths = plots.plot_run(bed_run)
    assert [p.name for p in paths] == ["indices.png", "bed.png", "diagnostics.png"]
    assert all(p.parent == bed_run / "plots" and is_png_with_content(p) for p in paths)


def test_plot_run_draws_the_charts_it_is_given(bed_run):
    assert [p.name for p in plots.plot_run(bed_run, ("diagnostics",))] == ["diagnostics.png"]
    assert [p.name for p in plots.plot_run(bed_run, ("bed", "indices"))] == ["indices.png", "bed.png"]
    with pytest.raises(ValueError, match="no chart"):
        plots.plot_run(bed_run, ("speed",))


def test_plot_run_skips_missing_files_and_columns(tmp_path, caplog):
    run = write_run_folder(tmp_path / "bare", [(0.0, random_bed(10))], indices=False)
    assert plots.plot_run(run) == []
    log = CsvLog(run / "indices.csv")
    for t in (0.0, 1.0):
        log.append({"t": t, "S": 0.5 + t, "M2": ""})
    log.close()
    with caplog.at_level("INFO"):
        paths = plots.plot_run(run)
    assert [p.name for p in paths] == ["indices.png"]
    assert "M1" in caplog.text and "M2" in caplog.text


def test_index_change_formula():
    assert plots.index_change([0, 1, 2], [0.5, 0.6, 0.75]) == pytest.approx(50.0)
    assert plots.index_change([-1, 0, 2], [9.0, 0.8, 0.4]) == pytest.approx(50.0)  # X_0 at t >= 0
    assert plots.index_change([0, 1, 2], [0.8, 0.6, np.nan]) == pytest.approx(25.0)
    assert math.isnan(plots.index_change([0, 1], [0.0, 1.0]))
    assert math.isnan(plots.index_change([0], [1.0]))


def test_plot_comparison_overlays_and_bars(bed_run, two_sphere_run, tmp_path):
    out = tmp_path / "figs"
    paths = plots.plot_comparison([bed_run, two_sphere_run], ["SR 2 mixed", "SR 3 mixed"], out)
    names = sorted(p.name for p in paths)
    assert names == sorted(["compare_S.png", "compare_M1.png", "compare_M2.png", "compare_vbar_p.png",
                            "compare_index_change.png"])
    assert all(is_png_with_content(p) for p in paths)
    default_labels = plots.plot_comparison([bed_run], None, out)
    assert default_labels


def test_plot_comparison_label_count_and_bad_folder(bed_run, not_a_run, tmp_path):
    with pytest.raises(UserError, match="labels"):
        plots.plot_comparison([bed_run], ["a", "b"], tmp_path)
    with pytest.raises(UserError, match="not a taichi_dem run folder"):
        plots.plot_comparison([bed_run, not_a_run], None, tmp_path)


def test_replicates_share_a_label_and_are_drawn_on_the_first_runs_times():
    assert plots._replicate_groups(["a", "b", "a", "c", "b"]) == {"a": [0, 2], "b": [1, 4], "c": [3]}
    first = {"t": np.array([0.0, 1.0, 2.0]), "S": np.array([1.0, 2.0, 3.0])}
    second = {"t": np.array([0.0, 0.5, 1.5]), "S": np.array([0.0, 1.0, 3.0])}
    t, values = plots._on_common_times([first, second], "S")
    assert np.array_equal(t, first["t"])
    assert np.array_equal(values[0], [1.0, 2.0, 3.0])
    assert values[1][:2] == pytest.approx([0.0, 2.0]) and math.isnan(values[1][2])  # beyond its last time
    t, values = plots._on_common_times([first, None], "S")
    assert values.shape == (1, 3)
    assert plots._on_common_times([first], "M1") is None


def test_plot_comparison_of_replicates(bed_run, two_sphere_run, tmp_path):
    paths = plots.plot_comparison([bed_run, bed_run, two_sphere_run], ["bed", "bed", "pair"], tmp_path)
    assert {p.name for p in paths} >= {"compare_S.png", "compare_index_change.png"}
    assert all(is_png_with_content(p) for p in paths)
