"""Contact geometry: effective radius and mass, lever arms, relative velocity.

Computed once per pair (or sphere-wall contact) and shared by every slot.
"""
import taichi as ti


@ti.func
def effective(a, b):
    """Harmonic combination a b / (a + b): effective radius R* or mass m*.
    A wall enters as b = infinity, done by the caller (R* = r, m* = m)."""
    return a * b / (a + b)


@ti.func
def lever_arm(radius, overlap):
    """Distance from a sphere's centre to the contact point, c = r - d/2 (m), as
    LIGGGHTS uses for torques and contact-point velocities."""
    return radius - 0.5 * overlap


@ti.func
def tangential_velocity(relative_velocity, omega_i, omega_j, arm_i, arm_j, normal):
    """Tangential relative velocity at the contact point (m/s), n pointing from j to i:
    v_t = (v_i - v_j)_t - (c_i w_i + c_j w_j) x n."""
    v_normal_part = relative_velocity.dot(normal) * normal
    return relative_velocity - v_normal_part - (arm_i * omega_i + arm_j * omega_j).cross(normal)
