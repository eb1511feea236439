"""The tangential springs' lifetime.

A spring is created (zero) at first touch, advanced while the pair overlaps, zeroed
the step the pair separates, and carried unchanged across neighbour-list rebuilds:
when the list of sphere i is rebuilt, each pair (i, j) takes the spring it had in the
old list, or zero if it is new.
"""
import taichi as ti


@ti.func
def carried_spring(old_neighbours: ti.template(), old_springs: ti.template(), old_count, i, j):
    """The spring pair (i, j) had in i's previous list, or zero if it was not there."""
    spring = ti.Vector([0.0, 0.0, 0.0])
    for k in range(old_count):
        if old_neighbours[i, k] == j:
            spring = old_springs[i, k]
    return spring


@ti.func
def separated_spring():
    """A pair that no longer overlaps forgets its history."""
    return ti.Vector([0.0, 0.0, 0.0])
