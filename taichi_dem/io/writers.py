"""Scheduled writers of a run folder: operations (simulation.py) with a trigger,
``write(sample)`` (schedule.Sample) and ``close()``; none changes the simulation.
Each also has ``bookmark()`` (plain data: how far it has written, for a checkpoint)
and ``resume(bookmark)`` (continue from there after a restart, dropping anything
written after the bookmark)."""
from __future__ import annotations

import logging
import os
import socket
import time
from pathlib import Path

from .run_folder import META_NAME, CsvLog, write_json_atomic
from .vtk_series import PvdSeries

DIAGNOSTIC_COLUMNS = ["t", "t_simulated", "step", "dt", "kinetic_energy", "contact_count", "wall_contact_count",
                      "max_overlap_ratio", "mean_overlap_ratio", "bed_height", "max_speed"]


def _frame_fields(sample) -> dict:
    """A frame's field data: the simulated time it holds and its step."""
    return {"TIME": sample.time, "STEP": sample.step}


class _SeriesWriter:
    """A ParaView series written at each output: its bookmark is the .pvd's entries."""

    series: PvdSeries

    def bookmark(self):
        return [list(e) for e in self.series.entries]

    def resume(self, bookmark):
        self.series.resume(bookmark)

    def close(self):
        pass


class FrameWriter(_SeriesWriter):
    """The ParaView series: one .vtp frame per output time listed in a .pvd at its
    output time (the simulated time in each frame's TIME); given the case's ``box``,
    the box's walls and edges beside it (box_geometry.py, written once: walls do not
    move)."""

    def __init__(self, trigger, pvd_path: Path, stem: str = "particles", frame_dir: str = "frames", box=None):
        self.trigger = trigger
        self.series = PvdSeries(pvd_path, frame_dir=frame_dir, stem=stem)
        if box is not None:
            from .box_geometry import BOX_NAME, write_box

            write_box(Path(pvd_path).parent / BOX_NAME, box.lower, box.upper, box.walls)

    def write(self, sample):
        self.series.append(sample.output_time, sample.snapshot, _frame_fields(sample))


class ContactWriter(_SeriesWriter):
    """contacts.pvd: the touching pairs as line cells with overlap and normal force
    (contact_series.py), the force evaluated by ``forces`` (contact_forces.ContactForces)."""

    def __init__(self, trigger, pvd_path: Path, forces):
        from .contact_series import write_contact_frame

        self.trigger = trigger
        self.forces = forces
        self.series = PvdSeries(pvd_path, frame_dir="contacts", stem="contacts", write_file=write_contact_frame)

    def write(self, sample):
        chains = {"x": sample.snapshot["x"], "pairs": sample.contacts,
                  **self.forces.evaluate(sample.snapshot, sample.contacts)}
        self.series.append(sample.output_time, chains, _frame_fields(sample))


class DiagnosticsWriter:
    """diagnostics.csv: one row of bed measures per output time."""

    def __init__(self, trigger, path: Path):
        self.trigger = trigger
        self.log = CsvLog(path, DIAGNOSTIC_COLUMNS)

    def write(self, sample):
        self.log.append(sample.row())

    def bookmark(self):
        return self.log.rows

    def resume(self, bookmark):
        self.log.resume(bookmark)

    def close(self):
        self.log.close()


class IndexWriter:
    """indices.csv: the mixing and percolation indices (taichi_dem.analysis), at the
    output time ``t``; velocities use the simulated time, ``t_simulated``."""

    def __init__(self, trigger, path: Path, meta: dict):
        from ..analysis import IndexTracker

        self.trigger = trigger
        self.tracker = IndexTracker.from_meta(meta)
        self.log = CsvLog(path, columns=["t", "t_simulated"] + [c for c in self.tracker.columns if c != "t"])

    def write(self, sample):
        s = sample.snapshot
        values = self.tracker.add(sample.time, s["x"], s["radius"], s["mass"], s["species"],
                                  contacts=sample.contacts)
        if values is not None:
            self.log.append({**values, "t": sample.output_time, "t_simulated": sample.time})

    def bookmark(self):
        return {"rows": self.log.rows, "reference": self.tracker.reference}

    def resume(self, bookmark):
        self.tracker.reference = bookmark["reference"]
        self.log.resume(bookmark["rows"])

    def close(self):
        self.log.close()


def index_writer_or_none(trigger, path: Path, meta: dict):
    """The index writer, or None where indices mean nothing (a single species)."""
    if len(meta["species"]) < 2:
        logging.getLogger("taichi_dem").info("one species: no mixing indices to write")
        return None
    return IndexWriter(trigger, path, meta)


class RunStatusWriter:
    """run.json: the run's metadata, its frame count after each output, its status,
    and who writes it (host, process id, the wall time of its last write: a reader
    tells a live run from one whose process was killed, run_folder.run_status)."""

    def __init__(self, trigger, folder: Path, meta: dict):
        self.trigger = trigger
        self.path = Path(folder) / META_NAME
        self.meta = meta
        self.meta["writer"] = {"host": socket.gethostname(), "pid": os.getpid()}
        self._write()

    def _write(self) -> None:
        self.meta["writer"]["heartbeat"] = time.time()
        write_json_atomic(self.path, self.meta)

    def write(self, sample):
        self.meta["frames"] = self.meta.get("frames", 0) + 1
        self._write()

    def bookmark(self):
        return self.meta.get("frames", 0)

    def resume(self, bookmark):
        self.meta["frames"] = bookmark
        self._write()

    def finish(self, status: str, **fields) -> None:
        self.meta.update(status=status, **fields)
        self._write()

    def close(self):
        pass
