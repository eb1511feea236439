"""The one place where Taichi is initialised.

``ti.init`` must run once per process before any field is created.  The CLI, the
Python API and the test fixture all call :func:`ensure_taichi`; nothing calls
``ti.init`` at import.

Compiled kernels are kept in Taichi's offline cache, in the folder
:func:`kernel_cache_dir` names, so that a run does not compile the kernels a previous
run (or ``taichi-dem warm-cache``) already compiled, and the front end that turns
each kernel's Python into IR remembers what it reads again (kernel_source.py).
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from . import kernel_source
from .errors import UserError

_state = {"arch": None, "precision": None}

ARCHES = ("cpu", "gpu", "cuda", "vulkan", "metal")
# Floating-point precision of every real-valued field and kernel argument: the
# Taichi modules declare them as ``float``, which Taichi maps to ``default_fp``.
PRECISIONS = ("f64", "f32")
CACHE_ENV = "TAICHI_DEM_CACHE"
# How hard Taichi optimises the kernels it compiles: "optimised" (the default) runs
# its advanced IR passes, less its control-flow-graph pass (``cfg_optimization``,
# store forwarding and dead stores over the kernel's flow graph, which LLVM's own
# passes redo): without it a shape compiles faster, and its runs step to the same
# bits as fast (BENCHMARKS.md, "Measurements behind the defaults");
# "quick" skips them all, so that a kernel compiles about twice as fast and
# steps somewhat slower (BENCHMARKS.md, "Start-up and compilation").  The
# test suite compiles a kernel per engine it builds and runs each briefly, so it
# sets "quick"; its subprocesses inherit the variable.
COMPILE_ENV = "TAICHI_DEM_COMPILE"
COMPILE_MODES = ("optimised", "quick")


def kernel_cache_dir() -> Path:
    """The folder of Taichi's offline kernel cache for this installation.

    In order: the environment variable ``TAICHI_DEM_CACHE``; ``<checkout>/.cache/taichi``
    when the package runs from a checkout with its virtual environment beside it
    (``.venv/``, as ``scripts/setup.sh`` makes it); else the user's cache folder
    (``$XDG_CACHE_HOME/taichi_dem``, by default ``~/.cache/taichi_dem``).
    """
    chosen = os.environ.get(CACHE_ENV)
    if chosen:
        return Path(chosen).expanduser()
    checkout = Path(__file__).resolve().parent.parent
    if (checkout / ".venv").is_dir() and (checkout / "pyproject.toml").is_file():
        return checkout / ".cache" / "taichi"
    user_cache = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(user_cache) / "taichi_dem"


def ensure_taichi(arch: str = "cpu", debug: bool = False, threads: int | None = None,
                  precision: str = "f64") -> str:
    """Initialise Taichi once (f64 by default) and return the arch name in use.

    A second call with another arch or precision is an error: Taichi cannot switch
    either inside a process without losing every field already allocated.
    """
    import taichi as ti

    if _state["arch"] is not None:
        for name, wanted in (("arch", arch), ("precision", precision)):
            if wanted != _state[name]:
                raise RuntimeError(
                    f"Taichi already runs with {name} '{_state[name]}' in this process; "
                    f"cannot switch to '{wanted}'. Start a new process for another {name}."
                )
        return _state["arch"]
    if arch not in ARCHES:
        raise ValueError(f"arch must be one of {', '.join(ARCHES)}, got '{arch}'")
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {', '.join(PRECISIONS)}, got '{precision}'")
    kwargs = dict(default_fp=getattr(ti, precision), default_ip=ti.i32, debug=debug,
                  log_level=os.environ.get("TAICHI_DEM_LOG", "warn"),
                  offline_cache=True, offline_cache_file_path=str(kernel_cache_dir()),
                  advanced_optimization=compile_mode() == "optimised", cfg_optimization=False)
    if threads is not None and arch == "cpu":
        kwargs["cpu_max_num_threads"] = int(threads)
    kernel_source.remember()
    ti.init(arch=getattr(ti, arch), **kwargs)
    _state["arch"] = arch
    _state["precision"] = precision
    return arch


def compile_mode() -> str:
    """The compilation mode ``TAICHI_DEM_COMPILE`` names (default "optimised")."""
    mode = os.environ.get(COMPILE_ENV) or "optimised"
    if mode not in COMPILE_MODES:
        raise UserError(f"{COMPILE_ENV} must be one of {', '.join(COMPILE_MODES)}, got '{mode}'")
    return mode


def cpu_threads() -> int:
    """Threads of the CPU backend's pool in this process (all cores unless a thread
    count was given at the first initialisation)."""
    import taichi as ti

    return int(ti.lang.impl.current_cfg().cpu_max_num_threads)


def host_real():
    """The numpy dtype of the fields' reals (float32 in an f32 process)."""
    return np.float32 if _state["precision"] == "f32" else np.float64
