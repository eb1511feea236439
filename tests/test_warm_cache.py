"""``taichi-dem warm-cache``: compiles a case's kernels in memory, writing nothing else."""
import os
import subprocess
import sys

import pytest
import tomli_w

from builders import generated_case
from taichi_dem.cli import main


def test_warm_cache_runs_a_case_in_memory_and_writes_nothing_else(tmp_path, monkeypatch, capsys):
    case = tmp_path / "tiny.toml"
    case.write_text(tomli_w.dumps(generated_case(counts=(40, 6))))
    monkeypatch.chdir(tmp_path)
    assert main(["warm-cache", str(case)]) == 0
    out = capsys.readouterr().out
    assert f"warm-cache: {case}:" in out and "kernels cached in" in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tiny.toml"]


@pytest.mark.slow
def test_a_run_after_warm_cache_finds_its_kernels_cached(tmp_path):
    """Two fresh processes on an empty cache folder: warm-cache, then the run."""
    case = tmp_path / "tiny.toml"
    case.write_text(tomli_w.dumps(generated_case(counts=(40, 6))))
    cache = tmp_path / "cache"
    env = {**os.environ, "TAICHI_DEM_CACHE": str(cache)}

    def kernels():
        return {p.name for p in cache.glob("*.tic")}

    cli = [sys.executable, "-m", "taichi_dem"]
    done = subprocess.run([*cli, "warm-cache", str(case)], env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    warmed = kernels()
    assert warmed
    done = subprocess.run([*cli, "run", str(case), "--out", str(tmp_path / "run"), "--no-progress"], env=env,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    compiled_by_the_run = kernels() - warmed
    assert len(compiled_by_the_run) <= 0.1 * len(kernels()), (len(compiled_by_the_run), len(kernels()))
