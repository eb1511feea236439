"""How a batch shares its host's cores with its runs: a run draws on a second process
(render/drawing.py) only where the workers leave a core idle, and otherwise leaves its
drawing to its worker; the choice reaches each run's process, and the LocalCluster's
own periodic work is kept small."""
import os
from pathlib import Path

import pytest

from taichi_dem.batch import executor, task
from taichi_dem.batch.executor import ClusterOptions
from taichi_dem.batch.runs import BatchRun

CASE = Path(__file__).resolve().parents[2] / "cases" / "demo.toml"


@pytest.mark.parametrize("options, runs, idle", [
    (ClusterOptions(), 5, False),                   # one single-threaded worker per core
    (ClusterOptions(jobs=2), 5, False),
    (ClusterOptions(), 1, True),                    # one run to do: the other core is left
    (ClusterOptions(jobs=1), 5, True),              # a core left to the drawing
    (ClusterOptions(jobs=1, threads=2), 5, False),  # a run's threads take it
    (ClusterOptions(jobs=1, scheduler="tcp://head:8786"), 1, False),  # a cluster's workers fill their hosts
])
def test_a_second_drawing_process_only_where_the_workers_leave_a_core_idle(monkeypatch, tmp_path, options, runs,
                                                                             idle):
    monkeypatch.setattr(executor, "machine_cores", lambda: 2)
    assert options.leaves_cores_idle(runs) is idle
    request = executor._request(BatchRun("a/seed1", CASE, (), tmp_path / "a"), tmp_path, options,
                                not options.leaves_cores_idle(runs))
    assert request["draw_in_worker"] is not idle
    assert task.server_request(request, tmp_path / "staged", False, tmp_path / "log")["draw"] is idle
    assert ("--no-drawing" in task.child_command(request, tmp_path / "staged")) is not idle


@pytest.mark.parametrize("flag, draws", [([], True), (["--no-drawing"], False)])
def test_the_run_process_draws_unless_its_worker_will(monkeypatch, tmp_path, flag, draws):
    import taichi_dem.commands.run as run_command

    seen = {}

    def run_simulation(simulation, out, **options):
        seen.update(options)
        return out

    monkeypatch.setattr(run_command, "simulation_for", lambda case, out, *args: type("S", (), {"engine": None}))
    monkeypatch.setattr(run_command, "run_simulation", run_simulation)
    monkeypatch.setattr(task, "_die_with_parent", lambda pid: None)
    argv = ["--case", str(CASE), "--out", str(tmp_path / "run"), "--parent-pid", str(os.getppid())] + flag
    assert task.main(argv) == 0
    assert seen["draw"] is draws


def test_the_local_cluster_runs_without_the_periodic_work_a_batch_does_not_need():
    """QUIET_CLUSTER reaches the scheduler and the workers of the LocalCluster: no
    statistical profiler, and the ticks and monitors at their slower intervals (ms).
    The callbacks' names are distributed's own (2026.11): a new version may rename them."""
    with executor.dask_client(ClusterOptions(jobs=1, dashboard=None), echo=lambda *_: None) as client:
        workers = client.run(lambda dask_worker: {k: c.callback_time for k, c in dask_worker.periodic_callbacks.items()})
        scheduler = client.run_on_scheduler(
            lambda dask_scheduler: {k: c.callback_time for k, c in dask_scheduler.periodic_callbacks.items()})
    (worker,) = workers.values()
    assert not [k for k in worker if "profile" in k]
    assert (worker["memory_monitor"], worker["tick"], worker["monitor"]) == (1000, 1000, 5000)
    assert (scheduler["tick"], scheduler["monitor"]) == (1000, 5000)
