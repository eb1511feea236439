"""The run folder: what ``taichi-dem run`` writes and every other command reads.

Layout (see docs/run-folder.md)::

    run.json          metadata: case name, box, species, analysis settings, status
    case.toml         the resolved case (every default filled in)
    particles.pvd     ParaView series -> frames/particles_NNNNNN.vtp, at the output times
    box.vtp           the box's walls and edges (box_geometry.py)
    contacts.pvd      force chains -> contacts/contacts_NNNNNN.vtp (output.contacts only)
    diagnostics.csv   t, step, kinetic energy, contacts, overlaps, bed height, dt
    indices.csv       mixing and percolation indices at every output time
    run.log           the log
    checkpoint.npz    the soak's last checkpoint (checkpoint.py; --resume continues from it)
    images/           snapshot renders;  plots/  charts
"""
from __future__ import annotations

import csv
import io
import json
import os
import socket
import sys
from pathlib import Path

from ..errors import UserError
from .atomic import LineAppender, write_file
from .vtk_series import read_frame, read_pvd

META_NAME = "run.json"
PVD_NAME = "particles.pvd"
FORMAT_TAG = "taichi_dem-run"


def write_json_atomic(path: Path, data: dict) -> None:
    write_file(path, json.dumps(data, indent=2, sort_keys=False))


class CsvLog:
    """A CSV table appended row by row, each row in one write (atomic.LineAppender),
    so that nothing written is lost if the run stops and no row is left half written
    by a failed write.  Columns are fixed by the first row."""

    def __init__(self, path: str | Path, columns: list[str] | None = None):
        self.path = Path(path)
        self.columns = columns
        self.rows = 0
        self._file = None

    def append(self, row: dict) -> None:
        header = self._file is None
        if header:
            if self.columns is None:
                self.columns = list(row)
            self._file = LineAppender(self.path, fresh=True)
        self._file.append(_csv_lines([self.columns] if header else [], [_fmt(row.get(k)) for k in self.columns]))
        self.rows += 1

    def resume(self, rows: int) -> None:
        """Continue a table written earlier: keep its header and first ``rows`` rows
        (rows written after a checkpoint are dropped, so none appears twice), then
        append."""
        self.close()
        if rows == 0:
            self.rows = 0
            return
        lines = list(csv.reader(io.StringIO(_whole_lines(self.path))))
        if len(lines) < rows + 1:
            raise UserError(f"{self.path} holds {len(lines) - 1} rows, fewer than the {rows} the checkpoint "
                            "recorded; the run folder was changed since: run it again with --overwrite")
        self.columns = self.columns or lines[0]
        write_file(self.path, _csv_lines(lines[:rows + 1]))
        self._file = LineAppender(self.path, fresh=False)
        self.rows = rows

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


def table_text(columns: list[str], rows: list[dict]) -> str:
    """A whole table as CsvLog writes it: the header, then one line per row."""
    return _csv_lines([columns] + [[_fmt(row.get(k)) for k in columns] for row in rows])


def _csv_lines(rows: list, last: list | None = None) -> str:
    buffer = io.StringIO(newline="")
    writer = csv.writer(buffer)
    writer.writerows(rows)
    if last is not None:
        writer.writerow(last)
    return buffer.getvalue()


def _whole_lines(path: Path) -> str:
    """A table's text up to its last newline: a row cut short by a kill inside its
    write (without its newline) is not a row."""
    with open(path, encoding="utf-8", newline="") as fh:
        text = fh.read()
    return text[:text.rfind("\n") + 1]


def _fmt(value):
    if value is None:
        return ""
    if isinstance(value, float):  # np.float64 is a float too: write the plain number
        return repr(float(value))
    try:
        import numpy as np

        if isinstance(value, np.floating):
            return repr(float(value))
        if isinstance(value, np.integer):
            return int(value)
    except ImportError:  # pragma: no cover
        pass
    return value


def read_csv(path: str | Path) -> dict[str, list]:
    """Read a CSV written by CsvLog into columns of floats (empty cells become nan);
    a last line without its newline (a kill inside its write) is not read."""
    import numpy as np

    rows = list(csv.DictReader(io.StringIO(_whole_lines(path))))
    if not rows:
        return {}
    out = {}
    for key in rows[0]:
        vals = []
        for r in rows:
            try:
                vals.append(float(r[key]) if r[key] not in ("", None) else float("nan"))
            except ValueError:
                vals.append(r[key])
        out[key] = np.asarray(vals) if all(isinstance(v, float) for v in vals) else vals
    return out


def run_status(meta: dict) -> tuple[str, str]:
    """(status, what it means for a reader) of a run's run.json: "complete", "failed",
    "interrupted", "running" (its process is alive, or on another host) or "stale"
    (still "running", but the process that wrote it is gone from this host: killed by
    SIGKILL, out of memory, or a power loss)."""
    status = meta.get("status", "unknown")
    message = meta.get("message", "")
    writer = meta.get("writer") or {}
    if status == "running" and writer.get("host") == socket.gethostname() and not _alive(writer.get("pid")):
        return "stale", (f"its process (pid {writer.get('pid')}) is gone: it was killed before it could say so; "
                         "continue it with taichi-dem run CASE --out FOLDER --resume")
    if status == "running":
        return status, "a process is still writing it"
    if status == "interrupted":
        return status, f"{message or 'stopped by a signal'}"
    return status, message


def _alive(pid) -> bool:
    if not isinstance(pid, int) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    return True


def check_meta(meta: dict, where) -> None:
    """The parts of run.json the readers use have the shapes run.json is written with:
    ``species`` (if any) a list of tables with a string ``name``, ``box`` (if any) a table of
    ``lower`` and ``upper`` corners of three finite numbers, lower below upper, and
    ``analysis`` (if any) a table.  Anything else is a UserError naming the key."""
    import math

    def damaged(what: str):
        raise UserError(f"{where}: {what}; the run folder is damaged or from another version "
                        "(see docs/run-folder.md)")

    species = meta.get("species", [])
    if not isinstance(species, list):
        damaged("'species' is not a list")
    for k, s in enumerate(species):
        if not isinstance(s, dict) or not isinstance(s.get("name"), str):
            damaged(f"species[{k}] has no string 'name'")
    if meta.get("analysis") is not None and not isinstance(meta["analysis"], dict):
        damaged("'analysis' is not a table")
    box = meta.get("box")
    if box is None:
        return
    if not isinstance(box, dict):
        damaged("'box' is not a table of 'lower' and 'upper'")
    corners = []
    for key in ("lower", "upper"):
        corner = box.get(key)
        if (not isinstance(corner, list) or len(corner) != 3
                or not all(isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c)
                           for c in corner)):
            damaged(f"box.{key} is not a list of three finite numbers")
        corners.append(corner)
    for axis, lo, hi in zip("xyz", *corners):
        if not lo < hi:
            damaged(f"box.upper {axis} = {hi!r} is not above box.lower {axis} = {lo!r} (an inverted box)")


class RunFolder:
    """Read access to a run folder.  Raises UserError when ``path`` is not one; warns
    on stderr when the run is not complete (``warn``)."""

    def __init__(self, path: str | Path, warn: bool = True):
        self.path = Path(path)
        meta = self.path / META_NAME
        if not self.path.is_dir():
            raise UserError(f"{self.path} is not a folder; give the run folder that "
                            "'taichi-dem run' wrote (it holds run.json and particles.pvd)")
        if not meta.is_file():
            raise UserError(f"{self.path} is not a taichi_dem run folder: it has no {META_NAME}. "
                            "Give the folder that 'taichi-dem run' wrote (default runs/<case name>/)")
        try:
            self.meta = json.loads(meta.read_bytes().decode("utf-8"))
        except OSError as exc:
            raise UserError(f"cannot read {meta}: {exc.strerror}") from None
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise UserError(f"{meta} is not valid JSON ({exc}); the run folder is damaged") from None
        if not isinstance(self.meta, dict) or self.meta.get("format") != FORMAT_TAG:
            raise UserError(f"{meta} is not a taichi_dem run description (format tag missing)")
        check_meta(self.meta, meta)
        self.status, self.status_note = run_status(self.meta)
        if warn and self.status != "complete":
            print(f"taichi-dem: warning: {self.path} is an incomplete run ({self.status}"
                  f"{': ' + self.status_note if self.status_note else ''}); what it holds ends at its last frame",
                  file=sys.stderr)

    @property
    def pvd(self) -> Path:
        return self.path / PVD_NAME

    @property
    def species_names(self) -> list[str]:
        if "species" not in self.meta:
            raise UserError(f"{self.path / META_NAME} names no species; the run folder is damaged")
        return [s["name"] for s in self.meta["species"]]

    def frames(self) -> list[tuple[float, Path]]:
        """(simulated time, frame path) of every frame written so far."""
        if not self.pvd.is_file():
            raise UserError(f"{self.path} has no {PVD_NAME}: the run wrote no frame yet")
        return read_pvd(self.pvd)

    def load_frame(self, index: int) -> dict:
        """Snapshot dict of frame ``index`` (negative counts from the end), with ``t``."""
        frames = self.frames()
        if not frames:
            raise UserError(f"{self.pvd} lists no frames")
        try:
            t, path = frames[index]
        except IndexError:
            raise UserError(f"frame {index} does not exist: {self.path} has {len(frames)} "
                            f"frames (0 to {len(frames) - 1})") from None
        snap = read_frame(path)
        snap["t"] = t
        return snap

    def frame_at_time(self, time: float) -> int:
        """Index of the frame whose time is nearest ``time``."""
        frames = self.frames()
        return min(range(len(frames)), key=lambda k: abs(frames[k][0] - time))

    def images_dir(self) -> Path:
        d = self.path / "images"
        d.mkdir(exist_ok=True)
        return d

    def plots_dir(self) -> Path:
        d = self.path / "plots"
        d.mkdir(exist_ok=True)
        return d
