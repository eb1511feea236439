"""Contact geometry, computed once per pair or sphere-wall contact and shared by every
slot: overlap and normal, effective radius and mass, lever arms, and the relative
velocity at the contact point.  A wall is a sphere of infinite radius and mass."""
import taichi as ti


@ti.func
def effective_pair(radius_i, radius_j, mass_i, mass_j):
    """Effective radius and mass (R*, m*), the harmonic combinations a b / (a + b), of
    two spheres, with one division: q = 1 / ((r_i + r_j)(m_i + m_j)),
    R* = r_i r_j (m_i + m_j) q, m* = m_i m_j (r_i + r_j) q.  A wall enters as a sphere
    of infinite radius and mass, done by the caller (R* = r, m* = m).

    One division, not two, and one that needs only the radii and masses: the pair
    loop waits on a chain of roots (the distance, sqrt(R* d), the damping's root), and
    the compiler (fast math) moves a division of R* or m* into that chain, after the
    multiplication by d, where q's runs beside the first root
    (docs/notes/2026-12-21-pair-law-chain.md)."""
    sum_r = radius_i + radius_j
    sum_m = mass_i + mass_j
    q = 1.0 / (sum_r * sum_m)
    return radius_i * radius_j * sum_m * q, mass_i * mass_j * sum_r * q


@ti.func
def sphere_overlap(offset, reach):
    """(is_touching, overlap d = (r_i + r_j) - |x_i - x_j| (m), unit normal n from j to
    i) of two spheres whose centres are ``offset`` = x_i - x_j apart and whose radii sum
    to ``reach``.  Coincident centres count as not touching (no normal exists).  The
    root is taken only for touching pairs."""
    distance_sqr = offset.norm_sqr()
    is_touching = distance_sqr < reach * reach and distance_sqr > 0
    overlap = 0.0
    normal = ti.Vector([0.0, 0.0, 0.0])
    if is_touching:
        distance = ti.sqrt(distance_sqr)
        overlap = reach - distance
        normal = offset * (1.0 / distance)
    return is_touching, overlap, normal


@ti.func
def wall_overlap(position, radius, axis: ti.template(), sign: ti.template(), plane):
    """Overlap d = r - (distance from the centre to the plane) (m) of a sphere with the
    wall plane x[axis] = plane facing ``sign`` (+1: into +axis), and the wall's normal
    (pointing into the box).  d <= 0 when they do not touch."""
    overlap = radius - sign * (position[axis] - plane)
    normal = ti.Vector([0.0, 0.0, 0.0])
    normal[axis] = 1.0 * sign
    return overlap, normal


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
