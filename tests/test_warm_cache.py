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
def test_runs_after_warm_cache_of_two_cases_find_their_kernels_cached(tmp_path):
    """Fresh processes on an empty cache folder: warm-cache of two cases, then a run of
    each (the second case's kernels must not depend on the first's fields)."""
    cases = []
    for name, counts in (("tiny", (40, 6)), ("other", (30, 8))):
        path = tmp_path / f"{name}.toml"
        path.write_text(tomli_w.dumps({**generated_case(counts=counts), "name": name}))
        cases.append(path)
    cache = tmp_path / "cache"
    env = {**os.environ, "TAICHI_DEM_CACHE": str(cache)}

    def kernels():
        return {p.name for p in cache.glob("*.tic")}

    cli = [sys.executable, "-m", "taichi_dem"]
    done = subprocess.run([*cli, "warm-cache", *map(str, cases)], env=env, capture_output=True, text=True,
                          timeout=900)
    assert done.returncode == 0, done.stderr
    said = [line.split(":")[1].strip() for line in done.stdout.splitlines() if line.startswith("warm-cache: ")]
    assert said[:2] == [str(c) for c in cases]
    for case in reversed(cases):
        warmed = kernels()
        assert warmed
        done = subprocess.run([*cli, "run", str(case), "--out", str(tmp_path / case.stem), "--no-progress"],
                              env=env, capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, done.stderr
        compiled_by_the_run = kernels() - warmed
        assert len(compiled_by_the_run) <= 0.1 * len(warmed) / 2, (case.stem, len(compiled_by_the_run))
