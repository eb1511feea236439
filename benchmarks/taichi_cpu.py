"""What Taichi's CPU backend makes of our loops: prints figures, writes JSON.

Four measurements, each thread count in its own process (Taichi sets its thread pool
once per process), best of several interleaved rounds:
1. vectorisation: a contiguous loop a = sqrt(b c + 1) / (b + 2) in a Taichi kernel
   against the same expression in numpy (SIMD);
2. thread split: a parallel loop of n heavy iterations on 1 and 2 threads, for n
   around 1024 (the CPU backend hands each thread a block of at least 512
   iterations, so a loop of 512 or fewer runs on one thread);
3. atomics: a scatter-add over random pairs (a[i] += f, a[j] -= f) in a serialised
   loop (Taichi demotes the atomics there) and in a parallel one (f64 atomic adds);
4. the engine's own pair loop on the SR 2 bed: the one-thread loop of the fused step
   against the same loop as a parallel kernel (its adds into the partner atomic).

    python benchmarks/taichi_cpu.py [--json benchmarks/results/taichi_cpu.json]
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
ROUNDS = 5


def best(fn, reps: int) -> float:
    """Best of ROUNDS rounds of reps calls, seconds per call."""
    import taichi as ti

    fn()
    times = []
    for _ in range(ROUNDS):
        ti.sync()
        start = time.perf_counter()
        for _ in range(reps):
            fn()
        ti.sync()
        times.append((time.perf_counter() - start) / reps)
    return min(times)


def measure(threads: int, bed: str) -> dict:
    """Every figure for one thread count (runs in its own process)."""
    import taichi_dem
    from taichi_dem.runtime import ensure_taichi

    ensure_taichi("cpu", threads=threads)
    import taichi as ti

    out = {"threads": threads}
    n = 1 << 16  # three arrays of 512 KB: in L2, so neither side is memory-bound
    a, b, c = (ti.field(float, n) for _ in range(3))
    b.from_numpy(np.random.default_rng(0).random(n))
    c.from_numpy(np.random.default_rng(1).random(n))

    @ti.kernel
    def contiguous():
        ti.loop_config(serialize=True)
        for i in range(n):
            a[i] = ti.sqrt(b[i] * c[i] + 1.0) / (b[i] + 2.0)

    out["contiguous_taichi_ns"] = best(contiguous, 200) / n * 1e9
    if threads == 1:
        bn, cn = b.to_numpy(), c.to_numpy()
        an, tn = np.empty_like(bn), np.empty_like(bn)

        def numpy_loop():  # in place: no temporaries, each pass SIMD over L2-resident arrays
            np.multiply(bn, cn, out=an)
            np.add(an, 1.0, out=an)
            np.sqrt(an, out=an)
            np.add(bn, 2.0, out=tn)
            np.divide(an, tn, out=an)

        out["contiguous_numpy_ns"] = best(numpy_loop, 200) / n * 1e9

    @ti.kernel
    def heavy(count: ti.i32):
        for i in range(count):
            x = b[i]
            for _ in range(2000):
                x = ti.sqrt(x + 1.0) / (x + 2.0)
            a[i] = x

    out["split_us_per_iteration"] = {m: best(lambda m=m: heavy(m), 3) / m * 1e6 for m in (512, 513, 1024, 4096)}

    pairs = 1 << 20  # into the 2^16-entry array a: in cache, so the cost is the adds
    first, second = ti.field(ti.i32, pairs), ti.field(ti.i32, pairs)
    rng = np.random.default_rng(2)
    ends = np.sort(rng.integers(0, n, size=(pairs, 2)), axis=1).astype(np.int32)
    first.from_numpy(ends[:, 0].copy())
    second.from_numpy(ends[:, 1].copy())

    @ti.kernel
    def scatter(serial: ti.template()):
        if ti.static(serial):
            ti.loop_config(serialize=True)
        for p in range(pairs):
            f = b[first[p]] * 1e-3
            a[first[p]] += f
            a[second[p]] -= f

    out["scatter_serial_ns"] = best(lambda: scatter(True), 5) / pairs * 1e9
    out["scatter_atomic_ns"] = best(lambda: scatter(False), 5) / pairs * 1e9

    case = taichi_dem.load_case(str(ROOT / "cases" / "mixed_sr2.toml"), overrides=[
        "preparation.method=explicit", f"preparation.file={bed}", "output.renders=false", "output.plots=false"])
    sim = taichi_dem.Simulation(case, threads=threads)
    engine, state = sim.engine, sim.engine.state
    sim.step(2)

    @ti.kernel
    def pair_loop(serial: ti.template()):
        if ti.static(serial):
            ti.loop_config(serialize=True)
        for i in range(state.active[None]):
            engine.pair_forces(i, engine.stepper.Clock(t=0.0, dt=0.0, swelling=0))

    out["pair_loop_serial_us"] = best(lambda: pair_loop(True), 50) * 1e6
    out["pair_loop_parallel_us"] = best(lambda: pair_loop(False), 50) * 1e6
    out["spheres"] = state.active_count
    sim.close()
    return out


def report(results: list[dict]) -> str:
    one, two = results
    lines = ["| measurement | 1 thread | 2 threads |", "|---|---|---|"]
    lines.append(f"| contiguous sqrt/div loop, Taichi (ns per element) | {one['contiguous_taichi_ns']:.2f} | "
                 f"{two['contiguous_taichi_ns']:.2f} (serial loop) |")
    lines.append(f"| the same in numpy (SIMD) | {one['contiguous_numpy_ns']:.2f} | |")
    for m in one["split_us_per_iteration"]:
        t1, t2 = one["split_us_per_iteration"][m], two["split_us_per_iteration"][m]
        lines.append(f"| parallel loop of {m} heavy iterations (us each) | {t1:.2f} | {t2:.2f} ({t1 / t2:.2f}x) |")
    lines.append(f"| scatter-add over random pairs, serialised loop (ns per pair) | {one['scatter_serial_ns']:.2f} | "
                 f"{two['scatter_serial_ns']:.2f} |")
    lines.append(f"| the same, parallel loop (f64 atomic adds) | {one['scatter_atomic_ns']:.2f} | "
                 f"{two['scatter_atomic_ns']:.2f} |")
    lines.append(f"| SR 2 bed pair loop ({one['spheres']} spheres), fused step's one-thread loop (us) | "
                 f"{one['pair_loop_serial_us']:.0f} | {two['pair_loop_serial_us']:.0f} |")
    lines.append(f"| the same loop as a parallel kernel (atomic adds into partners) | "
                 f"{one['pair_loop_parallel_us']:.0f} | {two['pair_loop_parallel_us']:.0f} |")
    return "\n".join(lines)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "taichi_cpu.json")
    p.add_argument("--single", nargs=2, metavar=("THREADS", "BED"), help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.single:
        print(json.dumps(measure(int(args.single[0]), args.single[1])))
        return 0
    import taichi_dem
    from taichi_dem.commands.bench import machine

    with tempfile.TemporaryDirectory() as tmp:
        bed = os.path.join(tmp, "sr2_bed.csv")
        sim = taichi_dem.Simulation(taichi_dem.load_case(str(ROOT / "cases" / "mixed_sr2.toml"), overrides=[
            "output.renders=false", "output.plots=false"]))
        sim.prepare()
        sim.save_bed(bed)
        sim.close()
        results = []
        for threads in (1, 2):
            done = subprocess.run([sys.executable, __file__, "--single", str(threads), bed],
                                  capture_output=True, text=True)
            if done.returncode != 0:
                sys.exit(f"the {threads}-thread measurement failed:\n{done.stderr}")
            results.append(json.loads(done.stdout.strip().splitlines()[-1]))
    data = {"machine": machine(), "load_average": round(os.getloadavg()[0], 2),
            "results": results}
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(data, indent=2))
    print(f"machine: {data['machine']}, load {data['load_average']}")
    print(report(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
