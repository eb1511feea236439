"""Scheduled writers of a run folder.  A writer has ``write(time, snapshot, row)`` and
``close()`` and never changes the simulation's state."""
from __future__ import annotations

import logging
from pathlib import Path

from .run_folder import CsvLog
from .vtk_series import PvdSeries

DIAGNOSTIC_COLUMNS = ["t", "step", "dt", "kinetic_energy", "contact_count", "wall_contact_count",
                      "max_overlap_ratio", "mean_overlap_ratio", "bed_height", "max_speed"]


class FrameWriter:
    """The ParaView series: one .vtp frame per output time listed in a .pvd."""

    def __init__(self, pvd_path: Path, stem: str = "particles", frame_dir: str = "frames"):
        self.series = PvdSeries(pvd_path, frame_dir=frame_dir, stem=stem)

    def write(self, time, snapshot, row=None):
        self.series.append(time, snapshot)

    def close(self):
        pass


class DiagnosticsWriter:
    """diagnostics.csv: one row of bed measures per output time."""

    def __init__(self, path: Path):
        self.log = CsvLog(path, DIAGNOSTIC_COLUMNS)

    def write(self, time, snapshot, row):
        self.log.append(row)

    def close(self):
        self.log.close()


class IndexWriter:
    """indices.csv: the mixing and percolation indices (taichi_dem.analysis)."""

    def __init__(self, path: Path, meta: dict):
        from ..analysis import IndexTracker

        self.tracker = IndexTracker.from_meta(meta)
        self.log = CsvLog(path, columns=self.tracker.columns)

    def write(self, time, snapshot, row):
        values = self.tracker.add(time, snapshot["x"], snapshot["radius"], snapshot["mass"],
                                  snapshot["species"], contacts=row.get("contacts"))
        if values is not None:
            self.log.append(values)

    def close(self):
        self.log.close()


def index_writer_or_none(path: Path, meta: dict):
    """The index writer, or None where indices mean nothing (a single species)."""
    if len(meta["species"]) < 2:
        logging.getLogger("taichi_dem").info("one species: no mixing indices to write")
        return None
    return IndexWriter(path, meta)
