"""Engine benchmark: prints particle-steps/s and the split of a step (contact
detection, forces, integration) for the SR 2 bed's swelling phase and settled beds
of 10k and 100k spheres, with 1 and 2 CPU threads.  Same as `taichi-dem bench`.

    python benchmarks/engine_bench.py [--json benchmarks/engine.json]
"""
import sys

from taichi_dem.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", *sys.argv[1:]]))
