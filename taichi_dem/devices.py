"""Which accelerator Taichi finds here, and how much of its memory is in use.

Both questions are asked from outside the process that runs the engine:
- :func:`probe_gpu` initialises Taichi on ``arch=gpu`` in a subprocess, since Taichi
  runs one arch per process, and since a failed GPU initialisation can take the
  process down (on a machine without a GPU, ``ti.init(arch=ti.gpu)`` may fall back
  to the CPU with a warning, or crash while trying the GPU backends one by one);
- :func:`gpu_memory_used_mib` asks ``nvidia-smi`` (NVIDIA cards only) for each card's
  memory in use, whoever uses it: the CUDA context and Taichi's memory pool of every
  process on the card, not only the fields.
"""
from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass

# Taichi's CPU arches: a GPU request that ends on one of these found no GPU.
CPU_ARCHES = ("x64", "arm64")

_PROBE = """
import json, sys, taichi as ti
ti.init(arch=getattr(ti, sys.argv[1]), log_level="warn")
print(json.dumps({"arch": ti.lang.impl.current_cfg().arch.name, "version": ti.__version__}))
"""


@dataclass(frozen=True)
class GpuProbe:
    available: bool
    arch: str | None  # the arch Taichi chose (cuda, vulkan, ...; x64 where it fell back to the CPU)
    reason: str  # why not, or what was found


def probe_gpu(arch: str = "gpu", timeout: float = 120.0, python: str | None = None) -> GpuProbe:
    """Initialise Taichi with ``arch`` (gpu: the first GPU backend Taichi finds; or
    cuda, vulkan, ...) in a fresh process and report what it got."""
    cmd = [python or sys.executable, "-c", _PROBE, arch]
    call = f"ti.init(arch=ti.{arch})"
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return GpuProbe(False, None, f"{call} did not return within {timeout:g} s")
    # Taichi's warning lines, without their "[W date time pid]" prefix.
    warnings = [re.sub(r"^\[[WE] [^\]]*\]\s*", "", line.strip()) for line in done.stderr.splitlines()
                if line.startswith(("[W ", "[E ")) or "Error" in line]
    said = f" ({'; '.join(warnings[-2:])})" if warnings else ""
    if done.returncode != 0:
        how = f"was killed by signal {-done.returncode}" if done.returncode < 0 else f"exited {done.returncode}"
        return GpuProbe(False, None, f"{call} in a subprocess {how}{said}")
    try:
        found = json.loads(done.stdout.strip().splitlines()[-1])
    except (IndexError, ValueError):
        return GpuProbe(False, None, f"the GPU probe printed no result{said}")
    got = found["arch"]
    if got in CPU_ARCHES:
        return GpuProbe(False, got, f"{call}: Taichi {found['version']} found no GPU and fell back to {got}{said}")
    return GpuProbe(True, got, f"Taichi {found['version']} runs {call} on {got}")


def gpu_memory_used_mib() -> list[int] | None:
    """Memory in use on each NVIDIA card (MiB, nvidia-smi's memory.used), or None
    where nvidia-smi is missing or fails."""
    if shutil.which("nvidia-smi") is None:
        return None
    try:
        done = subprocess.run(["nvidia-smi", "--query-gpu=memory.used", "--format=csv,noheader,nounits"],
                              capture_output=True, text=True, timeout=20)
    except (OSError, subprocess.TimeoutExpired):
        return None
    if done.returncode != 0:
        return None
    try:
        return [int(float(v)) for v in done.stdout.split()]
    except ValueError:
        return None


def main() -> int:
    """``python -m taichi_dem.devices``: print Taichi's version and the GPU probe's
    answer as one JSON line."""
    import taichi

    probe = probe_gpu(timeout=15.0)
    print(json.dumps({"taichi_version": ".".join(map(str, taichi.__version__)), "available": probe.available,
                      "arch": probe.arch, "reason": probe.reason}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
