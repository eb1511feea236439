"""One run of a batch: a case file, its overrides and the run folder it fills.

A run folder is **complete** when its ``run.json`` says ``"status": "complete"``, it
has ``indices.csv``, and the resolved case it wrote (``case.toml``) equals the case
that the file and overrides give now.  A complete folder whose case differs holds
another run: it is never replaced without being asked (``--overwrite``).  Any other
folder (missing, ``running`` after a kill, ``interrupted``, ``failed``, damaged) is
incomplete: its run starts again from the beginning, or continues from its checkpoint
where an interrupted run kept one (:mod:`taichi_dem.batch.task`).
"""
from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path

COMPLETE = "complete"
OTHER_SETTINGS = "run with other settings"
MISSING = "missing"

_UNSAFE = re.compile(r"[^A-Za-z0-9._=+-]")


def safe_name(text: str) -> str:
    """``text`` with every character outside ``A-Z a-z 0-9 . _ = + -`` replaced by ``_``
    (a name that every file system and shell takes as it is)."""
    return _UNSAFE.sub("_", text)


@dataclass(frozen=True)
class BatchRun:
    """One run: ``case_path`` with ``overrides`` (``KEY=VALUE`` strings, as ``--set``)
    into ``folder``.  ``key`` names it in progress lines and in ``timings.json``;
    ``labels`` are free extra fields kept with its wall time (a study group, a grid
    point)."""

    key: str
    case_path: Path
    overrides: tuple[str, ...]
    folder: Path
    labels: dict = field(default_factory=dict, compare=False, hash=False)

    def expected_case(self) -> dict:
        """The resolved case this run writes (``case.toml``), as a dict."""
        from ..config import load_case

        return load_case(self.case_path, overrides=list(self.overrides)).to_dict()

    def status(self) -> str:
        """:data:`COMPLETE` (skip it), :data:`OTHER_SETTINGS` (a complete run of another
        case: keep it unless told to overwrite), :data:`MISSING`, or why the folder is
        incomplete."""
        return folder_status(self.folder, self.expected_case)

    def cost_estimate(self) -> float:
        """Sphere-steps of soaking plus about one second of settling: the order of
        submission, longest first."""
        from ..config import load_case

        case = load_case(self.case_path, overrides=list(self.overrides))
        return case.particle_count() * (case.time.soak + 1.0) / case.time_step()

    @property
    def log_name(self) -> str:
        return safe_name(self.key.replace("/", "_")) + ".log"


def folder_status(folder: Path, expected_case) -> str:
    """The state of ``folder`` against the resolved case ``expected_case()`` (a callable,
    so that a missing or failed folder costs no case loading)."""
    folder = Path(folder)
    meta_path = folder / "run.json"
    if not meta_path.is_file():
        return MISSING if not folder.exists() else "no run.json"
    try:
        meta = json.loads(meta_path.read_text())
    except (OSError, json.JSONDecodeError):
        return "damaged run.json"
    if meta.get("status") != "complete":
        return f"status {meta.get('status', 'unknown')!r}"
    if not (folder / "indices.csv").is_file():
        return "no indices.csv"
    try:
        from .._toml import tomllib

        from ..config import load_case

        written = load_case(tomllib.loads((folder / "case.toml").read_text())).to_dict()
    except Exception:  # noqa: BLE001 - any unreadable case means: run again
        return "unreadable case.toml"
    return COMPLETE if written == expected_case() else OTHER_SETTINGS
