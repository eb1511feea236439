"""Size and cost of a soak's checkpoint (taichi_dem/checkpoint.py) against bed size.

    python benchmarks/checkpoint_cost.py [N ...]     # default: sr2 (2247), 100000, 1000000

Each bed is built in memory (sr2: the study's case, generated and settled; N: a
simple cubic lattice of N spheres, benchmark.lattice_case), stepped a few steps so that
its lists are built, then checkpointed three times into a temporary folder and read
back and restored three times; prints one markdown row per bed: spheres, neighbour
capacity, file size, best write and best read + restore time, and the load average.
"""
import os
import sys
import tempfile
import time
from pathlib import Path


def measure(bed: str) -> dict:
    import taichi_dem
    from taichi_dem import checkpoint
    from taichi_dem.benchmark import lattice_case

    if bed == "sr2":
        case = taichi_dem.load_case("cases/mixed_sr2.toml", overrides=["output.renders=false", "output.plots=false"])
    else:
        case = taichi_dem.load_case(lattice_case(int(bed)))
    sim = taichi_dem.Simulation(case)
    sim.step(5)
    with tempfile.TemporaryDirectory() as folder:
        writes, reads = [], []
        for _ in range(3):
            started = time.perf_counter()
            path = checkpoint.write(Path(folder), sim.engine, sim.checkpoint_host_state())
            writes.append(time.perf_counter() - started)
            started = time.perf_counter()
            arrays, _ = checkpoint.read(Path(folder))
            checkpoint.restore(sim.engine, arrays)
            reads.append(time.perf_counter() - started)
        size = path.stat().st_size
    out = {"bed": bed, "spheres": sim.engine.state.count, "capacity": sim.engine.capacity, "mb": size / 1e6,
           "write_s": min(writes), "read_s": min(reads), "load": os.getloadavg()[0]}
    sim.close()
    return out


def main(beds: list[str]) -> None:
    print("| bed | spheres | neighbour capacity | checkpoint (MB) | bytes per sphere | write (s) | read + restore (s) | load |")
    print("|---|---|---|---|---|---|---|---|")
    for bed in beds:
        r = measure(bed)
        print(f"| {r['bed']} | {r['spheres']} | {r['capacity']} | {r['mb']:.1f} | {r['mb'] * 1e6 / r['spheres']:.0f} | "
              f"{r['write_s']:.3f} | {r['read_s']:.3f} | {r['load']:.1f} |", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:] or ["sr2", "100000", "1000000"])
