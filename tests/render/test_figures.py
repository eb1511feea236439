"""Charts for print: a PNG at 200 dpi and a PDF beside it, series in distinct
colour-blind-safe colours, legends that cover no data (measured on the figure)."""
from __future__ import annotations

import itertools

import numpy as np
import pytest
from PIL import Image

from taichi_dem.render import figure_files, palette, plots
from taichi_dem.study import matrix
from taichi_dem.study.figures import plot_index, plot_index_change, plot_indices
from taichi_dem.study.results import CaseResult, GroupResult

from render_runs import random_bed, write_run_folder


@pytest.fixture
def kept_figures(monkeypatch):
    """The figures save_figure writes, kept open for measuring."""
    kept = []
    monkeypatch.setattr(figure_files, "close", kept.append)
    yield kept
    import matplotlib.pyplot as plt

    for fig in kept:
        plt.close(fig)


# ---------------------------------------------------------------- colours
def _linear(c):
    c = np.asarray(c, float)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _lab(linear_rgb):
    xyz = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]]) @ linear_rgb
    xyz = xyz / np.array([0.9505, 1.0, 1.089])
    f = np.where(xyz > 0.008856, np.cbrt(xyz), 7.787 * xyz + 16 / 116)
    return np.array([116 * f[1] - 16, 500 * (f[0] - f[1]), 200 * (f[1] - f[2])])


# Machado, Oliveira and Fernandes (2009), severity 1.0, on linear RGB.
VISION = {"normal": np.eye(3),
          "deuteranopia": np.array([[0.367322, 0.860646, -0.227968], [0.280085, 0.672501, 0.047413],
                                    [-0.011820, 0.042940, 0.968881]]),
          "protanopia": np.array([[0.152286, 1.052583, -0.204868], [0.114503, 0.786281, 0.099216],
                                  [-0.003882, -0.048116, 1.051998]])}


def colour_difference(a, b, vision="normal") -> float:
    """CIE76 dE between two sRGB colours as seen with ``vision``."""
    m = VISION[vision]
    return float(np.linalg.norm(_lab(np.clip(m @ _linear(a), 0, 1)) - _lab(np.clip(m @ _linear(b), 0, 1))))


def test_the_first_seven_series_colours_stay_apart_in_every_vision():
    colours = [palette.hex_to_rgb(palette.series_hex(k)) for k in range(7)]
    for vision in VISION:
        worst = min(colour_difference(a, b, vision) for a, b in itertools.combinations(colours, 2))
        assert worst >= 15, vision
    assert set(palette.series_hex(k) for k in range(8)) == set(palette.OKABE_ITO_HEX)


# ---------------------------------------------------------------- measured on a figure
def series_colours(ax) -> list:
    return [line.get_color() for line in ax.get_lines() if not line.get_label().startswith("_")]


def legend_boxes(fig):
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None] + list(fig.legends)
    return [lg.get_window_extent(renderer) for lg in legends]


def plotted_points_px(ax) -> np.ndarray:
    """Every line vertex and every bar corner of ``ax``, in display pixels."""
    points = [line.get_transform().transform(np.column_stack(line.get_data()).astype(float))
              for line in ax.get_lines()]
    for bar in ax.patches:
        x0, y0, w, h = bar.get_x(), bar.get_y(), bar.get_width(), bar.get_height()
        points.append(bar.get_data_transform().transform([[x0, y0], [x0 + w, y0], [x0, y0 + h], [x0 + w, y0 + h]]))
    points = np.vstack([p for p in points if len(p)] or [np.zeros((0, 2))])
    return points[np.all(np.isfinite(points), axis=1)]


def assert_print_ready(fig, series_count):
    boxes = legend_boxes(fig)
    assert boxes, "the figure has a legend"
    for ax in fig.axes:
        points = plotted_points_px(ax)
        for box in boxes:
            inside = ((points[:, 0] >= box.x0) & (points[:, 0] <= box.x1)
                      & (points[:, 1] >= box.y0) & (points[:, 1] <= box.y1))
            assert not inside.any(), f"a legend covers {inside.sum()} points of {ax.get_ylabel()!r}"
        colours = series_colours(ax)
        if colours:
            assert len(colours) == series_count
            assert len(set(colours)) == series_count, colours


def assert_png_and_pdf(png):
    with Image.open(png) as image:
        assert image.info["dpi"] == pytest.approx((200, 200), abs=0.01)
    pdf = png.with_suffix(".pdf")
    assert pdf.read_bytes()[:5] == b"%PDF-"


def test_run_charts_are_200_dpi_pngs_with_a_pdf_beside(bed_run):
    paths = plots.plot_run(bed_run)
    assert len(paths) == 3
    for png in paths:
        assert_png_and_pdf(png)


def test_the_vector_copy_is_drawn_once_in_the_pngs_layout(tmp_path, monkeypatch):
    """The PDF is not laid out again: one draw of the figure for it, and its axes where
    the PNG's layout put them, also where the user's matplotlib settings ask for an
    automatic layout."""
    import matplotlib
    from matplotlib.figure import Figure

    plt = figure_files.pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(6.4, 3.0), constrained_layout=True)
    for ax in axes:
        ax.plot([0, 1], [0, 1e6], label="a long series name")
        ax.set_ylabel("a quantity (unit)")
    figure_files.legend_outside(axes[1])
    draws = []
    original = Figure.draw
    monkeypatch.setattr(Figure, "draw", lambda self, renderer: (draws.append(1), original(self, renderer))[1])
    laid_out = []
    original_keep = figure_files.keep_layout

    def keep(figure):
        laid_out.append([ax.get_position().bounds for ax in figure.axes])
        draws.clear()
        original_keep(figure)
    monkeypatch.setattr(figure_files, "keep_layout", keep)
    with matplotlib.rc_context({"figure.autolayout": True}):
        figure_files.save_figure(fig, tmp_path / "chart.png")
    assert len(draws) == 1
    assert [ax.get_position().bounds for ax in fig.axes] == laid_out[0]
    assert_png_and_pdf(tmp_path / "chart.png")


def test_comparison_of_six_runs_keeps_its_legend_off_the_curves(tmp_path, kept_figures):
    frames = [(float(t), random_bed(20, seed=t)) for t in range(3)]
    runs = [write_run_folder(tmp_path / f"run{k}", frames, case_name=f"case{k}") for k in range(6)]
    paths = plots.plot_comparison(runs, [f"SR {k}" for k in range(6)], tmp_path / "out")
    assert len(paths) == len(kept_figures) == 5
    for png, fig in zip(paths, kept_figures):
        assert_png_and_pdf(png)
        if png.name != "compare_index_change.png":
            assert_print_ready(fig, 6)
        else:
            assert_print_ready(fig, 0)
            bars = kept_figures[-1].axes[0].patches
            assert len({tuple(b.get_facecolor()) for b in bars}) == 6


def size_ratio_group() -> GroupResult:
    """The six mixed beds of the study with curves that cross each other (S from 0.67 to
    0.88 over 20 s, as in the study's figure)."""
    t = np.arange(0.0, 20.5, 0.5)
    cases = []
    for k, spec in enumerate(matrix.cases_by_group()["size_ratio_mixed"]):
        s = 0.68 + 0.03 * k + 0.06 * (1 - np.exp(-t / 4.0)) + 0.01 * np.sin(t + k)
        m = 1.0 - 0.05 * k - 0.05 * (1 - np.exp(-t / 2.0))
        series = {"S": s[None], "M1": m[None], "M2": (m - 0.2)[None], "vbar_p": (-0.1 * k + 0 * t)[None]}
        values = {f"{c}_change_pct": [10.0 * (k + 1)] for c in ("S", "M1", "M2")}
        cases.append(CaseResult(spec, [1], t, series, values, []))
    return GroupResult("size_ratio_mixed", cases)


def test_study_figures_keep_legends_off_the_curves_and_colours_apart(tmp_path, kept_figures):
    result = size_ratio_group()
    written = [plot_indices(result, tmp_path / "indices.png"), plot_index(result, "S", tmp_path / "S.png"),
               plot_index_change(result, tmp_path / "index_change.png")]
    for png in written:
        assert_png_and_pdf(png)
    indices, single, bars = kept_figures
    assert_print_ready(indices, 6)
    assert_print_ready(single, 6)
    assert_print_ready(bars, 0)
    colours = [palette.hex_to_rgb(c) for c in series_colours(indices.axes[0])]
    assert min(colour_difference(a, b) for a, b in itertools.combinations(colours, 2)) >= 25
