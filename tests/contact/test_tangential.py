"""The two forms of the tangential spring (contact/tangential.py) against each other
and against what each must do when the stiffness changes with the contact radius.

A contact is driven with a prescribed tangential velocity and stiffness, one call per
step, as the pair loop calls it:
- at constant stiffness the stored displacement (history) and the stored force
  (increment) give the same force at every step;
- sheared by xi0 and then held still while k_t doubles (the contact radius grows by
  4x as spheres swell), history's force doubles with k_t although nothing moved, and
  increment's stays -k_t0 xi0: the inconsistency the increment form removes;
- both slide at the Coulomb cap mu |F_n|.
"""
import numpy as np
import pytest
import taichi as ti

DT = 1e-4


def drive(store_force: bool, v_t: np.ndarray, k_t: np.ndarray, cap: float) -> np.ndarray:
    from taichi_dem.contact import tangential

    steps = len(k_t)
    out = ti.Vector.field(3, ti.f64, steps)
    vel = ti.Vector.field(3, ti.f64, steps)
    stiff = ti.field(ti.f64, steps)
    vel.from_numpy(v_t)
    stiff.from_numpy(k_t)

    @ti.kernel
    def run():
        ti.loop_config(serialize=True)
        for _ in range(1):
            spring = ti.Vector([0.0, 0.0, 0.0])
            normal = ti.Vector([0.0, 0.0, 1.0])
            for s in range(steps):
                force, spring = tangential.tangential_force(spring, vel[s], normal, stiff[s], 0.0, cap, DT,
                                                            ti.static(store_force))
                out[s] = force

    run()
    return out.to_numpy()


def shear_then_hold(steps=200, shear_steps=50, speed=1e-3):
    v = np.zeros((steps, 3))
    v[:shear_steps, 0] = speed
    return v, speed * shear_steps * DT


@pytest.mark.parametrize("store_force", [False, True])
def test_constant_stiffness_forms_agree(store_force):
    v, _ = shear_then_hold()
    v[100:150, 1] = -2e-3  # a second shear, sideways
    k = np.full(len(v), 50.0)
    ref = drive(False, v, k, cap=1e9)
    np.testing.assert_allclose(drive(store_force, v, k, cap=1e9), ref, rtol=1e-12, atol=1e-18)
    assert abs(ref[-1, 0]) > 0 and abs(ref[-1, 1]) > 0


def test_history_rescales_a_held_spring_increment_does_not():
    v, xi0 = shear_then_hold()
    k0 = 50.0
    k = np.full(len(v), k0)
    k[60:] = np.linspace(k0, 2 * k0, len(v) - 60)  # stiffness grows after the shear stops
    history = drive(False, v, k, cap=1e9)
    increment = drive(True, v, k, cap=1e9)
    np.testing.assert_allclose(history[50, 0], -k0 * xi0, rtol=1e-12)
    np.testing.assert_allclose(increment[50, 0], -k0 * xi0, rtol=1e-12)
    np.testing.assert_allclose(history[-1, 0], -2 * k0 * xi0, rtol=1e-12)  # grew with k_t, nothing moved
    np.testing.assert_allclose(increment[-1, 0], -k0 * xi0, rtol=1e-12)  # unchanged


@pytest.mark.parametrize("store_force", [False, True])
def test_both_forms_slide_at_the_coulomb_cap(store_force):
    v = np.zeros((300, 3))
    v[:, 0] = 5.0  # keeps shearing: the elastic force would reach k v t = 7.5 N
    f = drive(store_force, v, np.full(300, 50.0), cap=0.3)
    assert np.all(np.linalg.norm(f, axis=1) <= 0.3 * (1 + 1e-12))
    np.testing.assert_allclose(f[-1], [-0.3, 0.0, 0.0], rtol=1e-12)
    # Once sliding, the spring holds the cap: reversing the motion unloads from it.
    v2 = v.copy()
    v2[250:, 0] = -5.0
    f2 = drive(store_force, v2, np.full(300, 50.0), cap=0.3)
    np.testing.assert_allclose(f2[250, 0], -0.3 + 50.0 * 5.0 * DT, rtol=1e-9)
