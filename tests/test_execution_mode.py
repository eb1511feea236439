"""execution.mode = auto: which stepping a bed gets on which machine."""
import pytest

import taichi_dem
from builders import generated_case
from taichi_dem.engine import choose_mode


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

