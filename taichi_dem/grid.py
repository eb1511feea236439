"""Neighbour search: a count-sorted cell grid feeding per-sphere Verlet lists.

Cells have edge at least  2 r_max + skin  (r_max, skin at build time), so every pair
closer than r_i + r_j + skin lies in adjacent cells.  Spheres are counted per cell,
the counts prefix-summed, and the spheres sorted by cell (no per-cell capacity), in
ascending index within a cell.
Two layouts, chosen at set-up (``contact.grid``):
- ``dense``: the box divided into cells, indices clamped to the box (a sphere
  outside it counts in the nearest boundary cell, which keeps the search exact).
  Used when the box holds at most 16 cells per sphere at the smallest cell size, or
  at most the 65,536 a dense grid allocates for up to 4096 spheres anyway (sizing.py).
- ``hashed``: cells hashed into 2^k >= 2N buckets, so only occupied cells cost
  memory and the domain may be huge or open.  Two cells sharing a bucket only add
  candidates (the distance test rejects them); a bucket already visited for a
  sphere is skipped so no pair is listed twice.

Each sphere i keeps a half list of neighbours j > i with r_i + r_j + skin > |x_i - x_j|
and the tangential spring of each.  On a dense grid the spheres are renumbered in cell
order at every build (every per-sphere field moves with its sphere; ids stay, see
state.py), so a sphere's partners j > i are the rest of its own row of cells and the
four rows above it, contiguous runs of slots: a half stencil without a j > i test, and
neighbours near each other in memory; the cells of a run that lie beyond the sphere's
widest reach are not walked.  The hashed layout lists by walking each of the
27 cells from its highest index down to j <= i.  The list stays valid while no sphere has moved
or grown by more than half the skin since the build:
    2 max_i (|x_i - x_i,build| + (r_i - r_i,build)) < skin,
so rebuilds happen only when the skin is used up (radius growth counts).
A list that would exceed its capacity is never truncated: the needed size is
recorded, the old lists are kept, the rest of the launch is abandoned, and the host
raises (``raise_on_overflow``).
"""

import math

import numpy as np
import taichi as ti

from .contact import history
from .errors import CapacityError
from .runtime import host_real
from .sizing import (DENSE_CELLS_PER_SPHERE, bucket_count_for, cell_slots, choose_layout,  # noqa: F401
                     dense_cell_limits, estimate_capacity, list_slots, smallest_cell_size)

CELL_CLAMP = 1 << 20  # cell indices are clamped to +-2^20: a NaN or runaway position
# must not become an out-of-range index (that segfaults the CPU backend).


# Rows of three cells (dz, dy offsets) holding a dense-grid sphere's partners j > i once
# cells are in slot order: its own row (from the next slot on), then the four rows above.
UPPER_ROWS = ((0, 0), (0, 1), (1, -1), (1, 0), (1, 1))


def _twin(alloc, f):
    """A field of f's element type and shape."""
    if isinstance(f, ti.MatrixField):
        return alloc.vector(f.n, f.dtype, f.shape)
    return alloc.field(f.dtype, f.shape)


@ti.func
def _copy_slot(dst: ti.template(), a, src: ti.template(), b):
    """dst[a] = src[b] for a per-sphere field, whole rows for an (N, K) one."""
    if ti.static(len(dst.shape) == 2):
        for w in ti.static(range(dst.shape[1])):
            dst[a, w] = src[b, w]
    else:
        dst[a] = src[b]


@ti.data_oriented
class NeighbourGrid:
    """Cells and per-sphere half lists of neighbours with their tangential springs.

    ``radii``: the species' dry radii (they size the cells); ``layout``: "dense",
    "hashed" or "auto" (choose_layout).  ``movers``: the owners of per-slot fields (the
    state, the walls), each with ``carried_fields`` (what a sphere keeps from build to
    build) and optionally ``build_records``: a renumbering moves them.

    The layout is compile-time; the box, the skin fraction and the number of cells
    are fields (``origin``, ``extent``, ``limits``, ``skin_fraction``,
    ``bucket_count``), and so is the lists' capacity (``list_capacity``); the lists
    and the cells are allocated in shared sizes (sizing.py), so that other cases of
    the same shape share the kernels."""

    def __init__(self, state, alloc, capacity: int, skin_fraction: float, lower, upper, radii,
                 layout: str = "auto", movers=()):
        n = state.slots
        self.state = state
        # A list holds up to ``capacity`` pairs (the case's, a field); its allocated
        # entries are that rounded up to a shared size.
        self.list_entries, self.layout, allocated_buckets = self.shape_for(state.count, capacity, skin_fraction,
                                                                           lower, upper, radii, layout)
        self.configure(state.count, capacity, skin_fraction, lower, upper, radii, layout)
        self.list_capacity = alloc.field(ti.i32, ())
        self.origin = alloc.vector(3, float, ())
        self.extent = alloc.vector(3, float, ())
        self.limits = alloc.vector(3, ti.i32, ())
        self.skin_fraction = alloc.field(float, ())
        # cells of the dense grid (cell_limits) or hash buckets (a power of two) in use
        self.bucket_count = alloc.field(ti.i32, ())
        self.cells_per_axis = alloc.vector(3, ti.i32, ())
        self.bucket_size = alloc.field(ti.i32, allocated_buckets)
        self.bucket_start = alloc.field(ti.i32, allocated_buckets)
        self.bucket_fill = alloc.field(ti.i32, allocated_buckets)
        self.sphere_bucket = alloc.field(ti.i32, n)
        self.sorted_spheres = alloc.field(ti.i32, n)
        self.neighbour_count = alloc.field(ti.i32, n)
        self.neighbours = ti.field(ti.i32)
        self.springs = ti.Vector.field(3, float)
        # A pair's index and spring together, and the k-th entries of consecutive slots
        # side by side (column-major): the pair loop walks the slots in order and reads
        # the first few entries of each list, so each k is a sequential stream that the
        # prefetcher follows, where rows of ``capacity`` entries cost a cache miss per
        # sphere once the lists outgrow the cache (BENCHMARKS.md).  On a GPU this is also
        # the coalesced layout.
        alloc.place((n, self.list_entries), self.neighbours, self.springs, column_major=True)
        self.new_count = alloc.field(ti.i32, n)
        self.new_neighbours = ti.field(ti.i32)
        self.new_springs = ti.Vector.field(3, float)
        alloc.place((n, self.list_entries), self.new_neighbours, self.new_springs, column_major=True)
        self.x_at_build = alloc.vector(3, float, n)
        self.r_at_build = alloc.field(float, n)
        # Everything held per slot that a sphere keeps from build to build (what a
        # renumbering moves besides the lists), and what each build records per slot
        # (a host renumbering between builds permutes it too).
        self.carried_fields = [f for owner in movers for f in owner.carried_fields]
        self.build_records = [self.x_at_build, self.r_at_build] + [
            f for owner in movers for f in getattr(owner, "build_records", [])]
        # Dense grids renumber the spheres in cell order at every build (below),
        # through a twin of each carried field (and of the sphere's cell).
        self.renumbers = self.layout == "dense"
        if self.renumbers:
            self.moves = [(f, _twin(alloc, f)) for f in self.carried_fields + [self.sphere_bucket]]
        # Scalars: cell edge and skin of the current lists, skin used since the build,
        # the largest list length needed when over capacity (0 = fine), rebuild count.
        self.cell_size = alloc.field(float, ())
        self.skin = alloc.field(float, ())
        self.skin_used = alloc.field(float, ())
        self.overflow_needed = alloc.field(ti.i32, ())
        self.rebuild_count = alloc.field(ti.i32, ())

    @staticmethod
    def _plan(count, capacity, skin_fraction, lower, upper, radii, layout) -> tuple:
        """(shape, the case's numbers) of a grid: see shape_for and configure."""
        capacity = int(capacity)
        smallest_cell = smallest_cell_size(radii, skin_fraction)
        layout = choose_layout(layout, count, lower, upper, smallest_cell)
        if layout == "dense":
            cell_limits = dense_cell_limits(lower, upper, smallest_cell)
            buckets = math.prod(cell_limits)
            extent = [u - l for l, u in zip(lower, upper)]
        else:
            cell_limits = (1, 1, 1)
            buckets = bucket_count_for(count)
            extent = [1.0, 1.0, 1.0]
        shape = (list_slots(capacity, count), layout, cell_slots(layout, buckets, count))
        numbers = {"origin": list(lower), "extent": extent, "limits": list(cell_limits),
                   "skin_fraction": skin_fraction, "bucket_count": buckets, "list_capacity": capacity}
        return shape, numbers

    @classmethod
    def shape_for(cls, count, capacity, skin_fraction, lower, upper, radii, layout="auto") -> tuple:
        """What the kernels hold of a grid (engine.Engine.take_case): the entries
        allocated per list, the layout and the cells or buckets allocated."""
        return cls._plan(count, capacity, skin_fraction, lower, upper, radii, layout)[0]

    def configure(self, count, capacity, skin_fraction, lower, upper, radii, layout="auto") -> None:
        """The case's numbers (box, cells, skin, capacity), written by initialise."""
        self.capacity = int(capacity)
        self._numbers = self._plan(count, capacity, skin_fraction, lower, upper, radii, layout)[1]

    def initialise(self) -> None:
        for name, value in self._numbers.items():
            getattr(self, name)[None] = value
        self.request_rebuild()

    # ------------------------------------------------------------ host operations
    def request_rebuild(self) -> None:
        """Build the lists before the next step (positions were set from outside)."""
        self.skin_used[None] = 1e300

    def invalidate(self) -> None:
        """Empty lists, zero springs, and a build before the next step."""
        self.neighbour_count.fill(0)
        self.springs.fill(0.0)
        self.request_rebuild()

    def checkpoint_fields(self) -> dict:
        """Every field a checkpoint must restore (checkpoint.py), by name: the lists,
        their springs and build records, the cells and skin of the last build."""
        names = ("neighbour_count", "neighbours", "springs", "x_at_build", "r_at_build", "cells_per_axis",
                 "cell_size", "skin", "skin_used", "overflow_needed", "rebuild_count")
        return {name: getattr(self, name) for name in names}

    def overflow(self) -> int:
        """The list length a sphere needed beyond the capacity (0: none)."""
        return int(self.overflow_needed[None])

    # ------------------------------------------------------------ cells
    @ti.func
    def cell_of(self, position):
        """Integer cell of a position; NaN and runaway values are clamped (dense: to
        the box's cells, hashed: to +-2^20), never an out-of-range index."""
        cell = ti.Vector([0, 0, 0])
        for d in ti.static(range(3)):
            value = 0.0
            upper = float(CELL_CLAMP)
            if ti.static(self.layout == "dense"):
                value = self.dense_coordinate(position, d)
                upper = self.cells_per_axis[None][d] - 1.0
            else:
                value = (position[d] - self.origin[None][d]) / self.cell_size[None]
            if not (value == value):  # NaN
                value = 0.0
            lower = 0.0 if ti.static(self.layout == "dense") else -float(CELL_CLAMP)
            cell[d] = ti.cast(ti.floor(ti.math.clamp(value, lower, upper)), ti.i32)
        return cell

    @ti.func
    def dense_coordinate(self, position, d: ti.template()):
        """A position's coordinate along axis d in cells of the dense grid (cell k spans
        [k, k + 1)), as binning and the listing's reach test both take it."""
        return (position[d] - self.origin[None][d]) / self.extent[None][d] * self.cells_per_axis[None][d]

    @ti.func
    def bucket_of(self, cell):
        b = 0
        if ti.static(self.layout == "dense"):
            n = self.cells_per_axis[None]
            b = (cell[2] * n[1] + cell[1]) * n[0] + cell[0]
        else:
            h = (cell[0] * 73856093) ^ (cell[1] * 19349663) ^ (cell[2] * 83492791)
            b = h & (self.bucket_count[None] - 1)
        return b

    @ti.func
    def in_grid(self, cell) -> ti.i32:
        inside = 1
        if ti.static(self.layout == "dense"):
            n = self.cells_per_axis[None]
            for d in ti.static(range(3)):
                if cell[d] < 0 or cell[d] >= n[d]:
                    inside = 0
        return inside

    # ------------------------------------------------------------ rebuild rule
    @ti.func
    def rebuild_due(self) -> ti.i32:
        """The rebuild rule: some sphere has moved or grown by half the skin."""
        return 2.0 * self.skin_used[None] >= self.skin[None]

    @ti.func
    def record_skin_use(self, i, clock):
        """Skin used by sphere i since the build: displacement plus radius growth."""
        used = (self.state.x[i] - self.x_at_build[i]).norm() + (self.state.radius[i] - self.r_at_build[i])
        if not (used == used):
            used = 1e300  # NaN: force a rebuild; the guard reports it
        if used > self.skin_used[None]:  # rarely: the team's workers share this scalar
            ti.atomic_max(self.skin_used[None], used)

    @ti.func
    def overflowed(self) -> ti.i32:
        """1 once a list would have exceeded its capacity (the lists were kept)."""
        return self.overflow_needed[None] != 0

    @ti.func
    def built(self) -> ti.i32:
        return self.overflow_needed[None] == 0

    # ------------------------------------------------------------ build phases
    @ti.func
    def size_cells(self, clock):
        """Cell edge and skin from the current radii (serial reduction)."""
        r_max = 0.0
        r_min = 1e300
        for i in range(self.state.active[None]):
            r_max = ti.max(r_max, self.state.radius[i])
            r_min = ti.min(r_min, self.state.radius[i])
        self.skin[None] = self.skin_fraction[None] * r_min
        self.cell_size[None] = 2.0 * r_max + self.skin[None]
        if ti.static(self.layout == "dense"):
            for d in ti.static(range(3)):
                fit = ti.cast(ti.floor(self.extent[None][d] / self.cell_size[None]), ti.i32)
                self.cells_per_axis[None][d] = ti.max(1, ti.min(self.limits[None][d], fit))
        for b in range(self.bucket_count[None]):
            self.bucket_size[b] = 0
            self.bucket_fill[b] = 0

    @ti.func
    def bin_sphere(self, i, clock):
        b = self.bucket_of(self.cell_of(self.state.x[i]))
        self.sphere_bucket[i] = b
        ti.atomic_add(self.bucket_size[b], 1)

    @ti.func
    def prefix_sum_buckets(self, clock):
        total = 0
        for b in range(self.bucket_count[None]):
            self.bucket_start[b] = total
            total += self.bucket_size[b]

    @ti.func
    def place_sphere(self, i, clock):
        b = self.sphere_bucket[i]
        slot = ti.atomic_add(self.bucket_fill[b], 1)
        self.sorted_spheres[self.bucket_start[b] + slot] = i

    @ti.func
    def list_neighbours(self, i, clock):
        """New half list of sphere i, each pair carrying its old spring."""
        xi = self.state.x[i]
        ri = self.state.radius[i]
        skin = self.skin[None]
        home = self.cell_of(xi)
        seen = ti.Vector([-1] * 27)
        count = 0
        needed = 0
        visited = 0
        for dx, dy, dz in ti.ndrange((-1, 2), (-1, 2), (-1, 2)):
            cell = home + ti.Vector([dx, dy, dz])
            b = self.bucket_of(cell)
            repeat = 1 - self.in_grid(cell)
            if ti.static(self.layout == "hashed"):
                for k in range(visited):
                    if seen[k] == b:
                        repeat = 1
            if repeat == 0:
                if ti.static(self.layout == "hashed"):  # dense cells never repeat
                    seen[visited] = b
                    visited += 1
                # A cell's spheres are in ascending index (place_spheres), so walk it
                # from the top and stop at j <= i: no unpredictable j > i test per
                # candidate (that branch cost most of a rebuild).
                last = self.bucket_start[b] + self.bucket_size[b] - 1
                for s in range(self.bucket_size[b]):
                    j = self.sorted_spheres[last - s]
                    if j <= i:
                        break
                    count, needed = self.consider(i, j, xi, ri, skin, count, needed, False)
        self.finish_list(i, count, needed)

    @ti.func
    def consider(self, i, j, xi, ri, skin, count, needed, renumbered: ti.template()):
        """List j for i if it is within reach plus skin (with the pair's spring from
        the old lists); returns the new (listed, needed) counts."""
        listed, wanted = count, needed
        reach = ri + self.state.radius[j] + skin
        if (self.state.x[j] - xi).norm_sqr() < reach * reach:
            wanted += 1
            if listed < self.list_capacity[None]:
                self.new_neighbours[i, listed] = j
                if ti.static(renumbered):
                    self.new_springs[i, listed] = self.carried_spring_renumbered(i, j)
                else:
                    self.new_springs[i, listed] = history.carried_spring(
                        self.neighbours, self.springs, self.neighbour_count[i], i, j)
                listed += 1
        return listed, wanted

    @ti.func
    def finish_list(self, i, count, needed):
        self.new_count[i] = count
        if needed > self.list_capacity[None]:
            ti.atomic_max(self.overflow_needed[None], needed)

    # ------------------------------------------------------------ dense: cell order
    @ti.func
    def gather_moved(self, k, clock):
        """Slot k's sphere-to-be (old slot sorted_spheres[k]) into the twins."""
        old = self.sorted_spheres[k]
        for move in ti.static(self.moves):
            field, twin = ti.static(move)
            _copy_slot(twin, k, field, old)

    @ti.func
    def renumber_slot(self, k, clock):
        """Slot k takes its twin: the spheres are in cell order."""
        self.place_moved(k, True)

    @ti.func
    def place_moved(self, k, forward: ti.template()):
        """forward: slot k takes its twin (cells in slot order); else the twin goes
        back to its old slot (undo, when a list would overflow)."""
        target = k
        if ti.static(not forward):
            target = self.sorted_spheres[k]
        for move in ti.static(self.moves):
            field, twin = ti.static(move)
            _copy_slot(field, target, twin, k)

    @ti.func
    def carried_spring_renumbered(self, i, j):
        """The spring of new slots (i, j) from the old lists, found under the old
        slots; negated when the old pair was stored the other way round."""
        oi, oj = self.sorted_spheres[i], self.sorted_spheres[j]
        spring = ti.Vector([0.0, 0.0, 0.0])
        if oi < oj:
            spring = history.carried_spring(self.neighbours, self.springs, self.neighbour_count[oi], oi, oj)
        else:
            spring = -history.carried_spring(self.neighbours, self.springs, self.neighbour_count[oj], oj, oi)
        return spring

    @ti.func
    def list_upper_neighbours(self, i, clock):
        """New half list of slot i on a dense grid whose cells are in slot order: the
        partners j > i are exactly the rest of i's row of three cells and the four rows
        above it (13 cells, a half stencil), each a contiguous run of slots: no test of
        j > i, no per-cell walk.  A row, or a run's first or last cell, that lies beyond
        the reach of sphere i (faces_within_reach) is not walked: the list is the same,
        and a fine sphere in a bed of coarse-sized cells tests far fewer candidates."""
        xi = self.state.x[i]
        ri = self.state.radius[i]
        skin = self.skin[None]
        n = self.cells_per_axis[None]
        b = self.sphere_bucket[i]  # the cell it was sorted into (not recomputed: the runs must bracket slot i)
        home = ti.Vector([b % n[0], (b // n[0]) % n[1], b // (n[0] * n[1])])
        near_lo, near_hi = self.faces_within_reach(xi, ri, skin, home)
        first_x = -1 if home[0] > 0 and near_lo[0] != 0 else 0
        last_x = 1 if home[0] + 1 < n[0] and near_hi[0] != 0 else 0
        count = 0
        needed = 0
        for row in ti.static(range(len(UPPER_ROWS))):
            dz = ti.static(UPPER_ROWS[row][0])
            dy = ti.static(UPPER_ROWS[row][1])
            cy = home[1] + dy
            wanted = 1
            if ti.static(dz == 1):
                wanted = near_hi[2]
            if ti.static(dy == 1):
                wanted = wanted * near_hi[1]
            if ti.static(dy == -1):
                wanted = wanted * near_lo[1]
            if wanted != 0 and cy >= 0 and cy < n[1] and home[2] + dz < n[2]:
                centre = b + (dz * n[1] + dy) * n[0]
                start = self.bucket_start[centre + first_x]
                if ti.static(row == 0):
                    start = i + 1
                end = self.bucket_start[centre + last_x] + self.bucket_size[centre + last_x]
                for j in range(start, end):
                    count, needed = self.consider(i, j, xi, ri, skin, count, needed, True)
        self.finish_list(i, count, needed)

    @ti.func
    def faces_within_reach(self, xi, ri, skin, home):
        """(near_lo, near_hi): per axis, 1 where sphere i lies within its widest reach
        r_i + r_max + skin of its cell's lower (upper) face, so that the neighbouring
        cell on that side may hold a partner; 0 where no sphere there can be (every
        such sphere lies beyond that face, farther than any pair's reach).  Measured in
        cell units with a margin of 1e-3 cell for round-off; a sphere clamped into a
        boundary cell from outside the box counts as near the face it crossed and far
        from the other, which is exact (a partner beyond the far face lies a cell away).
        r_max is that of this build: cell_size = 2 r_max + skin (size_cells)."""
        n = self.cells_per_axis[None]
        reach = ri + 0.5 * (self.cell_size[None] + skin)
        near_lo = ti.Vector([1, 1, 1])
        near_hi = ti.Vector([1, 1, 1])
        for d in ti.static(range(3)):
            u = self.dense_coordinate(xi, d)
            reach_u = reach / self.extent[None][d] * n[d] + 1e-3
            near_lo[d] = ti.cast(u - home[d] < reach_u, ti.i32)
            near_hi[d] = ti.cast(home[d] + 1 - u < reach_u, ti.i32)
        return near_lo, near_hi

    @ti.func
    def settle_list(self, i, clock):
        """Slot i takes its new list; or, when some list overflowed, the spheres go back
        to their old slots (which the old lists use) and the old lists stay."""
        if self.overflow_needed[None] == 0:
            count = self.new_count[i]
            self.neighbour_count[i] = count
            for k in range(count):
                self.neighbours[i, k] = self.new_neighbours[i, k]
                self.springs[i, k] = self.new_springs[i, k]
            self.x_at_build[i] = self.state.x[i]
            self.r_at_build[i] = self.state.radius[i]
        elif ti.static(self.renumbers):
            self.place_moved(i, False)

    @ti.func
    def finish_build(self, clock):
        if self.overflow_needed[None] == 0:
            self.skin_used[None] = 0.0
            self.rebuild_count[None] += 1

    def build_phases(self, listers=()) -> tuple:
        """The build of the lists, in order (step.py phases).  ``listers``: (name,
        ti.func(i, skin)) of other owners that list their contacts against the new
        build (the walls), run per sphere when it succeeded."""
        from .step import EACH, IN_ORDER, LOCAL, ONCE, Phase

        renumbering = (Phase("gather_in_cell_order", EACH, self.gather_moved),
                       Phase("renumber_in_cell_order", EACH, self.renumber_slot)) if self.renumbers else ()
        listing = self.list_upper_neighbours if self.renumbers else self.list_neighbours
        return (Phase("size_cells", ONCE, self.size_cells),
                Phase("bin_spheres", EACH, self.bin_sphere),
                Phase("prefix_sum_cells", ONCE, self.prefix_sum_buckets),
                # in slot order: a cell's spheres ascend, which the listing relies on
                Phase("place_spheres", IN_ORDER, self.place_sphere),
                *renumbering,
                Phase("list_neighbours", EACH, listing),
                Phase("settle_lists", EACH, self.settle_list),
                *(Phase(name, LOCAL, self._with_skin(lister), self.built) for name, lister in listers),
                Phase("finish_build", ONCE, self.finish_build))

    def _with_skin(self, lister):
        @ti.func
        def run(i, clock):
            lister(i, self.skin[None])
        return run

    @ti.func
    def update_listed_pairs(self, i, interact: ti.template(), sphere, clock):
        """For each listed pair (i, j > i): spring = interact(sphere, i, j, spring,
        clock), ``sphere`` what interact needs of sphere i, read once."""
        for k in range(self.neighbour_count[i]):
            self.springs[i, k] = interact(sphere, i, self.neighbours[i, k], self.springs[i, k], clock)

    # ------------------------------------------------------------ host helpers
    def pairs(self):
        """numpy (M, 2) array of the listed pairs (i < j, slots) and their springs (M, 3),
        slot by slot, each slot's in list order."""
        counts = self.neighbour_count.to_numpy()[:self.state.active_count].astype(np.int64)
        starts = np.ascontiguousarray(np.cumsum(counts) - counts, dtype=np.int32)
        pairs = np.zeros((int(counts.sum()), 2), dtype=np.int32)
        springs = np.zeros((len(pairs), 3), dtype=host_real())
        if len(pairs):
            self._gather_pairs(starts, pairs, springs)
        return pairs.astype(np.int64), springs

    @ti.kernel
    def _gather_pairs(self, starts: ti.types.ndarray(), pairs: ti.types.ndarray(), springs: ti.types.ndarray()):
        """The listed entries only (reading whole fields would copy every allocated
        entry of every list)."""
        for i in range(starts.shape[0]):
            for k in range(self.neighbour_count[i]):
                row = starts[i] + k
                pairs[row, 0] = i
                pairs[row, 1] = self.neighbours[i, k]
                for d in ti.static(range(3)):
                    springs[row, d] = self.springs[i, k][d]

    def permute(self, order: np.ndarray) -> None:
        """Move the sphere in slot order[k] to slot k, for the active slots: every
        carried field and build record, and the lists renumbered with each pair's
        spring (negated when the pair's order flips, since a spring is stored for the
        pair seen from its first sphere)."""
        n = self.state.active_count
        new_slot = np.empty(n, dtype=np.int64)
        new_slot[order] = np.arange(n)
        pairs, springs = self.pairs()
        a, b = new_slot[pairs[:, 0]], new_slot[pairs[:, 1]]
        springs[a > b] *= -1.0
        first, second = np.minimum(a, b), np.maximum(a, b)
        by_first = np.lexsort((second, first))
        first, second, springs = first[by_first], second[by_first], springs[by_first]
        counts = np.bincount(first, minlength=self.state.slots)
        if counts.max(initial=0) > self.capacity:
            raise self.capacity_error(int(counts.max()))
        rank = np.arange(len(first)) - (np.cumsum(counts) - counts)[first]
        neighbours = np.zeros((self.state.slots, self.list_entries), dtype=np.int32)
        pair_springs = np.zeros((self.state.slots, self.list_entries, 3), dtype=springs.dtype)
        neighbours[first, rank] = second
        pair_springs[first, rank] = springs
        for f in self.carried_fields + self.build_records:
            values = f.to_numpy()
            values[:n] = values[:n][order]
            f.from_numpy(values)
        self.neighbour_count.from_numpy(counts.astype(np.int32))
        self.neighbours.from_numpy(neighbours)
        self.springs.from_numpy(pair_springs)

    def raise_on_overflow(self) -> None:
        needed = self.overflow()
        if needed:
            raise self.capacity_error(needed)

    def capacity_error(self, needed: int) -> CapacityError:
        suggestion = int(needed * 1.5) + 1
        return CapacityError(
            f"a sphere has {needed} neighbours within reach but the neighbour list holds "
            f"{self.capacity}; set contact.neighbour_capacity = {suggestion} in the case "
            f"(or --set contact.neighbour_capacity={suggestion})")
