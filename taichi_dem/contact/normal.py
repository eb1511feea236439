"""Normal slot: Hertz elastic stiffness (LIGGGHTS "hertz")."""
import taichi as ti


@ti.func
def hertz_stiffnesses(youngs_eff, shear_eff, contact_root):
    """Hertz-Mindlin stiffnesses (N/m) from a = sqrt(R* d) (m):
    k_n = 4/3 Y* a,  k_t = S_t = 8 G* a  (and S_n = 2 Y* a, used by the damping slot).
    Returns (k_n, k_t)."""
    return 4.0 / 3.0 * youngs_eff * contact_root, 8.0 * shear_eff * contact_root
