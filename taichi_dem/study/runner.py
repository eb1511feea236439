"""Run the study's cases: one run folder per case and seed, J runs at a time.

Each run is a subprocess ``python -m taichi_dem.cli run CASE --out DIR --set seed=K
--no-progress`` (with ``--threads 1`` when several run at once), so runs share
nothing and one failing run does not stop the others.  The folder of case ``c``,
seed ``K`` is ``OUT/c/seedK/``; the subprocess's output goes to ``OUT/logs/``.

A run is **complete** when its ``run.json`` says ``"status": "complete"`` and the
resolved case it wrote (``case.toml``) equals the case this invocation would run
(same case file, seed and ``--quick`` settings): it is skipped.  Any other folder
(missing, ``running`` after an interruption, ``failed``, or run with other settings)
is deleted and its run restarts from the beginning: the engine keeps no checkpoints,
so "resuming" a study means rerunning its incomplete runs, never continuing one.

Jobs start longest first (estimated from spheres x steps) so that the long runs do not
all end up at the tail.  Wall times are kept in ``OUT/timings.json``, with the
machine's 1-minute load average sampled every 5 s while runs go (a load above the
number of jobs means other work shared the cores and inflated the wall times).
"""
from __future__ import annotations

import datetime
import json
import math
import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from ..io.run_folder import write_json_atomic
from .matrix import CaseSpec, QuickSettings

TIMINGS_NAME = "timings.json"


def default_cases_dir() -> Path:
    """The repository's ``cases/`` (beside the package), else ``./cases``."""
    here = Path(__file__).resolve().parents[2] / "cases"
    return here if here.is_dir() else Path("cases")


@dataclass(frozen=True)
class RunJob:
    """One run: a case of the matrix at one seed, in its own folder."""

    spec: CaseSpec
    seed: int
    case_path: Path
    folder: Path
    overrides: tuple[str, ...] = ()

    @property
    def key(self) -> str:
        return f"{self.spec.name}/seed{self.seed}"

    @property
    def all_overrides(self) -> list[str]:
        return [*self.overrides, f"seed={self.seed}"]

    def expected_case(self) -> dict:
        from ..config import load_case

        return load_case(self.case_path, overrides=self.all_overrides).to_dict()

    def status(self) -> str:
        """'complete' (skip), 'missing', or why the folder must be rerun."""
        meta_path = self.folder / "run.json"
        if not meta_path.is_file():
            return "missing"
        try:
            meta = json.loads(meta_path.read_text())
        except (OSError, json.JSONDecodeError):
            return "damaged run.json"
        if meta.get("status") != "complete":
            return f"status {meta.get('status', 'unknown')!r}"
        if not (self.folder / "indices.csv").is_file():
            return "no indices.csv"
        try:
            import tomllib

            from ..config import load_case

            written = load_case(tomllib.loads((self.folder / "case.toml").read_text())).to_dict()
        except Exception:  # noqa: BLE001 - any unreadable case means: run again
            return "unreadable case.toml"
        if written != self.expected_case():
            return "run with other settings"
        return "complete"

    def command(self, threads: int | None) -> list[str]:
        cmd = [sys.executable, "-m", "taichi_dem.cli", "run", str(self.case_path), "--out", str(self.folder),
               "--no-progress"]
        for o in self.all_overrides:
            cmd += ["--set", o]
        if threads:
            cmd += ["--threads", str(threads)]
        return cmd

    def cost_estimate(self) -> float:
        """Sphere-steps of soaking (plus ~1 s of settling), for ordering the jobs."""
        from ..config import load_case

        case = load_case(self.case_path, overrides=self.all_overrides)
        return case.particle_count() * (case.time.soak + 1.0) / case.time_step()


def make_jobs(specs: list[CaseSpec], seeds: int, out: Path, cases_dir: Path,
              quick: QuickSettings | None = None) -> list[RunJob]:
    jobs = []
    for spec in specs:
        case_path = cases_dir / spec.file_name
        overrides = tuple(quick.overrides(spec)) if quick else ()
        for seed in range(1, seeds + 1):
            jobs.append(RunJob(spec, seed, case_path, out / spec.name / f"seed{seed}", overrides))
    return jobs


def package_source_hash() -> str:
    """A short hash of the package's Python sources now: runs that started with
    different hashes ran different code (e.g. an engine edited while a study ran)."""
    import hashlib

    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(str(path.relative_to(root)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:12]


def read_timings(out: Path) -> dict:
    path = out / TIMINGS_NAME
    if path.is_file():
        try:
            return json.loads(path.read_text())
        except json.JSONDecodeError:
            pass
    return {"runs": {}, "invocations": []}


@dataclass
class RunOutcome:
    job: RunJob
    state: str        # "skipped", "complete", "failed"
    wall_s: float     # this invocation's wall time (skipped: the recorded one, or nan)
    log: Path | None = None


def run_jobs(jobs: list[RunJob], out: Path, parallel: int = 1, echo=print) -> list[RunOutcome]:
    """Run every incomplete job, ``parallel`` at a time; returns one outcome per job."""
    out.mkdir(parents=True, exist_ok=True)
    timings = read_timings(out)
    outcomes: dict[str, RunOutcome] = {}
    pending = []
    for job in jobs:
        state = job.status()
        if state == "complete":
            recorded = timings["runs"].get(job.key, {}).get("wall_s", math.nan)
            outcomes[job.key] = RunOutcome(job, "skipped", recorded)
            echo(f"skip {job.key}: complete in {job.folder}")
        else:
            if job.folder.exists():
                echo(f"rerun {job.key} from its start ({state})")
                shutil.rmtree(job.folder)
            pending.append(job)
    pending.sort(key=lambda j: -j.cost_estimate())
    threads = 1 if parallel > 1 else None
    logs = out / "logs"
    logs.mkdir(exist_ok=True)
    running: list[tuple[RunJob, subprocess.Popen, float, Path, object]] = []
    started_all = time.perf_counter()
    load_samples: list[float] = []
    code_hashes: dict[str, str] = {}
    next_load_sample = started_all
    while pending or running:
        if hasattr(os, "getloadavg") and time.perf_counter() >= next_load_sample:
            load_samples.append(os.getloadavg()[0])  # machine load: other users inflate wall times
            next_load_sample += 5.0
        while pending and len(running) < parallel:
            job = pending.pop(0)
            job.folder.parent.mkdir(parents=True, exist_ok=True)
            log_path = logs / f"{job.spec.name}_seed{job.seed}.log"
            fh = open(log_path, "w")
            echo(f"run  {job.key} -> {job.folder}")
            proc = subprocess.Popen(job.command(threads), stdout=fh, stderr=subprocess.STDOUT,
                                    env={**os.environ, "PYTHONUNBUFFERED": "1"})
            code_hashes[job.key] = package_source_hash()
            running.append((job, proc, time.perf_counter(), log_path, fh))
        time.sleep(0.1)
        still = []
        for job, proc, started, log_path, fh in running:
            rc = proc.poll()
            if rc is None:
                still.append((job, proc, started, log_path, fh))
                continue
            fh.close()
            wall = time.perf_counter() - started
            ok = rc == 0 and job.status() == "complete"
            outcomes[job.key] = RunOutcome(job, "complete" if ok else "failed", wall, log_path)
            if ok:
                timings["runs"][job.key] = {"wall_s": wall, "group": job.spec.group, "code": code_hashes[job.key],
                                            "finished": datetime.datetime.now().isoformat(timespec="seconds")}
                write_json_atomic(out / TIMINGS_NAME, timings)
                echo(f"done {job.key} in {wall:.1f} s")
            else:
                echo(f"FAILED {job.key} (exit status {rc}); see {log_path}")
        running = still
    elapsed = time.perf_counter() - started_all
    executed = [o for o in outcomes.values() if o.state != "skipped"]
    timings["invocations"].append({
        "finished": datetime.datetime.now().isoformat(timespec="seconds"),
        "elapsed_s": elapsed, "jobs": parallel, "runs_executed": len(executed),
        "runs_skipped": len(outcomes) - len(executed),
        "groups": sorted({o.job.spec.group for o in outcomes.values()}),
        "load_average_mean": (sum(load_samples) / len(load_samples)) if load_samples else None,
        "load_average_max": max(load_samples) if load_samples else None,
        "cores": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
    })
    write_json_atomic(out / TIMINGS_NAME, timings)
    return [outcomes[j.key] for j in jobs]
