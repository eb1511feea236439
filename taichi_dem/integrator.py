"""Velocity Verlet for translation and rotation (as LIGGGHTS nve/sphere).

A step is: half kick (v += dt/2 F/m, w += dt/2 T/I), drift (x += dt v), new forces,
half kick.  Spheres are free to rotate; I = 2/5 m r^2.
"""
import taichi as ti


INERTIA_FACTOR = 0.4  # solid sphere: I = 2/5 m r^2


def sphere_inertia_host(mass, radius):
    """I = 2/5 m r^2 (kg m^2) of numbers or numpy arrays."""
    return INERTIA_FACTOR * mass * radius * radius


@ti.func
def sphere_inertia(mass, radius):
    """I = 2/5 m r^2 (kg m^2), inside kernels."""
    return INERTIA_FACTOR * mass * radius * radius


@ti.func
def half_kick(state: ti.template(), i, dt):
    """v += dt/2 F/m and omega += dt/2 T/I for sphere i."""
    # plain stores, not +=: slot i is this thread's alone, and a += on a field is
    # atomic inside a team's parallel loop (step.py)
    state.v[i] = state.v[i] + 0.5 * dt * state.force[i] / state.mass[i]
    state.omega[i] = state.omega[i] + 0.5 * dt * state.torque[i] / state.inertia[i]


@ti.func
def drift(state: ti.template(), i, dt):
    """x += dt v for sphere i."""
    state.x[i] = state.x[i] + dt * state.v[i]
