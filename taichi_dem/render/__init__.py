"""Pictures of runs: snapshot renders (VTK offscreen), animations, an interactive
window, a self-contained HTML viewer, and charts (matplotlib).

Entry points (each imports VTK or matplotlib only when called)::

    from taichi_dem.render import render_defaults, render_frame, plot_run, plot_comparison
    render_defaults("runs/mixed_sr2")        # images/initial.png, final.png, initial_final.png
    render_frame("runs/mixed_sr2", -1, view="cutaway")
    plot_run("runs/mixed_sr2")               # plots/indices.png, bed.png, diagnostics.png
    plot_comparison([a, b], ["SR 2", "SR 3"], "figures/")

See docs/visualisation.md.
"""
from __future__ import annotations

_EXPORTS = {
    "render_frame": "snapshots", "render_defaults": "snapshots", "SnapshotScene": "snapshots",
    "animate": "animation", "render_frames": "animation",
    "open_view": "interactive", "export_html": "html_export",
    "plot_run": "plots", "plot_comparison": "plots", "index_change": "plots",
    "render_gallery": "gallery",
}


def __getattr__(name):
    if name in _EXPORTS:
        import importlib

        return getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    raise AttributeError(name)


__all__ = sorted(_EXPORTS)
