"""How every chart is written: a PNG at 200 dpi and a PDF (vector) beside it, after
checking that no legend covers plotted data.

Used by the run's plots (plots.py) and the study's figures (study/figures.py).
Legends go outside the axes (:func:`legend_outside`, :func:`legend_below`), so they
cannot cover a curve whatever the data; :func:`save_figure` still measures every
legend against every plotted point, bar and band and refuses a figure where one
overlaps.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

FIGURE_DPI = 200
VECTOR_SUFFIX = ".pdf"


def pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def legend_outside(ax, **kwargs):
    """The axes' legend to the right of its plotting area (constrained layout makes room)."""
    return ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, **kwargs)


def legend_below(fig, ax, **kwargs):
    """One legend for the figure, from ``ax``'s series, under all its panels."""
    handles, labels = ax.get_legend_handles_labels()
    return fig.legend(handles, labels, loc="outside lower center", ncols=min(len(labels), 6), **kwargs)


def data_points_px(ax) -> np.ndarray:
    """(N, 2) display coordinates of what ``ax`` plots: line vertices, the corners of
    bars and the vertices of filled bands."""
    from matplotlib.collections import PolyCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Rectangle

    points = []
    for line in ax.get_lines():
        if isinstance(line, Line2D) and line.get_visible():
            xy = np.column_stack(line.get_data()).astype(float)
            points.append(line.get_transform().transform(xy[np.all(np.isfinite(xy), axis=1)]))
    for patch in ax.patches:
        if isinstance(patch, Rectangle) and patch.get_visible() and patch.get_height() != 0:
            corners = patch.get_bbox().get_points()
            points.append(patch.get_data_transform().transform(
                [[x, y] for x in corners[:, 0] for y in corners[:, 1]]))
    for collection in ax.collections:
        if isinstance(collection, PolyCollection):
            for path in collection.get_paths():
                points.append(collection.get_transform().transform(path.vertices))
    points = [p for p in points if len(p)]
    return np.vstack(points) if points else np.zeros((0, 2))


def legends_over_data(fig) -> list[str]:
    """A line per legend that covers plotted data of any axes of ``fig`` (empty: none)."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    legends = [lg for ax in fig.axes if (lg := ax.get_legend()) is not None] + list(fig.legends)
    found = []
    for legend in legends:
        box = legend.get_window_extent(renderer)
        for ax in fig.axes:
            px = data_points_px(ax)
            inside = ((px[:, 0] >= box.x0) & (px[:, 0] <= box.x1) & (px[:, 1] >= box.y0) & (px[:, 1] <= box.y1))
            if inside.any():
                title = legend.get_title().get_text() or "legend"
                found.append(f"{title!r} covers {int(inside.sum())} plotted points of the axes "
                             f"{ax.get_ylabel()!r}")
    return found


def close(fig) -> None:
    pyplot().close(fig)


def save_figure(fig, png_path) -> Path:
    """Write ``fig`` as ``png_path`` (200 dpi) and the same name with .pdf, then close
    it; a legend over plotted data is a ValueError (nothing written)."""
    png_path = Path(png_path)
    covered = legends_over_data(fig)
    if covered:
        close(fig)
        raise ValueError(f"{png_path.name}: " + "; ".join(covered))
    png_path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png_path, dpi=FIGURE_DPI)
    fig.savefig(png_path.with_suffix(VECTOR_SUFFIX))
    close(fig)
    return png_path
