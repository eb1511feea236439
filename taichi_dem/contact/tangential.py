"""Tangential slot: a spring with Coulomb cap and stick damping.

Two forms of the stored state, chosen at compile time:
- ``history`` (LIGGGHTS "tangential history"): the spring stores a displacement xi;
  F_t = -k_t xi with the current k_t.
- ``increment`` (the form LAMMPS moved its Mindlin model to): the spring stores the
  elastic force itself, incremented by -k_t v_t dt, so a change of stiffness (radii
  growing) does not rescale the stored force.
"""
import taichi as ti


@ti.func
def tangential_force(spring, tangential_velocity, normal, k_t, gamma_t, friction_cap, dt,
                     store_force: ti.template()):
    """Advance a contact's tangential spring one step and return (F_t on i, new spring).

    history:   xi += v_t dt; xi -= (xi.n) n; F_t = -k_t xi.
    increment: fs -= k_t v_t dt; fs -= (fs.n) n; F_t = fs.
    If |elastic F_t| > mu |F_n| (friction_cap) the contact slides: F_t is scaled to the
    cap and the spring is reset to match it, no damping; else F_t -= gamma_t v_t.
    """
    new_spring = spring
    elastic = ti.Vector([0.0, 0.0, 0.0])
    if ti.static(store_force):
        new_spring = spring - k_t * tangential_velocity * dt
        new_spring -= new_spring.dot(normal) * normal
        elastic = new_spring
    else:
        new_spring = spring + tangential_velocity * dt
        new_spring -= new_spring.dot(normal) * normal
        elastic = -k_t * new_spring
    force = elastic - gamma_t * tangential_velocity
    magnitude_sqr = elastic.norm_sqr()
    if magnitude_sqr > friction_cap * friction_cap:  # sliding (squared: no root when sticking)
        force = elastic * (friction_cap / ti.sqrt(magnitude_sqr))
        if ti.static(store_force):
            new_spring = force
        else:
            new_spring = -force / k_t
    return force, new_spring
