"""Run the study's cases: one run folder per case and seed, as Dask tasks.

The folder of case ``c``, seed ``K`` is ``OUT/c/seedK/``; the run's console output goes
to ``OUT/logs/c_seedK.log``.  :func:`run_jobs` hands the runs to
:func:`taichi_dem.batch.executor.execute`: a complete run (its ``run.json`` says
``"status": "complete"`` and its resolved ``case.toml`` equals the case this call would
run: same case file, seed and ``--quick`` settings) is skipped; a complete run of other
settings stops the call unless ``overwrite``; a run stopped mid-soak is continued from
its checkpoint; any other folder is deleted and its run restarts from the beginning.  Runs start longest
first (spheres x steps); each is a fresh process on one thread inside a Dask worker,
and wall times go to ``OUT/timings.json`` (:mod:`taichi_dem.batch.timings`).

Every run of the study is in the precision ``matrix.STUDY_PRECISION`` (``reproduce
--precision`` chooses another), given to each run as the override
``execution.precision``, so that its run folder's ``case.toml`` records it; the case
files themselves leave precision to the engine's default (f64), which ``taichi-dem
run`` keeps.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..batch.executor import ClusterOptions, execute
from ..batch.runs import BatchRun
from ..batch.timings import TIMINGS_NAME, read_timings  # noqa: F401 - the study's timings file
from .matrix import STUDY_PRECISION, CaseSpec


def default_cases_dir() -> Path:
    """The repository's ``cases/`` (beside the package), else ``./cases``."""
    here = Path(__file__).resolve().parents[2] / "cases"
    return here if here.is_dir() else Path("cases")


def run_key(spec: CaseSpec, seed: int) -> str:
    """The key of a case's run at one seed (timings.json, the batch's task names): a
    case that shares another's runs (``CaseSpec.same_run_as``) has that case's key."""
    return f"{spec.run_name}/seed{seed}"


@dataclass(frozen=True)
class RunJob:
    """One run: a case of the matrix at one seed, in its own folder.  A case that is
    the same simulation as another (``CaseSpec.same_run_as``) gets that case's job:
    its file, folder and key, so that a study runs it once.  Its case is run with
    ``overrides`` (the quick variant's), then in ``precision``, at ``seed``."""

    spec: CaseSpec
    seed: int
    case_path: Path
    folder: Path
    overrides: tuple[str, ...] = ()
    precision: str = STUDY_PRECISION

    @property
    def key(self) -> str:
        return run_key(self.spec, self.seed)

    @property
    def all_overrides(self) -> list[str]:
        return [*self.overrides, f"execution.precision={self.precision}", f"seed={self.seed}"]

    def batch_run(self) -> BatchRun:
        return BatchRun(self.key, self.case_path, tuple(self.all_overrides), self.folder,
                        labels={"group": self.spec.group})

    def expected_case(self) -> dict:
        return self.batch_run().expected_case()

    def status(self) -> str:
        """'complete' (skip), 'missing', 'run with other settings', or why the folder
        must be rerun (:func:`taichi_dem.batch.runs.folder_status`)."""
        return self.batch_run().status()

    def cost_estimate(self) -> float:
        return self.batch_run().cost_estimate()


def make_jobs(specs: list[CaseSpec], seeds: int, out: Path, cases_dir: Path, quick=None,
              precision: str = STUDY_PRECISION) -> list[RunJob]:
    """The jobs of ``specs`` at seeds 1..``seeds``, each run in ``precision`` (checked
    with the rest of the case when a job's case is read)."""
    from .matrix import case_named

    jobs = []
    for spec in specs:
        ran = case_named(spec.same_run_as) if spec.same_run_as else spec
        case_path = cases_dir / ran.file_name
        overrides = tuple(quick.overrides(ran)) if quick else ()
        for seed in range(1, seeds + 1):
            jobs.append(RunJob(spec, seed, case_path, out / ran.name / f"seed{seed}", overrides, precision))
    return jobs


def distinct_runs(jobs: list[RunJob]) -> list[RunJob]:
    """The jobs with one job per run (key), the first of each, in order."""
    seen, out = set(), []
    for job in jobs:
        if job.key not in seen:
            seen.add(job.key)
            out.append(job)
    return out


@dataclass
class RunOutcome:
    job: RunJob
    state: str        # "skipped", "complete", "failed"
    wall_s: float     # this invocation's wall time (skipped: the recorded one, or nan)
    log: Path | None = None
    message: str = ""


def run_jobs(jobs: list[RunJob], out: Path, options: ClusterOptions | None = None, echo=print,
             overwrite: bool = False, on_ended=None) -> list[RunOutcome]:
    """Run every incomplete job on Dask; returns one outcome per job, in order.
    ``on_ended``: called with each job's key once its run is skipped or has ended.
    The call's record in timings.json names its groups and its jobs' precision."""
    groups = sorted({j.spec.group for j in jobs})
    precision = ", ".join(sorted({j.precision for j in jobs}))
    outcomes = execute([j.batch_run() for j in jobs], out, options, echo=echo, overwrite=overwrite,
                       invocation={"command": "reproduce", "groups": groups, "precision": precision},
                       on_outcome=None if on_ended is None else (lambda outcome: on_ended(outcome.run.key)))
    return [RunOutcome(job, o.state, o.wall_s, o.log, o.message) for job, o in zip(jobs, outcomes)]
