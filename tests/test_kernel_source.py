"""The front end's memos (kernel_source.py): what they hand back is what Taichi makes."""
import pytest
import taichi as ti

from taichi_dem import kernel_source


def test_the_memos_are_installed_on_the_checked_taichi():
    from taichi.lang import kernel_impl
    from taichi.lang.ast import ast_transformer_utils

    assert tuple(ti.__version__) == kernel_source.CHECKED_VERSION
    assert kernel_source.remember()
    assert ast_transformer_utils.ASTTransformerContext.get_pos_info.__module__ == kernel_source.__name__
    assert kernel_impl.getsourcelines.__module__ == kernel_source.__name__


@ti.func
def _spring(x, stiffness):
    force = -stiffness * x
    if force > 0.0:
        force = force * 0.5
    return force


@ti.kernel
def _springs_inlined(x: ti.types.ndarray(), out: ti.types.ndarray()):
    for i in range(x.shape[0]):
        total = 0.0
        for k in ti.static(range(4)):  # the same ti.func inlined four times, as a step's phases are
            total += _spring(x[i], float(k + 1))
        out[i] = total


def test_remembered_positions_equal_the_ones_taichi_makes(monkeypatch):
    """With the check on, every remembered message is made again and compared."""
    import numpy as np

    monkeypatch.setitem(kernel_source._state, "check", True)
    hits = kernel_source._state["hits"]
    x = np.array([-1.0, 2.0])
    out = np.zeros(2)
    _springs_inlined(x, out)
    assert kernel_source._state["hits"] > hits  # the inlined copies were looked up, not made
    expected = [sum(-(k + 1) * v * (0.5 if -(k + 1) * v > 0 else 1.0) for k in range(4)) for v in x]
    assert out.tolist() == pytest.approx(expected)


@ti.func
def _broken(x):
    return x + undefined_name  # noqa: F821


@ti.kernel
def _calls_broken_twice(x: float) -> float:
    total = 0.0
    for k in ti.static(range(2)):
        total += _broken(x)
    return total


def test_a_compile_error_still_names_the_file_line_and_code():
    with pytest.raises(Exception) as failure:
        _calls_broken_twice(1.0)
    message = str(failure.value)
    assert "test_kernel_source.py" in message and "undefined_name" in message
    assert "return x + undefined_name" in message
