"""The one place where Taichi is initialised.

``ti.init`` must run once per process before any field is created.  The CLI, the
Python API and the test fixture all call :func:`ensure_taichi`; nothing calls
``ti.init`` at import.
"""
from __future__ import annotations

import os

_state = {"arch": None}

ARCHES = ("cpu", "gpu", "cuda", "vulkan", "metal")


def ensure_taichi(arch: str = "cpu", debug: bool = False, threads: int | None = None) -> str:
    """Initialise Taichi once (f64 by default) and return the arch name in use.

    A second call with another arch is an error: Taichi cannot switch arch inside a
    process without losing every field already allocated.
    """
    import taichi as ti

    if _state["arch"] is not None:
        if arch != _state["arch"]:
            raise RuntimeError(
                f"Taichi already runs on arch '{_state['arch']}' in this process; "
                f"cannot switch to '{arch}'. Start a new process for another arch."
            )
        return _state["arch"]
    if arch not in ARCHES:
        raise ValueError(f"arch must be one of {', '.join(ARCHES)}, got '{arch}'")
    kwargs = dict(default_fp=ti.f64, default_ip=ti.i32, debug=debug,
                  log_level=os.environ.get("TAICHI_DEM_LOG", "warn"))
    if threads is not None and arch == "cpu":
        kwargs["cpu_max_num_threads"] = int(threads)
    ti.init(arch=getattr(ti, arch), **kwargs)
    _state["arch"] = arch
    return arch
