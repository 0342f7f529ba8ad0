import math

import numpy as np
import pytest

import pkm_env
from pkm_env.errors import InvalidInputError
from pkm_env.scores import SCORE_KEYS, score_motion
from pkm_env.tasks import make_task

SPEC_KEYS = {"peak_effort_ratio", "feasible", "min_rigidity", "mean_rigidity", "stroke_ok", "speed_ok",
             "singularity_crossing", "disturbed_final_error_mm", "disturbed_final_error_deg",
             "disturbed_max_error_mm", "disturbed_max_error_deg"}


def _still(task, t, zeta):
    n = len(t)
    z = np.tile(np.asarray(zeta, float), (n, 1))
    return z, np.zeros((n, 3)), np.zeros((n, 3))


def _wiggle(task, t, amp, omega, axis=0):
    """zeta = start + amp (1 - cos(omega t)) on one axis, with its exact derivatives."""
    z, zd, zdd = _still(task, t, task.start_zeta)
    z[:, axis] += amp * (1 - np.cos(omega * t))
    zd[:, axis] = amp * omega * np.sin(omega * t)
    zdd[:, axis] = amp * omega**2 * np.cos(omega * t)
    return z, zd, zdd


def test_keys_and_nan_without_disturbance(robot):
    task = make_task("rotate-singular")
    t = task.sample_times()
    s = score_motion(robot, task, t, *_still(task, t, task.start_zeta), disturbance=False)
    d = s.as_dict()
    assert set(d) == SPEC_KEYS and tuple(d) == SCORE_KEYS
    assert all(math.isnan(d[k]) for k in SPEC_KEYS if k.startswith("disturbed"))
    assert s.efforts.shape == s.effort_ratio.shape == (len(t), 6)
    assert s.rigidity.shape == s.det_A_hat.shape == (len(t),)
    assert d["min_rigidity"] == pytest.approx(s.rigidity.min())
    assert d["mean_rigidity"] == pytest.approx(s.rigidity.mean())


def test_peak_effort_of_the_drive_mass_alone():
    """Hand-computed: with (almost) massless links the zeta force is the reflected mass times zetaddot."""
    params = pkm_env.RobotParams(m1=1e-9, m2=1e-9, m3=1e-9, I2=1e-12, I3=1e-12, mN=1e-9, IN=1e-12,
                                 drive_inertia_theta=0.0, drive_mass_zeta=430.0)
    robot = pkm_env.Robot(params)
    task = make_task("rotate-singular", robot=robot)
    t = task.sample_times()
    amp, omega = 0.01, 10.0                        # peak acceleration amp omega^2 = 1.0 m/s^2 at t = 0
    s = score_motion(robot, task, t, *_wiggle(task, t, amp, omega), disturbance=False)
    assert s.peak_effort_ratio == pytest.approx(430.0 * amp * omega**2 / 500.0, rel=1e-6)   # 0.86
    np.testing.assert_allclose(s.efforts[:, 3], 430.0 * amp * omega**2 * np.cos(omega * t), atol=1e-5)
    assert s.feasible
    # 1.5 m/s^2 needs 645 N > 500 N: infeasible by effort only
    s = score_motion(robot, task, t, *_wiggle(task, t, 0.015, omega), disturbance=False)
    assert s.peak_effort_ratio == pytest.approx(1.29, rel=1e-6)
    assert not s.feasible and s.stroke_ok and s.speed_ok and not s.singularity_crossing


def test_crossing_is_judged_by_det_sign_not_by_efforts(robot):
    """zeta = 0 on rotate-singular crosses the type II singularity at alpha = -40 deg (SPEC 5)."""
    task = make_task("rotate-singular")
    t = np.linspace(0.0, task.duration, 1502)      # no sample lands on t = 0.75 s exactly
    s = score_motion(robot, task, t, *_still(task, t, np.zeros(3)), disturbance=False)
    assert s.singularity_crossing and not s.feasible
    assert np.isfinite(s.peak_effort_ratio) and s.peak_effort_ratio < 1.0   # the samples miss the spike
    i = int(np.argmin(s.rigidity))
    X, _, _ = task.pose(t[i])
    assert abs(np.rad2deg(X[2]) + 40.0) < 0.2 and s.min_rigidity < 0.01
    assert np.sign(s.det_A_hat[0]) != np.sign(s.det_A_hat[-1])


def test_stroke_and_zeta_speed_limits(robot):
    task = make_task("rotate-singular")
    t = task.sample_times()
    z, zd, zdd = _still(task, t, task.start_zeta)
    assert score_motion(robot, task, t, z, zd, zdd, disturbance=False).feasible
    z2 = z.copy()
    z2[700, 0] = -0.3000001                       # just outside the stroke, chains still close
    s = score_motion(robot, task, t, z2, zd, zdd, disturbance=False)
    assert not s.stroke_ok and not s.feasible and s.speed_ok
    zd2 = zd.copy()
    zd2[500, 2] = 0.1701                          # the motion is not integrated: only the speed is judged
    s = score_motion(robot, task, t, z, zd2, zdd, disturbance=False)
    assert not s.speed_ok and not s.feasible and s.stroke_ok
    zd2[500, 2] = 0.1699
    assert score_motion(robot, task, t, z, zd2, zdd, disturbance=False).speed_ok


def test_theta_speed_against_finite_differences(robot):
    """The theta speeds come from joint_velocities; check them against d theta / dt of the IK."""
    task = make_task("rotate-singular")
    t = task.sample_times()
    z, zd, zdd = _still(task, t, task.start_zeta)
    s = score_motion(robot, task, t, z, zd, zdd, disturbance=False)
    X, _, _ = task.pose(t)
    theta, _ = robot.inverse_kinematics(X, z)
    fd = np.abs(np.gradient(np.unwrap(theta, axis=0), t, axis=0)) / 107.0
    np.testing.assert_allclose(s.joint_speed_ratio[1:-1, :3], fd[1:-1], atol=2e-5)
    peak_thetadot = float(np.max(np.abs(np.gradient(np.unwrap(theta, axis=0), t, axis=0))))
    slow = pkm_env.Robot(robot.params.replace(speed_limits=(0.9 * peak_thetadot,) * 3 + (0.17,) * 3))
    s = score_motion(slow, make_task("rotate-singular", robot=slow), t, z, zd, zdd, disturbance=False)
    assert not s.speed_ok and not s.feasible


def test_unreachable_samples(robot):
    task = make_task("line-singular")
    t = task.sample_times()
    s = score_motion(robot, task, t, *_still(task, t, task.start_zeta), disturbance=False)
    assert not s.reachable and not s.feasible and s.peak_effort_ratio == math.inf
    assert s.min_rigidity == 0.0


def test_bad_input(robot):
    task = make_task("rotate-singular")
    t = task.sample_times()
    z, zd, zdd = _still(task, t, task.start_zeta)
    with pytest.raises(InvalidInputError, match="spacing"):
        score_motion(robot, task, t[::2], z[::2], zd[::2], zdd[::2], disturbance=False)
    with pytest.raises(InvalidInputError, match="duration"):
        score_motion(robot, task, t[:-1], z[:-1], zd[:-1], zdd[:-1], disturbance=False)
    with pytest.raises(InvalidInputError, match="zetadot"):
        score_motion(robot, task, t, z, zd[:-1], zdd, disturbance=False)
    z_nan = z.copy()
    z_nan[3, 1] = np.nan
    with pytest.raises(InvalidInputError, match="zeta"):
        score_motion(robot, task, t, z_nan, zd, zdd, disturbance=False)


def test_disturbed_scores(robot):
    pytest.importorskip("pkm_env.disturbance")
    task = make_task("rotate-singular")
    t = task.sample_times()
    s = score_motion(robot, task, t, *_still(task, t, task.start_zeta), disturbance=True)
    d = s.as_dict()
    for k in ("disturbed_final_error_mm", "disturbed_final_error_deg", "disturbed_max_error_mm",
              "disturbed_max_error_deg"):
        assert np.isfinite(d[k]) and d[k] >= 0
    assert d["disturbed_max_error_mm"] >= d["disturbed_final_error_mm"]
