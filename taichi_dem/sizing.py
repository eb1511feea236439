"""How big the neighbour search is for a case, without Taichi: the grid's cell sizes
and layout and the lists' capacity.  The grid (grid.py) builds with these rules and
the case file's work estimate (config.estimate_work) counts with them."""
import math

DENSE_CELLS_PER_SPHERE = 16  # a dense build prefix-sums every cell: this bound keeps that pass small


def bucket_count_for(n: int) -> int:
    return max(1024, 1 << math.ceil(math.log2(2 * n)))


def dense_cell_limits(lower, upper, smallest_cell: float) -> tuple[int, int, int]:
    """Most cells along each axis a dense grid over the box will ever use."""
    return tuple(max(1, int(math.floor((u - l) / smallest_cell))) for l, u in zip(lower, upper))


def choose_layout(requested: str, count: int, lower, upper, smallest_cell: float) -> str:
    if requested != "auto":
        return requested
    limits = dense_cell_limits(lower, upper, smallest_cell)
    return "dense" if math.prod(limits) <= DENSE_CELLS_PER_SPHERE * max(count, 128) else "hashed"


def smallest_cell_size(radii, skin_fraction: float) -> float:
    """The smallest cell edge a build can take: 2 r_max + skin at the dry radii
    (radii only grow)."""
    return 2.0 * max(radii) + skin_fraction * min(radii)


def estimate_capacity(radii_by_species_over_time, skin_fraction: float) -> int:
    """Neighbour-list capacity from the radii each species takes over the run
    (a list of per-species radius tuples, e.g. at the start and end of soaking).

    Spheres of species b with centres within r_a + r_b + skin of a sphere of radius
    r_a number about (solid fraction) x shell volume / r_b^3; sized for the worst
    (smallest) neighbour species at solid fraction 1 (soft spheres overlapping by a
    quarter of their radius pack beyond 0.74), then doubled plus 8: a smaller margin
    overflowed in one of the study's fast-swelling beds (BENCHMARKS.md, "Measurements
    behind the defaults").
    """
    worst = 1
    for radii in radii_by_species_over_time:
        skin = skin_fraction * min(radii)
        for ra in radii:
            for rb in radii:
                reach = ra + rb + skin
                shell = reach ** 3 - ra ** 3
                worst = max(worst, math.ceil(shell / rb ** 3))
    return 2 * worst + 8
