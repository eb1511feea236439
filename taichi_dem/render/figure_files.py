"""How every chart is written: a PNG at 200 dpi and a PDF (vector) beside it.

Used by the run's plots (plots.py) and the study's figures (study/figures.py).
Legends go outside the axes (:func:`legend_outside`, :func:`legend_below`), so they
cannot cover a curve whatever the data; the tests measure every legend of every
chart against its plotted points, bars and bands (tests/render/test_figures.py), so
a run does not spend a third drawing of each figure on it.

Every PNG the package writes (these charts and the renders, snapshots.py) is
compressed at zlib level 1 (:data:`PNG_OPTIONS`), which encodes faster than Pillow's
default level 6 for somewhat larger files (docs/visualisation.md, "What the pictures
cost", benchmarks/draw_cost.py).
"""
from __future__ import annotations

from pathlib import Path

FIGURE_DPI = 200
VECTOR_SUFFIX = ".pdf"
PNG_OPTIONS = {"compress_level": 1}  # Pillow's PNG writer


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


def close(fig) -> None:
    pyplot().close(fig)


def keep_layout(fig) -> None:
    """No layout engine on ``fig`` from here on, so that a later save keeps the layout
    the last one made.  Not the "none" engine: matplotlib lays a figure out again,
    in a draw of its own before each save, for any engine it has, a placeholder too."""
    import matplotlib

    with matplotlib.rc_context({"figure.autolayout": False, "figure.constrained_layout.use": False}):
        fig.set_layout_engine(None)  # with these rc settings: no engine at all


def save_figure(fig, png_path) -> Path:
    """Write ``fig`` as ``png_path`` (200 dpi) and the same name with .pdf, each whole
    or not at all (io/atomic.py: a full disk leaves no cut image), then close it.
    The figure is laid out once, for the PNG (a constrained layout costs as much as
    the drawing), and the PDF drawn once in that layout (keep_layout)."""
    import io

    from ..io.atomic import write_file

    png_path = Path(png_path)
    png_path.parent.mkdir(parents=True, exist_ok=True)
    def write(path, **options):
        encoded = io.BytesIO()
        fig.savefig(encoded, format=path.suffix[1:], **options)
        write_file(path, encoded.getvalue())

    try:
        write(png_path, dpi=FIGURE_DPI, pil_kwargs=dict(PNG_OPTIONS))
        keep_layout(fig)
        write(png_path.with_suffix(VECTOR_SUFFIX))
    finally:
        close(fig)
    return png_path
