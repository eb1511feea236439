"""What Taichi's front end reads again for every kernel: remembered once per process.

Taichi 1.7 turns each kernel into its IR from the Python source on every process
start, offline cache or not (the cache keeps only the compiled machine code, keyed
by that IR).  Two parts of that front end repeat the same work many times, because a
``ti.func`` is inlined at each call and our step unrolls its phases with
``ti.static``:

- for every AST node it visits, it builds the message that locates the node in its
  file (file, line, the line's text wrapped at 80 columns and a caret line under the
  node), used only if compiling the node fails;
- for every inlined call it finds the function's source lines again.

Both answers depend only on where the node or function is, so :func:`remember`
keeps each the first time it is made and hands back the same string or lines after
that.  Kernels, their IR, their cache keys and their error messages are unchanged;
the front end's time per process falls by more than half (BENCHMARKS.md, "Start-up
and compilation").
Applied by :func:`runtime.ensure_taichi` before ``ti.init``, only to the Taichi
version it was checked against; with another it does nothing.
"""
from __future__ import annotations

CHECKED_VERSION = (1, 7, 4)
_state = {"applied": False, "positions": {}, "sources": {}, "check": False, "hits": 0}


def position_key(ctx, node) -> tuple:
    """Everything a node's position message is made of: its function's file, first
    line, name and indent, and the node's kind and extent (a block's head ends
    before its body's first line)."""
    body = getattr(node, "body", None)
    first_body_line = body[0].lineno if isinstance(body, list) and body else None
    return (ctx.file, ctx.lineno_offset, ctx.func.func.__name__, ctx.indent, type(node).__name__,
            node.lineno, node.end_lineno, node.col_offset, node.end_col_offset, first_body_line)


def remember() -> bool:
    """Install the two memos into Taichi's front end (once per process); True when
    installed, False on a Taichi version other than the one checked."""
    if _state["applied"]:
        return True
    import taichi as ti
    from taichi.lang import kernel_impl
    from taichi.lang.ast import ast_transformer_utils

    if tuple(ti.__version__) != CHECKED_VERSION:
        return False
    context = ast_transformer_utils.ASTTransformerContext
    made_position = context.get_pos_info
    find_lines = kernel_impl.getsourcelines

    def get_pos_info(ctx, node):
        key = position_key(ctx, node)
        known = _state["positions"].get(key)
        if known is None:
            known = _state["positions"][key] = made_position(ctx, node)
        else:
            _state["hits"] += 1
            if _state["check"] and known != made_position(ctx, node):
                raise AssertionError(f"remembered source position differs for {key}")
        return known

    def getsourcelines(obj):
        known = _state["sources"].get(obj)
        if known is None:
            known = _state["sources"][obj] = find_lines(obj)
        lines, first = known
        return list(lines), first

    context.get_pos_info = get_pos_info
    kernel_impl.getsourcelines = getsourcelines
    _state["applied"] = True
    return True
