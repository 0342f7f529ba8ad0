"""The analytic model against MuJoCo (optional extra ``crosscheck``; skipped without mujoco)."""

import numpy as np
import pytest

import pkm_env

mujoco = pytest.importorskip("mujoco")

from pkm_env.crosscheck.compare import REFERENCE_MOTION  # noqa: E402
from pkm_env.crosscheck.mujoco_model import MujocoModel, mujoco_efforts_check, mujoco_forward_check  # noqa: E402

PRESETS = ["prototype", "links_only"]


@pytest.mark.parametrize("preset", PRESETS)
def test_efforts_from_mujoco_terms_at_50_random_states(preset):
    res = mujoco_efforts_check(pkm_env.Robot(preset), n_states=50, seed=0)
    assert res["n_states"] == 50
    assert res["max_rel_error"] < 1e-9
    assert res["mass_matrix_error"] < 1e-12 and res["bias_error"] < 1e-12


def test_coordinates_and_loop_jacobian_match(robot):
    mj = MujocoModel(robot)
    q, qd, _ = robot.full_coordinates([0.02, -0.01, 0.3], [0.05, 0.02, -0.4], [0, 0, 0], [0.1, -0.05, 0.02],
                                      [0.01, 0.0, 0.02], [0, 0, 0])
    _, _, J = mj.terms(q, qd)
    # MuJoCo's tip - c Jacobian in its coordinates equals the project's G mapped by T^-1
    G = robot.constraint_jacobian(q)
    np.testing.assert_allclose(J @ mj.T, G, atol=1e-14)
    # the connect sites coincide on a closed configuration
    d = mj.data
    for i in range(3):
        np.testing.assert_allclose(d.site_xpos[mj.tips[i]], d.site_xpos[mj.cs[i]], atol=1e-14)


@pytest.mark.parametrize("preset", PRESETS)
def test_forward_dynamics_rk4_under_the_analytic_efforts(preset):
    res = mujoco_forward_check(pkm_env.Robot(preset), REFERENCE_MOTION, duration=0.5, dt=1e-4)
    assert res["position_error_um"] < 0.05
    assert res["angle_error_urad"] < 0.5
    assert res["loop_residual_m"] < 1e-7


def test_a_wrong_mass_is_detected():
    nominal = pkm_env.Robot("links_only")
    wrong = MujocoModel(pkm_env.Robot(nominal.params.replace(m3=1.01 * nominal.params.m3)))
    q, qd, qdd = nominal.full_coordinates([0.0, 0.01, 0.2], [0.05, 0.02, -0.4], [0.3, -0.2, 2.0], [0.1, -0.05, 0.02],
                                          [0.01, 0.0, 0.02], [0.2, 0.1, -0.3])
    u_ref, _ = nominal.inverse_dynamics_q(q, qd, qdd)
    assert np.abs(wrong.efforts(q, qd, qdd) - u_ref).max() / np.abs(u_ref).max() > 1e-4
