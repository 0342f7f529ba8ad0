"""The analytic model against pymunk (Chipmunk), an independent engine built from the same parameters."""

import numpy as np
import pytest

import pkm_env
from pkm_env.crosscheck import PymunkDriver
from pkm_env.crosscheck.compare import REFERENCE_MOTION, pymunk_forward, pymunk_inverse

PRESETS = ["prototype", "links_only"]


def test_reset_and_state_round_trip(robot):
    q, qd, _ = robot.full_coordinates([0.02, -0.01, 0.3], [0.05, 0.02, -0.4], [0, 0, 0], [0.1, -0.05, 0.02],
                                      [0.01, 0.0, 0.02], [0, 0, 0])
    drv = PymunkDriver(robot)
    drv.reset(q, qd)
    q2, qd2 = drv.state()
    np.testing.assert_allclose(q2, q, atol=1e-14)
    np.testing.assert_allclose(qd2, qd, atol=1e-14)
    assert drv.loop_residual() < 1e-14
    # one free step keeps the loops closed to the engine's tolerance
    drv.simulate(np.zeros((1, 6)))
    assert drv.loop_residual() < 1e-6


@pytest.mark.parametrize("preset", PRESETS)
def test_inverse_dynamics_along_a_prescribed_motion(preset):
    """(a) each actuator's effort within 5e-4 of its peak at dt = 1e-4 (drive inertias in the bodies)."""
    res = pymunk_inverse(pkm_env.Robot(preset), dt=1e-4, iterations=50)
    assert res["steps"] == 5000
    assert np.all(res["peak"] > np.array([0.1, 0.1, 0.1, 1.0, 1.0, 1.0]))    # every actuator works
    assert np.all(res["rel_error"] < 5e-4), res["rel_error"]
    assert res["loop_residual_m"] < 1e-5


@pytest.mark.parametrize("preset", PRESETS)
def test_forward_dynamics_under_the_analytic_efforts(preset):
    """(b) pymunk under the analytic efforts over 0.5 s: end-effector within 2 um and 50 urad."""
    robot = pkm_env.Robot(preset)
    res = pymunk_forward(robot, dt=1e-4)
    assert res["travel"][0] > 0.019 and res["travel"][2] > 0.2             # the motion is not trivial
    assert res["position_error_um"] < 2.0
    assert res["angle_error_urad"] < 50.0


def test_a_five_percent_inertia_error_is_detected():
    """The tolerance of (a) is tight enough to catch a bug-sized model error (I2 off by 5 %)."""
    nominal = pkm_env.Robot("links_only")
    wrong = pkm_env.Robot(nominal.params.replace(I2=1.05 * nominal.params.I2))
    dt = 1e-4
    t = dt * np.arange(2001)
    m = REFERENCE_MOTION(t)
    q, qd, _ = nominal.full_coordinates(*m)
    u = nominal.inverse_dynamics(*m)
    drv = PymunkDriver(wrong, dt=dt, iterations=50, bias_effort=2 * np.abs(u).max(0) + 0.1)
    drv.reset(q[0], qd[0])
    e, _ = drv.drive(q[1:])
    rel = np.abs(e - u[1:]).max(0) / np.abs(u[1:]).max(0)
    assert rel[:3].max() > 5e-3


def test_too_small_a_bias_is_refused(robot):
    t = 1e-4 * np.arange(501)
    q, qd, _ = robot.full_coordinates(*REFERENCE_MOTION(t))
    drv = PymunkDriver(robot, bias_effort=[1e-3] * 6)
    drv.reset(q[0], qd[0])
    with pytest.raises(pkm_env.InvalidInputError, match="bias_effort"):
        drv.drive(q[1:])


def test_bad_input(robot):
    with pytest.raises(pkm_env.InvalidInputError, match="dt"):
        PymunkDriver(robot, dt=0.0)
    drv = PymunkDriver(robot)
    with pytest.raises(pkm_env.InvalidInputError, match="q0"):
        drv.reset(np.zeros(11))
    with pytest.raises(pkm_env.InvalidInputError, match="q_path"):
        drv.drive(np.zeros((3, 11)))
    with pytest.raises(pkm_env.InvalidInputError, match="efforts"):
        drv.simulate(np.full((2, 6), np.nan))
