"""Start-up and compilation: what a process pays before its first step.

Each row is a fresh process that builds the study's SR 2 mixed bed (2247 spheres,
the packaged `mixed_sr2` case, its settling cut to one check as `taichi-dem
warm-cache` does), prepares it and steps it, on one worker:

- front end: CPU time Taichi spends turning the kernels' Python into IR
  (`Kernel.materialize`), paid by every process, cached or not;
- first steps: wall time from before `ti.init` to the end of 5 soaking steps after
  the preparation (imports of taichi_dem and the bed's generation included), cold
  (an empty kernel cache: every kernel compiled) and warm (the cache the cold row
  filled);
- stepping: wall time per step of the next `--steps` soaking steps (the bed is still
  falling: a cost to compare between rows, not the settled bed's).

Rows: the default ("optimised" kernels, the front end's memos of kernel_source.py on),
`TAICHI_DEM_COMPILE=quick` (what the test suite compiles), and the memos off; with
`--baseline CHECKOUT`, also the default's cold and warm rows of that checkout's code,
in the same script run.

    python benchmarks/startup_bench.py [--steps 2000] [--baseline CHECKOUT]   # writes docs/startup-benchmarks.md
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "startup-benchmarks.md"
RESULTS = ROOT / "benchmarks" / "results" / "startup.json"

CHILD = r"""
import json, sys, time
started = time.perf_counter()
memos, steps = sys.argv[1] == "on", int(sys.argv[2])
from taichi_dem import kernel_source
if not memos:
    kernel_source._state["applied"] = True  # ensure_taichi then installs nothing
from taichi.lang import kernel_impl
front = [0.0]
materialize = kernel_impl.Kernel.materialize
def timed(self, *a, **kw):
    t = time.process_time()
    try:
        return materialize(self, *a, **kw)
    finally:
        front[0] += time.process_time() - t
kernel_impl.Kernel.materialize = timed
from taichi_dem.runtime import ensure_taichi, compile_mode
ensure_taichi("cpu")
from taichi_dem.catalog import resolve_case
from taichi_dem.commands.warm_cache import SHORT_SETTLING
from taichi_dem.config import load_case
from taichi_dem.simulation import Simulation
case = load_case(resolve_case("mixed_sr2"), overrides=SHORT_SETTLING + ["execution.workers=1"])
sim = Simulation(case)
sim.prepare()
sim.step(5)
first = time.perf_counter() - started
t = time.perf_counter()
sim.step(steps)
stepping = (time.perf_counter() - t) / steps
sim.close()
print(json.dumps({"compile": compile_mode(), "memos": memos, "front_end_s": front[0], "first_steps_s": first,
                  "step_us": stepping * 1e6}))
"""


def child(memos: bool, compile_mode: str, cache: Path, steps: int, checkout: Path = ROOT) -> dict:
    """One row's process, on ``checkout``'s code (a baseline needs the child's imports:
    the front-end memos, warm-cache's short settling, ``execution.workers``)."""
    env = {**checkout_env(checkout, cache), "TAICHI_DEM_COMPILE": compile_mode}
    done = subprocess.run([sys.executable, "-c", CHILD, "on" if memos else "off", str(steps)], env=env,
                          capture_output=True, text=True, cwd=checkout)
    if done.returncode != 0:
        raise RuntimeError(f"{checkout}: {done.stderr[-3000:]}")
    return {**json.loads(done.stdout.strip().splitlines()[-1]), "code": commit_of(checkout) or checkout.name,
            "ours": checkout == ROOT}


def checkout_env(checkout: Path, cache: Path, on_path: bool = True) -> dict:
    """The environment of a process of ``checkout``'s code on the kernel cache folder
    ``cache``: TAICHI_DEM_CACHE, and for a checkout older than that variable Taichi's
    own (its default folder would be warm from earlier calls); with ``on_path``, the
    checkout first on PYTHONPATH."""
    env = {**os.environ, "TAICHI_DEM_CACHE": str(cache)}
    runtime = checkout / "taichi_dem" / "runtime.py"
    if not (runtime.is_file() and "TAICHI_DEM_CACHE" in runtime.read_text()):
        env["TI_OFFLINE_CACHE_FILE_PATH"] = str(cache)
    if on_path:
        env["PYTHONPATH"] = os.pathsep.join([str(checkout)] + [p for p in [os.environ.get("PYTHONPATH")] if p])
    return env


def commit_of(checkout: Path) -> str:
    """``checkout``'s commit and its date ("" outside git)."""
    return subprocess.run(["git", "-C", str(checkout), "log", "-1", "--format=%h %cs"], capture_output=True,
                          text=True).stdout.strip()


def load() -> float:
    return os.getloadavg()[0]


def measure(steps: int, baseline: Path | None = None) -> dict:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for cache_state in ("cold", "warm") if baseline else ():  # first: a baseline that fails, fails early
            before = load()
            r = child(True, "optimised", Path(tmp) / "baseline", steps, baseline)
            rows.append({**r, "cache": cache_state, "load_before": before, "load_after": load()})
            print(rows[-1], flush=True)
        for compile_mode in ("optimised", "quick"):
            cache = Path(tmp) / compile_mode
            for cache_state in ("cold", "warm"):
                before = load()
                r = child(True, compile_mode, cache, steps)
                rows.append({**r, "cache": cache_state, "load_before": before, "load_after": load()})
                print(rows[-1], flush=True)
        before = load()
        r = child(False, "optimised", Path(tmp) / "optimised", steps)
        rows.append({**r, "cache": "warm", "load_before": before, "load_after": load()})
        print(rows[-1], flush=True)
    from taichi_dem.commands.bench import machine  # one description of the machine

    return {"machine": machine(), "steps": steps, "rows": rows}


def write_doc(data: dict, path: Path = DOC) -> None:
    rows = data["rows"]
    def is_ours(r):
        return r.get("ours", True)  # results from before the baseline rows are all ours

    table = ["| code | kernels | front-end memos | kernel cache | load before / after | front end (CPU s) | "
             "to the first steps (s) | stepping (us/step) |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        code = r.get("code", "") + ("" if is_ours(r) else " (baseline)")
        table.append(f"| {code} | {r['compile']} | {'on' if r['memos'] else 'off'} | {r['cache']} | "
                     f"{r['load_before']:.2f} / {r['load_after']:.2f} | {r['front_end_s']:.2f} | "
                     f"{r['first_steps_s']:.2f} | {r['step_us']:.0f} |")

    def pick(compile_mode, cache, memos=True, ours=True):
        return next(r for r in rows if r["compile"] == compile_mode and r["cache"] == cache and r["memos"] == memos
                    and is_ours(r) == ours)

    opt_cold, opt_warm = pick("optimised", "cold"), pick("optimised", "warm")
    quick_cold, quick_warm = pick("quick", "cold"), pick("quick", "warm")
    bare = pick("optimised", "warm", memos=False)
    compile_opt = opt_cold["first_steps_s"] - opt_warm["first_steps_s"]
    compile_quick = quick_cold["first_steps_s"] - quick_warm["first_steps_s"]
    lines = [
        f"- Compiling the case's kernels (cold minus warm): optimised {compile_opt:.1f} s, quick "
        f"{compile_quick:.1f} s ({compile_opt / compile_quick:.1f}x faster); a step of the quick kernels costs "
        f"{quick_warm['step_us'] / opt_warm['step_us']:.2f}x the optimised one's (the two warm optimised rows, "
        f"the same kernels, step at {opt_warm['step_us']:.0f} and {bare['step_us']:.0f} us: one stepping figure "
        "is only as good as this machine's noise).",
        f"- The front end's memos: {bare['front_end_s']:.2f} -> {opt_warm['front_end_s']:.2f} CPU s per process "
        f"({bare['front_end_s'] / opt_warm['front_end_s']:.1f}x), to the first steps {bare['first_steps_s']:.2f} -> "
        f"{opt_warm['first_steps_s']:.2f} s with a warm cache.",
    ]
    if not all(is_ours(r) for r in rows):
        cold, warm = pick("optimised", "cold", ours=False), pick("optimised", "warm", ours=False)
        lines.append(f"- Against the baseline {cold['code']} (optimised, same script run): to the first steps cold "
                     f"{cold['first_steps_s']:.1f} -> {opt_cold['first_steps_s']:.1f} s, warm "
                     f"{warm['first_steps_s']:.2f} -> {opt_warm['first_steps_s']:.2f} s; compiling "
                     f"{cold['first_steps_s'] - warm['first_steps_s']:.1f} -> {compile_opt:.1f} s.")
    path.write_text(
        "## Start-up and compilation\n\n"
        "Regenerate with `python benchmarks/startup_bench.py` (benchmarks/results/startup.json; "
        "`--from-json` rewrites this page from it). " + _unwrapped(__doc__.split("\n\n")[1]) + "\n\n"
        + _unwrapped(__doc__.split("\n\n")[2]) + "\n\n"
        f"Machine: {data['machine']}; {data['steps']} steps per stepping figure.\n\n"
        + "\n".join(table) + "\n\n" + "\n".join(lines) + "\n\n"
        "Taichi keys a compiled kernel by its IR, which names the fields it reads by their number in the "
        "process and their shapes, so a kernel compiled for one engine serves a later process that builds a "
        "case of the same shape (`taichi-dem warm-cache`, a second run of a case, another case of that shape: "
        "docs/case-file.md, \"Which entries compile kernels\") but not a second engine in the same process: a "
        "batch's run server keeps one engine and gives it to the next run of its shape instead "
        "(docs/cluster.md), and the test suite, which builds hundreds of engines, compiles quick kernels "
        "(tests/conftest.py), and tests/test_compile_modes.py checks that they agree with the optimised ones "
        "to round-off.\n")
    print(f"wrote {path}")


def _unwrapped(text: str) -> str:
    """A docstring paragraph as Markdown: its lines joined, each "- " item on a line of its own."""
    items = " ".join(text.split()).replace(" - ", "\n- ")
    return items.replace(":\n- ", ":\n\n- ", 1)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--from-json", action="store_true", help="rewrite the page from the saved results")
    ap.add_argument("--baseline", type=Path, help="another checkout of taichi_dem: its default rows beside ours")
    args = ap.parse_args(argv)
    if args.from_json:
        data = json.loads(RESULTS.read_text())
    else:
        data = measure(args.steps, args.baseline.resolve() if args.baseline else None)
        RESULTS.write_text(json.dumps(data, indent=2))
    write_doc(data)
    return 0


if __name__ == "__main__":
    sys.exit(main())
