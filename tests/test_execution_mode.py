"""execution.mode = auto: which stepping a bed gets on which machine."""
import pytest

import taichi_dem
from builders import generated_case
from taichi_dem.engine import choose_mode, team_size


@pytest.fixture(scope="module")
def auto_case():
    return taichi_dem.load_case(generated_case(counts=(60, 10)))


@pytest.mark.parametrize("count", [1000, 100_000, 2_000_000])
@pytest.mark.parametrize("threads", [1, 2])
def test_up_to_two_cpu_threads_is_fused_at_any_size(auto_case, count, threads):
    assert choose_mode(auto_case, count, "cpu", threads) == "fused"


def test_more_threads_go_parallel_above_the_threshold(auto_case):
    above = auto_case.execution.parallel_above
    assert choose_mode(auto_case, above + 1, "cpu", 8) == "parallel"
    assert choose_mode(auto_case, above, "cpu", 8) == "fused"


def test_a_gpu_is_always_parallel_and_a_case_can_insist(auto_case):
    assert choose_mode(auto_case, 100, "cuda", None) == "parallel"
    forced = taichi_dem.load_case(generated_case(counts=(60, 10), execution={"mode": "parallel"}))
    assert choose_mode(forced, 100, "cpu", 1) == "parallel"



def test_the_fused_step_takes_a_worker_per_thread_it_may_use(auto_case, monkeypatch):
    import taichi_dem.arguments as arguments

    monkeypatch.setattr(arguments, "usable_cores", lambda: 4)
    monkeypatch.setattr(arguments, "idle_cores", lambda: 4)
    assert team_size(auto_case, "fused", "cpu", 4) == 4  # workers = 0: every thread of the pool
    assert team_size(auto_case, "fused", "cpu", 2) == 2
    assert team_size(auto_case, "fused", "cpu", 1) == 1
    monkeypatch.setattr(arguments, "idle_cores", lambda: 3)  # another program keeps a core busy
    assert team_size(auto_case, "fused", "cpu", 4) == 3
    monkeypatch.setattr(arguments, "usable_cores", lambda: 2)  # pinned to two cores: no third worker to wait for
    assert team_size(auto_case, "fused", "cpu", 4) == 2
    assert team_size(auto_case, "parallel", "cpu", 4) == 1  # the parallel launcher has no team
    assert team_size(auto_case, "fused", "cuda", 4) == 1


def test_a_case_sets_its_team_and_never_beyond_the_pool(monkeypatch):
    import taichi_dem.arguments as arguments

    monkeypatch.setattr(arguments, "usable_cores", lambda: 8)
    monkeypatch.setattr(arguments, "idle_cores", lambda: 1)  # a case's own count is taken as it stands
    for wanted, threads, team in ((1, 8, 1), (3, 8, 3), (16, 4, 4)):
        case = taichi_dem.load_case(generated_case(counts=(60, 10), execution={"workers": wanted}))
        assert team_size(case, "fused", "cpu", threads) == team
    with pytest.raises(taichi_dem.CaseError, match="execution.workers"):
        taichi_dem.load_case(generated_case(counts=(60, 10), execution={"workers": -1}))


def test_idle_cores_counts_the_cores_no_other_program_keeps_busy():
    import subprocess
    import sys
    import time
    from pathlib import Path

    import taichi_dem.arguments as arguments

    if not Path("/proc/stat").is_file() or arguments.usable_cores() < 2:
        pytest.skip("needs Linux's /proc/stat and two cores")
    arguments._idle.clear()
    quiet = arguments.idle_cores(0.3)
    if quiet < 2:
        arguments._idle.clear()
        pytest.skip("other programs keep this machine's cores busy")
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(0.3)
        arguments._idle.clear()
        loaded = arguments.idle_cores(0.3)
    finally:
        busy.kill()
        arguments._idle.clear()
    assert loaded <= quiet - 1  # the spinning program took a core


def test_idle_cores_measures_a_shortfall_again_and_leaves_out_steal(monkeypatch):
    """A count short of all the cores is measured again over a longer window, the
    larger kept (a blip does not halve a team; a busy core shows in both); the
    hypervisor's steal counts neither as busy nor as idle."""
    import io

    import taichi_dem.arguments as arguments

    monkeypatch.setattr(arguments, "usable_cores", lambda: 2)
    monkeypatch.setattr(arguments.os, "cpu_count", lambda: 2)
    for first, second, kept in [(1, 2, 2), (1, 1, 1), (2, None, 2)]:
        windows = []
        counts = iter([first, second])

        def measured(window, cores):
            windows.append(window)
            return next(counts)

        monkeypatch.setattr(arguments, "_idle_over", measured)
        arguments._idle.clear()
        assert arguments.idle_cores(0.1) == kept
        assert windows == ([0.1] if second is None else [0.1, pytest.approx(0.3)])
    monkeypatch.undo()
    monkeypatch.setattr(arguments.os, "cpu_count", lambda: 2)
    # over the window: 14 ticks idle, 2 user, 4 steal (of 20): all of the non-stolen time idle but 2 ticks
    lines = iter(["cpu  100 0 50 1000 0 0 0 10 0 0\n", "cpu  102 0 50 1014 0 0 0 14 0 0\n"])
    monkeypatch.setattr(arguments, "open", lambda *a, **k: io.StringIO(next(lines)), raising=False)
    assert arguments._idle_over(0.0, 2) == 2  # 14 / 16 of two cores; with steal counted busy, 14 / 20 -> 1
    arguments._idle.clear()


def test_fused_launches_of_any_length_give_the_same_numbers():
    # A fused launch runs each step's closing half kick in the next step's first pass;
    # one step per launch never merges a kick, so any difference shows a kick lost,
    # doubled or taken with the wrong forces.
    from test_grid import polydisperse_case

    swelling = {"law": "exponential", "rate": 5.0, "diameter_ratio": 2.0}
    base = polydisperse_case(300, 2.0, seed=5, swelling=swelling)
    runs = []
    for per_launch in (1, 7, 500):
        case = taichi_dem.load_case(base.to_dict(), overrides=["execution.mode=fused",
                                                               f"execution.steps_per_launch={per_launch}"])
        sim = taichi_dem.Simulation(case)
        sim.step(400)
        assert sim.engine.grid.rebuild_count[None] > 2 and len(sim.engine.contacts()) > 50
        runs.append(sim.particles())
        sim.close()
    for other in runs[1:]:
        for key in ("x", "v", "omega", "radius"):
            assert (other[key] == runs[0][key]).all(), key


def test_a_run_counts_its_idle_cores_before_its_drawing_process_starts(tmp_path, monkeypatch):
    """The drawing process starts up at nice 0 before it lowers its priority: counted
    after it, its start-up could take a core from the team, so run_case makes the
    simulation (whose engine counts the idle cores, team_size) before the drawer."""
    import taichi_dem.arguments as arguments
    import taichi_dem.commands.run as run_command
    import taichi_dem.simulation as simulation

    order = []

    class Drawer:
        def __enter__(self):
            return self

        def __exit__(self, *exc):
            pass

        def draw(self, out):
            order.append("draw")

    class Simulation:
        def __init__(self, case, **kwargs):
            self.case = case
            team_size(case, "fused", "cpu", 2, wanted=kwargs.get("workers", 0))  # as its Engine does
            order.append("simulation")

        def run(self, out, **kwargs):
            return out

    monkeypatch.setattr(arguments, "idle_cores", lambda window=0.1: order.append("idle") or 2)
    monkeypatch.setattr(run_command, "drawer_for", lambda case, *a, **k: order.append("drawer") or Drawer())
    monkeypatch.setattr(simulation, "Simulation", Simulation)
    case = taichi_dem.load_case(generated_case(counts=(60, 10)))
    run_command.run_case(case, tmp_path / "team")
    assert order == ["idle", "simulation", "drawer", "draw"]
