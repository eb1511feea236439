"""taichi_dem against LIGGGHTS 3.8 on the study's SR 2 mixed bed, timed in one script run.

    python benchmarks/vs_liggghts.py [--steps 5000] [--repeats 2] [--json runs/vs_liggghts.json]

Both codes generate the bed at random, settle it (swelling off) and then soak it for
``--steps`` steps at the same time step (ours: 0.2 x the Rayleigh time of the dry fines,
4.0636e-4 s), with the study's swelling law. LIGGGHTS runs benchmarks/liggghts/sr2_bed.in
with 1 and 2 MPI ranks; ours runs in a child process with 1 and 2 Taichi CPU threads.
The configurations are interleaved (ours 1 thread, LIGGGHTS 1 rank, ours 2 threads,
LIGGGHTS 2 ranks, then the next repeat) so that a machine whose load changes during the
script affects both codes alike; the 1-minute load average is recorded before each.

Measured per configuration:
- swell_s: wall time of the soaking steps alone. LIGGGHTS: between the MARK lines the
  input prints around its soaking `run` (timestamped as they arrive on stdout), so it
  includes the `set diameter` commands and the re-initialisation between 10-step
  chunks; loop_s is the sum of LIGGGHTS' own "Loop time" over the chunks (the stepping
  only). Ours: Simulation.step(steps) after a 2-step warm-up that compiles the kernel.
- settle_s: LIGGGHTS' 2500 settling steps; ours: Simulation.prepare() (generation and
  settling until the bed is at rest, its own criterion, so a different step count).
- process_s: the whole process, start-up, compilation, insertion and settling included.
- the bed after soaking (largest centre height, mass centres of fines and coarse), a
  check that the two codes simulated the same thing.
Nothing is extrapolated: every figure is for the steps run.
"""
from __future__ import annotations

import argparse
import csv
import contextlib
import json
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LIGGGHTS_DIR = ROOT / "benchmarks" / "liggghts"
BED_IN = LIGGGHTS_DIR / "sr2_bed.in"
FROM_DATA_IN = LIGGGHTS_DIR / "sr2_from_data.in"
CASE = ROOT / "cases" / "mixed_sr2.toml"
from taichi_dem.commands.bench import machine  # noqa: E402  (one description of the machine)

SPHERES = 2247


def load() -> float:
    return os.getloadavg()[0]


# ----------------------------------------------------------------------------- ours
def ours_child(steps: int, threads: int, bed_out: str | None = None) -> None:
    """Runs in the child process: prepare, warm up, time the soaking steps, print JSON."""
    start = time.perf_counter()
    import numpy as np
    import taichi as ti

    import taichi_dem

    case = taichi_dem.load_case(str(CASE), overrides=["output.renders=false", "output.plots=false"])
    sim = taichi_dem.Simulation(case, arch="cpu", threads=threads)
    t0 = time.perf_counter()
    sim.prepare()
    settle = time.perf_counter() - t0
    p = sim.particles()
    settled = bed_state(p, case)
    if bed_out:
        write_liggghts_data(p, case, bed_out)
    sim.step(2)  # compiles the soaking kernel
    ti.sync()
    t0 = time.perf_counter()
    sim.step(steps)
    ti.sync()
    swell = time.perf_counter() - t0
    p = sim.particles()
    out = {"code": "taichi_dem", "threads": threads, "steps": steps, "dt": sim.dt, "spheres": int(len(p["x"])),
           "swell_s": swell, "settle_s": settle, "mode": sim.engine.mode, "soak_time": sim.time,
           "r_fine": float(np.min(p["radius"])), "settled": settled, "swollen": bed_state(p, case),
           "child_s": time.perf_counter() - start}
    print("RESULT " + json.dumps(out), flush=True)


def bed_state(p, case) -> dict:
    import numpy as np

    fine = p["species"] == min(range(len(case.species)), key=lambda s: case.species[s].radius)
    z, m = p["x"][:, 2], p["mass"]
    return {"zmax": float(z.max()), "zcm_fine": float((z[fine] * m[fine]).sum() / m[fine].sum()),
            "zcm_coarse": float((z[~fine] * m[~fine]).sum() / m[~fine].sum()),
            "fine": int(fine.sum()), "coarse": int((~fine).sum())}


def write_liggghts_data(p, case, path: str) -> None:
    """Our settled bed as a LIGGGHTS data file (atom_style granular; type 1 fine, 2 coarse,
    3 declared for the walls of sr2_from_data.in)."""
    import numpy as np

    from taichi_dem.io.liggghts_data import write_data_file

    fine_species = min(range(len(case.species)), key=lambda s: case.species[s].radius)
    types = np.where(p["species"] == fine_species, 1, 2)
    write_data_file(path, p, types, case.box.lower, case.box.upper, atom_types=3,
                    title="taichi_dem settled SR 2 bed: type 1 = fine, type 2 = coarse")


def run_ours(steps: int, threads: int, bed_out: str | None = None) -> dict:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--ours-child", str(steps), str(threads)]
    if bed_out:
        cmd += ["--bed-out", bed_out]
    t0 = time.perf_counter()
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    process = time.perf_counter() - t0
    lines = [l for l in done.stdout.splitlines() if l.startswith("RESULT ")]
    if done.returncode != 0 or not lines:
        raise RuntimeError(f"taichi_dem run failed ({done.returncode}): {done.stderr[-2000:]}")
    out = json.loads(lines[-1][len("RESULT "):])
    out["process_s"] = process
    return out


# ------------------------------------------------------------------------- LIGGGHTS
def liggghts_binary() -> str | None:
    return shutil.which("liggghts") or shutil.which("lmp_auto")


BED_RE = re.compile(r"BED (\w+) (.*)")


def run_liggghts(steps: int, ranks: int, dt: float, pre: str = "yes", every: int = 10,
                 data: str | None = None, dump_every: int = 0, work_dir: str | None = None,
                 extra_vars: tuple = ()) -> dict:
    """LIGGGHTS on sr2_bed.in (its own random bed), or on sr2_from_data.in from ``data``
    (with ``dump_every`` > 0: a dump custom frame every that many steps, into
    ``work_dir``/dump/, which is kept; otherwise the work folder is a temporary one)."""
    exe = liggghts_binary()
    # stdbuf: line-buffered stdout, so the MARK lines arrive (and are timestamped) when printed
    stdbuf = [shutil.which("stdbuf"), "-oL"] if shutil.which("stdbuf") else []
    cmd = stdbuf + [exe, "-in", str(FROM_DATA_IN if data else BED_IN), "-log", "none", "-nocite", "-var", "dt", repr(dt),
                    "-var", "nswell", str(steps), "-var", "pre", pre, "-var", "every", str(every)]
    for name, value in extra_vars:
        cmd += ["-var", name, str(value)]
    if data:
        cmd += ["-var", "data", str(Path(data).resolve()), "-var", "dumpevery", str(dump_every)]
    if ranks > 1:
        mpirun = [shutil.which("mpirun") or "mpirun"]
        if os.geteuid() == 0:
            mpirun += ["--allow-run-as-root", "--oversubscribe"]
        cmd = mpirun + ["-np", str(ranks)] + cmd
    marks, beds, loops = {}, {}, []
    tail = []
    with (contextlib.nullcontext(work_dir) if work_dir else tempfile.TemporaryDirectory()) as work:
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, cwd=work, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1)
        swelling = False
        for line in proc.stdout:
            now = time.perf_counter()
            if line.startswith("MARK "):
                name = line.split()[1]
                marks[name] = now - t0
                swelling = name == "SWELL_START"
            elif line.startswith("BED "):
                m = BED_RE.match(line.strip())
                beds[m.group(1)] = {k: float(v) if "+" not in v else v for k, v in
                                    (kv.split("=", 1) for kv in m.group(2).split())}
            elif line.startswith("Loop time of") and swelling:
                loops.append(float(line.split()[3]))
            tail.append(line)
            tail = tail[-40:]
        rc = proc.wait()
        process = time.perf_counter() - t0
    if rc != 0 or "SWELL_END" not in marks:
        raise RuntimeError(f"LIGGGHTS failed ({rc}):\n{''.join(tail)}")
    return {"code": "LIGGGHTS", "ranks": ranks, "steps": steps, "dt": dt, "spheres": SPHERES, "pre": pre,
            "bed": "ours (same bed)" if data else "own random bed",
            "every": every, "swell_s": marks["SWELL_END"] - marks["SWELL_START"], "loop_s": sum(loops),
            "chunks": len(loops), "settle_s": marks["SETTLE_END"] - marks["SETTLE_START"], "process_s": process,
            "marks_swell_start": marks["SWELL_START"], "marks_swell_end": marks["SWELL_END"],
            "settled": beds.get("settled"), "swollen": beds.get("swollen")}


# ------------------------------------------------------------- whole processes
LOG_TIME = re.compile(r"^(\d{4}-\d\d-\d\d \d\d:\d\d:\d\d,\d{3}) ")
INDICES = ("S", "M1", "M2", "bed_height")


def pack_with_liggghts(work: Path, dt: float, settle_steps: int) -> Path:
    """LIGGGHTS generates and settles its own SR 2 bed (sr2_bed.in, no soaking) and
    writes it with write_data: the packed bed both codes soak."""
    path = work / "settled.data"
    run_liggghts(0, 1, dt, work_dir=str(work), extra_vars=(("nsettle", settle_steps), ("dataout", path)))
    return path


def case_file(path: Path, preparation: dict) -> Path:
    """cases/mixed_sr2.toml with ``preparation`` instead of its own, written to ``path``."""
    import tomli_w

    from taichi_dem._toml import tomllib

    case = tomllib.loads(CASE.read_text())
    case["preparation"] = {"method": "explicit", **preparation}
    path.write_text(tomli_w.dumps(case))
    return path


def our_case(bed: Path, work: Path) -> Path:
    """The case soaking the LIGGGHTS bed (preparation.file, types 1 and 2)."""
    return case_file(work / "sr2_liggghts_bed.toml", {"file": str(bed), "types": {"1": "fine", "2": "coarse"}})


def csv_case(bed: Path, work: Path) -> Path:
    """The same case and spheres with the bed as a particle CSV (x, y, z, species,
    velocities, spins), for a baseline checkout that reads no LIGGGHTS data files."""
    import numpy as np

    from taichi_dem.io.liggghts_data import read_data_file
    from taichi_dem.io.particles import write_particle_csv

    data = read_data_file(bed)
    csv_path = work / "settled.csv"
    write_particle_csv(csv_path, {"x": data.x, "species": np.where(data.type == 1, 0, 1), "v": data.v,
                                  "omega": data.omega}, ["fine", "coarse"])
    return case_file(work / "sr2_liggghts_bed_csv.toml", {"file": str(csv_path)})


def log_times(run_log: Path) -> dict:
    """Wall-clock stamps (epoch s) of run.log's first line and of its 'prepared' and
    'soaked' lines, and the figures those lines state."""
    import datetime

    out = {}
    for line in run_log.read_text().splitlines():
        m = LOG_TIME.match(line)
        if not m:
            continue
        stamp = datetime.datetime.strptime(m.group(1), "%Y-%m-%d %H:%M:%S,%f").timestamp()
        out.setdefault("first", stamp)
        if " prepared in " in line:
            out["prepared"], out["prepare_s"] = stamp, float(line.split(" prepared in ")[1].split()[0])
        elif " soaked " in line:
            out["soaked"] = stamp
            out["soak_s"] = float(re.search(r"steps, ([\d.]+) s wall time", line).group(1))
            outputs = re.search(r"\(([\d.]+) s of it sampling", line)  # a baseline may not log it
            out["outputs_s"] = float(outputs.group(1)) if outputs else float("nan")
            out["steps"] = int(re.search(r"in (\d+) steps", line).group(1))
    return out


def run_ours_whole(case_file: Path, out: Path, overrides: tuple = (), exe: Path | None = None) -> dict:
    """`taichi-dem run CASE --out OUT` as a user types it, timed start to finish; its
    parts from run.log (start-up until the first log line, preparation, the soak and
    within it the outputs, and the renders and plots after it).  ``exe``: another
    checkout's taichi-dem (the baseline), default this one's."""
    exe = exe or Path(sys.executable).parent / "taichi-dem"
    shutil.rmtree(out, ignore_errors=True)
    cmd = [str(exe), "run", str(case_file), "--out", str(out)]
    for o in overrides:
        cmd += ["--set", o]
    start_epoch, t0 = time.time(), time.perf_counter()
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    process = time.perf_counter() - t0
    if done.returncode != 0:
        raise RuntimeError(f"taichi-dem run failed ({done.returncode}): {done.stderr[-2000:]}")
    lt = log_times(out / "run.log")
    # an explicit bed logs no 'prepared' line: its loading lies between the first line and the soak
    lt.setdefault("prepare_s", lt["soaked"] - lt["soak_s"] - lt["first"])
    end_epoch = start_epoch + process
    rows = list(csv.DictReader(open(out / "indices.csv")))
    engine = json.loads((out / "run.json").read_text()).get("engine", {})
    return {"code": "taichi_dem", "workers": engine.get("workers", 1),
            "process_s": process, "steps": lt["steps"],
            "startup_s": lt["first"] - start_epoch, "prepare_s": lt["prepare_s"],
            "stepping_s": lt["soak_s"] - (0.0 if math.isnan(lt["outputs_s"]) else lt["outputs_s"]),
            "outputs_s": lt["outputs_s"],
            "end_s": end_epoch - lt["soaked"], "overrides": list(overrides),
            "end_state": {k: float(rows[-1][k]) for k in INDICES}}


def run_liggghts_whole(bed: Path, ranks: int, dt: float, steps: int, dump_every: int, work: Path) -> dict:
    """LIGGGHTS soaking the same bed with a dump every output interval, timed start to
    finish; its end state from our analysis of its last dump (taichi-dem analyze)."""
    work.mkdir(parents=True, exist_ok=True)
    shutil.rmtree(work / "dump", ignore_errors=True)
    r = run_liggghts(steps, ranks, dt, data=str(bed), dump_every=dump_every, work_dir=str(work))
    table = work / "indices.csv"
    subprocess.run([str(Path(sys.executable).parent / "taichi-dem"), "analyze", "--format", "liggghts",
                    str(work / "dump" / "bed_*.liggghts"), "--species", "1=fine,2=coarse", "--dt", repr(dt),
                    "--box", "0,0,0,0.1,0.1,1", "--out", str(table)], check=True, capture_output=True, text=True)
    rows = list(csv.DictReader(open(table)))
    r.update({"startup_s": r["marks_swell_start"], "stepping_s": r["swell_s"], "end_s": r["process_s"] - r["marks_swell_end"],
              "end_state": {k: float(rows[-1][k]) for k in INDICES}, "frames": len(rows)})
    return r


def whole(args) -> int:
    """Whole processes on LIGGGHTS's packed bed, interleaved, with the load average."""
    import taichi_dem

    case = taichi_dem.load_case(str(CASE))
    dt, soak, interval = case.time_step(), args.soak or case.time.soak, case.time.output_interval
    steps, dump_every = int(round(soak / dt)), int(round(interval / dt))
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    bed = pack_with_liggghts(work, dt, args.settle_steps)
    case_file = our_case(bed, work)
    print(f"machine: {machine()}\nSR 2 bed packed by LIGGGHTS ({args.settle_steps} settling steps), soaked "
          f"{soak:g} s = {steps} steps of {dt:.6g} s, outputs every {interval:g} s, whole processes", flush=True)
    ours_settings = [("taichi-dem run", ())] + [(f"taichi-dem run --set {o}", (o,)) for o in args.variant]
    baseline = None
    if args.baseline:
        baseline = (Path(args.baseline).resolve() / ".venv" / "bin" / "taichi-dem", csv_case(bed, work))
        ours_settings.insert(0, (f"taichi-dem run (baseline: {Path(args.baseline).name})", ()))
    extra = (f"time.soak={soak:g}",) if args.soak else ()
    results = []
    for rep in range(0 if args.warm_up else 1, args.repeats + 1):  # repeat 0: our first runs, which compile
        configs = [(name, o) for name, o in ours_settings] + [(f"LIGGGHTS {n} rank{'s' if n > 1 else ''}", n)
                                                             for n in (args.ranks or [1, 2]) if rep > 0]
        for name, what in configs:
            before = load()
            if name.startswith("LIGGGHTS"):
                r = run_liggghts_whole(bed, what, dt, steps, dump_every, work / f"liggghts_{what}")
            elif "(baseline" in name:
                r = run_ours_whole(baseline[1], work / "baseline", extra, exe=baseline[0])
            else:
                r = run_ours_whole(case_file, work / f"ours_{len(what)}_{'_'.join(what)}".replace("=", "-"),
                                   tuple(what) + extra)
            r.update({"repeat": rep, "config": name, "load_before": before, "load_after": load()})
            results.append(r)
            print(f"  repeat {rep}: {name:48s} load {before:.2f}  process {r['process_s']:6.2f} s  "
                  + "  ".join(f"{k} {r['end_state'][k]:.4f}" for k in INDICES), flush=True)
    print()
    print(whole_table(results))
    ratios = whole_ratios(results)
    print()
    for line in ratios["lines"]:
        print(line)
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    data = {"machine": machine(), "dt": dt, "soak": soak, "steps": steps, "dump_every": dump_every,
            "settle_steps": args.settle_steps, "results": results, "ratios": ratios}
    Path(args.json).write_text(json.dumps(data, indent=2))
    print(f"\nwritten: {args.json}")
    write_whole_doc(data)
    return 0


WHOLE_DOC = ROOT / "docs" / "liggghts-whole-process.md"


def write_whole_doc(data: dict, path: Path = WHOLE_DOC) -> None:
    """The page BENCHMARKS.md includes: what was timed, the table, the ratios."""
    results = data["results"]
    loads = [r["load_before"] for r in results] + [r["load_after"] for r in results]
    ours = [r for r in results if r["config"] == "taichi-dem run" and r["repeat"] > 0]
    mean = {k: statistics.mean(r[k] for r in ours) for k in ("process_s", "startup_s", "prepare_s", "stepping_s",
                                                               "outputs_s", "end_s")} if ours else {}
    split = (f"On average over its repeats the default command spent {mean['startup_s']:.1f} s starting "
             f"(imports, `ti.init`, loading compiled kernels), {mean['prepare_s']:.1f} s loading the bed, "
             f"{mean['stepping_s']:.1f} s stepping (the first launch's kernel loading included), "
             f"{mean['outputs_s']:.1f} s sampling the bed and writing outputs inside the soak, and "
             f"{mean['end_s']:.1f} s after it (renders and plots on two processes, then exit), of "
             f"{mean['process_s']:.1f} s in all. ") if mean else ""
    path.write_text(
        "## The user's command against LIGGGHTS's, whole processes\n\n"
        "Regenerate with `python benchmarks/vs_liggghts.py --whole [--baseline CHECKOUT] [--repeats 2]` "
        "(`--whole --from-json` rewrites this page from benchmarks/results/vs_liggghts_whole.json). LIGGGHTS "
        f"packs the SR 2 bed ({data['settle_steps']} settling steps of benchmarks/liggghts/sr2_bed.in) and "
        "writes it with `write_data`; then each command soaks that same bed for "
        f"{data['soak']:g} s with an output every {data['dump_every']} steps, as a user would run it, timed "
        "from start to finish: `taichi-dem run CASE` with `preparation.file` the data file (frames, indices, "
        "diagnostics, run status, renders and plots included), LIGGGHTS on 1 and 2 MPI ranks with "
        "benchmarks/liggghts/sr2_from_data.in (a `dump custom` frame per output; its indices computed "
        "afterwards by `taichi-dem analyze`, not timed). The commands of one repeat run one after "
        "another, so that a change of load hits every code alike; the baseline, where there is one, is "
        "another checkout's `taichi-dem` on the same spheres (as a particle CSV). The parts of our command "
        "come from its run.log, LIGGGHTS' from the marks its input prints. End states: S, M1, M2 and bed "
        "height (m) at the end; the replicate-bed spread of the SR 2 bed is S 0.016, M1 0.010, M2 0.025, "
        "bed height 0.0012 (docs/bed-accuracy.md)."
        + (" Repeat 0 (`--warm-up`) is each of our commands' first run on this bed: it compiles the case's "
           "kernels, which Taichi's offline cache then keeps for every later run, so a user pays it once per "
           "case layout; it stays out of the ratios and the averages." if any(r["repeat"] == 0 for r in results)
           else "") + "\n\n"
        f"Machine: {data['machine']}; load average between {min(loads):.2f} and {max(loads):.2f} during the "
        "runs.\n\n" + whole_table(results) + "\n\n" + "\n".join(f"- {line}" for line in data["ratios"]["lines"])
        + "\n\n" + split + "\n")
    print(f"wrote {path}")


def whole_table(results: list[dict]) -> str:
    rows = ["| repeat | command | workers | load before / after | whole process (s) | start-up (s) | preparation (s) | "
            "stepping (s) | outputs in the soak (s) | after the soak (s) | steps | "
            + " | ".join(INDICES) + " |", "|" + "---|" * (11 + len(INDICES))]
    for r in results:
        prep = f"{r['prepare_s']:.2f}" if "prepare_s" in r else "-"
        outs = f"{r['outputs_s']:.2f}" if not math.isnan(r.get("outputs_s", math.nan)) else "(in stepping)"
        workers = r.get("workers", 1) if r["code"] == "taichi_dem" else f"{r['ranks']} rank{'s' if r['ranks'] > 1 else ''}"
        rows.append(f"| {r['repeat']} | {r['config']} | {workers} | {r['load_before']:.2f} / {r['load_after']:.2f} | "
                    f"{r['process_s']:.2f} | {r['startup_s']:.2f} | {prep} | {r['stepping_s']:.2f} | {outs} | "
                    f"{r['end_s']:.2f} | {r['steps']} | " + " | ".join(f"{r['end_state'][k]:.4f}" for k in INDICES) + " |")
    return "\n".join(rows)


def whole_ratios(results: list[dict]) -> dict:
    """Per repeat, LIGGGHTS' whole process / ours (the runs of one repeat ran next to each other)."""
    out, lines = {}, []
    ours = sorted({r["config"] for r in results if r["code"] == "taichi_dem"})
    theirs = sorted({r["config"] for r in results if r["code"] == "LIGGGHTS"})
    for mine in ours:
        for other in theirs:
            vals = []
            for rep in sorted({r["repeat"] for r in results}):
                a = [r for r in results if r["repeat"] == rep and r["config"] == other]
                b = [r for r in results if r["repeat"] == rep and r["config"] == mine]
                if a and b:
                    vals.append(a[0]["process_s"] / b[0]["process_s"])
            if vals:
                key = f"{other} / {mine}"
                out[key] = {"per_repeat": vals, "median": statistics.median(vals)}
                lines.append(f"{key}: whole-process ratio median {statistics.median(vals):.2f} "
                             f"(per repeat {', '.join(f'{v:.2f}' for v in vals)})")
    out["lines"] = lines
    return out


# --------------------------------------------------------------------------- report
def label(r: dict) -> str:
    if r["code"] == "LIGGGHTS":
        return f"LIGGGHTS {r['ranks']} rank{'s' if r['ranks'] > 1 else ''}" + (" (pre no)" if r["pre"] == "no" else "")
    return f"taichi_dem {r['threads']} thread{'s' if r['threads'] > 1 else ''}"


def table(results: list[dict]) -> str:
    rows = ["| run | config | load avg before | swell wall (s) | particle-steps/s | LIGGGHTS loop only (s) | "
            "settle (s) | process (s) | zmax after (m) |",
            "|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        loop = f"{r['loop_s']:.2f}" if r["code"] == "LIGGGHTS" else "-"
        zmax = (r.get("swollen") or {}).get("zmax", float("nan"))
        rows.append(f"| {r['repeat']} | {label(r)} | {r['load_before']:.2f} | {r['swell_s']:.2f} | "
                    f"{SPHERES * r['steps'] / r['swell_s']:.3g} | {loop} | {r['settle_s']:.2f} | "
                    f"{r['process_s']:.2f} | {zmax:.4f} |")
    return "\n".join(rows)


def ratios(results: list[dict]) -> dict:
    """LIGGGHTS swell wall / ours, per repeat (pairs run next to each other) and median."""
    out = {}
    repeats = sorted({r["repeat"] for r in results})
    pairs = {"LIGGGHTS 1 rank / ours 1 thread": (("LIGGGHTS", 1), ("taichi_dem", 1)),
             "LIGGGHTS 2 ranks / ours 2 threads": (("LIGGGHTS", 2), ("taichi_dem", 2)),
             "LIGGGHTS 2 ranks / ours 1 thread": (("LIGGGHTS", 2), ("taichi_dem", 1))}

    def find(rep, code, n):
        for r in results:
            if r["repeat"] == rep and r["code"] == code and (r.get("ranks") if code == "LIGGGHTS" else r.get("threads")) == n \
                    and r.get("pre", "yes") == "yes":
                return r
        return None

    for name, ((c1, n1), (c2, n2)) in pairs.items():
        for key in ("swell_s", "process_s"):
            vals = []
            for rep in repeats:
                a, b = find(rep, c1, n1), find(rep, c2, n2)
                if a and b:
                    vals.append(a[key] / b[key])
            if vals:
                out.setdefault(name, {})[key] = {"per_repeat": vals, "median": statistics.median(vals)}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=5000, help="soaking steps for each code (default 5000 = 2.03 s)")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--ranks", type=int, action="append", help="LIGGGHTS MPI ranks (repeatable; default 1 and 2)")
    ap.add_argument("--threads", type=int, action="append", help="our CPU threads (repeatable; default 1 and 2)")
    ap.add_argument("--liggghts-pre", default="yes", choices=["yes", "no"],
                    help="LIGGGHTS re-init between the 10-step chunks (yes: neighbour cutoff and ghost radii follow "
                         "the growing spheres; no: faster, but the cutoff stays at the dry radii)")
    ap.add_argument("--every", type=int, default=10, help="LIGGGHTS steps between radius updates (default 10)")
    ap.add_argument("--json", default=str(ROOT / "runs" / "vs_liggghts.json"), help="where to write the results")
    ap.add_argument("--same-bed", action="store_true",
                    help="LIGGGHTS soaks our settled bed (written by our run just before it, as a data file; "
                         "tangential springs start at zero) instead of generating and settling its own")
    ap.add_argument("--whole", action="store_true",
                    help="whole processes as users run them: LIGGGHTS packs the bed (write_data); `taichi-dem run` "
                         "and LIGGGHTS (1 and 2 ranks) each soak it for the case's 20 s with outputs every 0.5 s")
    ap.add_argument("--from-json", action="store_true", help="with --whole: rewrite its page from the saved "
                                                                  "results, run nothing")
    ap.add_argument("--variant", action="append", default=[],
                    help="with --whole: also time `taichi-dem run --set KEY=VALUE` (repeatable, one setting each)")
    ap.add_argument("--soak", type=float, default=0.0, help="with --whole: soaking time (s; default the case's)")
    ap.add_argument("--baseline", help="with --whole: also time the taichi-dem of this checkout (its .venv), on the "
                                       "same spheres as a particle CSV: before against after in one script run")
    ap.add_argument("--warm-up", action="store_true",
                    help="with --whole: run each of our commands once before the repeats (repeat 0, reported "
                         "apart), so that the timed runs find their kernels compiled")
    ap.add_argument("--settle-steps", type=int, default=7500, help="with --whole: LIGGGHTS settling steps")
    ap.add_argument("--work", default=str(ROOT / "runs" / "vs_liggghts_whole"), help="with --whole: work folder")
    ap.add_argument("--ours-child", nargs=2, type=int, metavar=("STEPS", "THREADS"), help=argparse.SUPPRESS)
    ap.add_argument("--bed-out", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.ours_child:
        ours_child(*args.ours_child, bed_out=args.bed_out)
        return 0
    if liggghts_binary() is None:
        print("LIGGGHTS not found: apt-get install -y liggghts", file=sys.stderr)
        return 2
    sys.path.insert(0, str(ROOT))
    if args.whole:
        if args.json == str(ROOT / "runs" / "vs_liggghts.json"):
            args.json = str(ROOT / "benchmarks" / "results" / "vs_liggghts_whole.json")
        if args.from_json:
            write_whole_doc(json.loads(Path(args.json).read_text()))
            return 0
        return whole(args)
    ranks = args.ranks or [1, 2]
    threads = args.threads or [1, 2]
    import taichi_dem

    dt = taichi_dem.load_case(str(CASE)).time_step()
    print(f"machine: {machine()}\nSR 2 bed, {SPHERES} spheres, dt = {dt:.6g} s, {args.steps} soaking steps "
          f"({args.steps * dt:.3g} s of soaking), LIGGGHTS pre {args.liggghts_pre}, radius set every {args.every} steps"
          + (", LIGGGHTS soaks our settled bed" if args.same_bed else ", each code its own random bed"),
          flush=True)
    order = []
    for i in range(max(len(ranks), len(threads))):
        if i < len(threads):
            order.append(("ours", threads[i]))
        if i < len(ranks):
            order.append(("liggghts", ranks[i]))
    results = []
    scratch = tempfile.TemporaryDirectory()
    bed_file = str(Path(scratch.name) / "bed.data") if args.same_bed else None
    for rep in range(1, args.repeats + 1):
        for kind, n in order:
            before = load()
            if kind == "ours":
                r = run_ours(args.steps, n, bed_out=bed_file)
            else:
                r = run_liggghts(args.steps, n, dt, args.liggghts_pre, args.every, data=bed_file)
            r["repeat"], r["load_before"] = rep, before
            results.append(r)
            print(f"  repeat {rep}: {label(r):24s} load {before:.2f}  swell {r['swell_s']:.2f} s  "
                  f"({SPHERES * r['steps'] / r['swell_s']:.3g} particle-steps/s)  process {r['process_s']:.2f} s",
                  flush=True)
    print()
    print(table(results))
    rat = ratios(results)
    print()
    for name, d in rat.items():
        sw, pr = d.get("swell_s"), d.get("process_s")
        print(f"{name}: swell wall ratio median {sw['median']:.2f} (per repeat "
              f"{', '.join(f'{v:.2f}' for v in sw['per_repeat'])}); whole process {pr['median']:.2f}")
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps({"machine": machine(), "steps": args.steps, "dt": dt,
                                           "liggghts_pre": args.liggghts_pre, "every": args.every,
                                           "same_bed": args.same_bed,
                                           "results": results, "ratios": rat}, indent=2))
    print(f"\nwritten: {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
