"""Normal slot: Hertz elastic stiffness (LIGGGHTS "hertz")."""
import taichi as ti


@ti.func
def hertz_stiffnesses(youngs_eff, shear_eff, radius_eff, overlap):
    """Hertz-Mindlin stiffnesses (N/m) for overlap d (m):
    k_n = 4/3 Y* sqrt(R* d),  S_n = 2 Y* sqrt(R* d),  k_t = S_t = 8 G* sqrt(R* d).
    Returns (k_n, S_n, k_t)."""
    root = ti.sqrt(radius_eff * overlap)
    return 4.0 / 3.0 * youngs_eff * root, 2.0 * youngs_eff * root, 8.0 * shear_eff * root
