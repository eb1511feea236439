"""How big the neighbour search is for a case, without Taichi: the grid's cell sizes
and layout and the lists' capacity.  The grid (grid.py) builds with these rules and
the case file's work estimate (config.estimate_work) counts with them."""
import math

# A dense build prefix-sums every cell: at most this many per sphere (counted as at least
# SPHERE_SLOTS_AT_LEAST spheres) keeps that pass small beside the pass over the spheres.
DENSE_CELLS_PER_SPHERE = 16

# Fields are allocated in sizes that many cases share, so that cases of one shape (the
# same species count, grid layout, walls and options, and sizes in the same bracket)
# compile the same kernels: Taichi's cache key names each field's shape, and numbers
# (the box, the materials, gravity, the radii) reach the kernels through fields.  A
# case uses the first ``count`` sphere slots, list entries and cells; the rest wait.
SPHERE_SLOTS_AT_LEAST = 4096
LIST_SLOTS_AT_LEAST = 64
# The lists of a small bed get entries up to this many in all (256 per slot at 4096
# slots), so that beds of any size ratio up to 4 share one list size: the lists are
# column-major (grid.py), so unused entries are never visited, and cost memory only
# (at most this many entries' index and spring, twice: 59 MB in f64).
LIST_ENTRIES_IN_ALL = 1 << 20


def allocated(count: int, at_least: int = 1) -> int:
    """The allocated size for ``count`` entries: the power of two at or above it, at
    least ``at_least``."""
    return max(at_least, 1 << max(0, math.ceil(math.log2(max(count, 1)))))


def sphere_slots(count: int) -> int:
    """Sphere slots allocated for ``count`` spheres."""
    return allocated(count, SPHERE_SLOTS_AT_LEAST)


def list_slots(capacity: int, count: int) -> int:
    """Entries allocated per neighbour list for a capacity of ``capacity`` in a bed of
    ``count`` spheres: the capacity's bracket, and at least LIST_ENTRIES_IN_ALL over
    the sphere slots.  A list overflows at the case's capacity, not at these."""
    return allocated(capacity, max(LIST_SLOTS_AT_LEAST, LIST_ENTRIES_IN_ALL // sphere_slots(count)))


def cell_slots(layout: str, cells: int, count: int) -> int:
    """Cells (dense) or hash buckets allocated for a grid of ``cells`` used cells or
    buckets and ``count`` spheres: the bracket of the sphere slots, so that the
    automatic layout's every dense grid fits."""
    slots = sphere_slots(count)
    shared = DENSE_CELLS_PER_SPHERE * slots if layout == "dense" else bucket_count_for(slots)
    return max(allocated(cells), shared)


def bucket_count_for(n: int) -> int:
    return max(1024, 1 << math.ceil(math.log2(2 * n)))


def dense_cell_limits(lower, upper, smallest_cell: float) -> tuple[int, int, int]:
    """Most cells along each axis a dense grid over the box will ever use."""
    return tuple(max(1, int(math.floor((u - l) / smallest_cell))) for l, u in zip(lower, upper))


def choose_layout(requested: str, count: int, lower, upper, smallest_cell: float) -> str:
    """"dense" where the box holds at most 16 cells per sphere, or at most the 65,536
    cells a dense grid allocates for a bed of up to 4096 spheres anyway (cell_slots),
    else "hashed"."""
    if requested != "auto":
        return requested
    limits = dense_cell_limits(lower, upper, smallest_cell)
    most = DENSE_CELLS_PER_SPHERE * max(count, SPHERE_SLOTS_AT_LEAST)
    return "dense" if math.prod(limits) <= most else "hashed"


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
