"""The suite's quick kernels against the optimised ones a user runs (runtime.COMPILE_ENV).

The suite compiles "quick" (Taichi's advanced IR passes off); a user's run compiles
"optimised".  The passes may only fold, forward and reorder what the kernels compute,
so on the swelling bed of test_step_paths.py, soaked 300 steps on the fused path, the
two agree to round-off: the same rebuilds and pairs, and the spheres within the
bounds that test puts on two launchers (it measures the same size of difference).
"""
import os
import subprocess
import sys

import numpy as np
import pytest
import tomli_w

import taichi_dem
from taichi_dem.runtime import COMPILE_ENV, compile_mode
from test_step_paths import STEPS, state_of, swelling_bed

SOAK_IN_A_PROCESS = """
import sys
import numpy as np
import taichi_dem
from taichi_dem.runtime import compile_mode
sys.path.insert(0, {tests!r})
from test_step_paths import state_of
sim = taichi_dem.Simulation(taichi_dem.load_case({case!r}))
sim.step({steps})
state = state_of(sim)
np.savez({out!r}, mode=compile_mode(), **state)
"""


def soaked_in_a_process(tmp_path, case_path, name, prelude=""):
    """The state after STEPS optimised steps of ``case_path`` in a process of its own
    whose script starts with ``prelude``."""
    out = tmp_path / f"{name}.npz"
    script = prelude + SOAK_IN_A_PROCESS.format(tests=os.path.dirname(__file__), case=str(case_path), steps=STEPS,
                                                out=str(out))
    done = subprocess.run([sys.executable, "-c", script], env={**os.environ, COMPILE_ENV: "optimised"},
                          capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    state = dict(np.load(out))
    assert str(state.pop("mode")) == "optimised"
    return state


WITH_CFG_PASS = """
import taichi as ti
_init = ti.init
ti.init = lambda *args, **kwargs: _init(*args, **{**kwargs, "cfg_optimization": True})
"""


@pytest.mark.slow  # four processes compile the optimised step
def test_optimised_kernels_without_the_cfg_pass_step_bit_for_bit_as_with_it(tmp_path):
    """runtime.ensure_taichi leaves out Taichi's control-flow-graph pass, which only
    forwards stores and drops dead ones: the fused step, on one worker and on a team of
    two, soaks the swelling bed to the same bits with the pass as without."""
    for workers in (1, 2):
        path = tmp_path / f"fused{workers}.toml"
        path.write_text(tomli_w.dumps(swelling_bed("fused", "dense", workers=workers)))
        without = soaked_in_a_process(tmp_path, path, f"without{workers}")
        with_pass = soaked_in_a_process(tmp_path, path, f"with{workers}", WITH_CFG_PASS)
        assert int(without["rebuilds"]) > 20
        for key in with_pass:
            np.testing.assert_array_equal(without[key], with_pass[key], err_msg=f"{workers} worker(s): {key}")


def test_quick_kernels_agree_with_optimised_ones_to_round_off(tmp_path):
    assert compile_mode() == "quick"
    case = swelling_bed("fused", "dense", workers=1)
    path = tmp_path / "paths.toml"
    path.write_text(tomli_w.dumps(case))
    optimised = soaked_in_a_process(tmp_path, path, "optimised")

    sim = taichi_dem.Simulation(taichi_dem.load_case(str(path)))
    sim.step(STEPS)
    quick = state_of(sim)
    sim.close()

    assert int(optimised["rebuilds"]) == quick["rebuilds"] > 20
    np.testing.assert_array_equal(optimised["pairs"], quick["pairs"])
    np.testing.assert_array_equal(optimised["radius"], quick["radius"])
    r = 2e-3
    assert np.abs(optimised["x"] - quick["x"]).max() < 1e-9 * r
    for key in ("v", "omega"):
        assert np.abs(optimised[key] - quick[key]).max() < 1e-9 * np.abs(quick[key]).max(), key
    assert np.abs(optimised["springs"] - quick["springs"]).max() < 1e-7 * np.abs(quick["springs"]).max()
