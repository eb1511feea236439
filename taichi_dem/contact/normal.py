"""Normal slot: Hertz elastic stiffness and the normal force (LIGGGHTS "hertz")."""
import taichi as ti


@ti.func
def hertz_stiffnesses(youngs_eff, shear_eff, contact_root):
    """Hertz-Mindlin stiffnesses (N/m) from a = sqrt(R* d) (m):
    k_n = 4/3 Y* a,  k_t = S_t = 8 G* a  (and S_n = 2 Y* a, used by the damping slot).
    Returns (k_n, k_t)."""
    return 4.0 / 3.0 * youngs_eff * contact_root, 8.0 * shear_eff * contact_root


@ti.func
def normal_force(k_n, overlap, gamma_n, normal_velocity):
    """Magnitude of the normal force on sphere i (N, positive repels):
    F_n = k_n d - gamma_n v_n, v_n = (v_i - v_j).n with n from j to i (v_n < 0 closing)."""
    return k_n * overlap - gamma_n * normal_velocity
