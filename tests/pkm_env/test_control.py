"""Tracking controller (pkm_env.control) and the disturbance study (pkm_env.disturbance)."""

import math

import numpy as np
import pytest

import pkm_env
from pkm_env.control import TrackingController
from pkm_env.disturbance import DISTURBED_KEYS, simulate_disturbed
from pkm_env.dynamics import ACTUATED_IDX
from pkm_env.tasks import make_task


def test_default_gains_follow_bandwidth_and_damping():
    p = pkm_env.RobotParams()
    w = 2 * np.pi * p.tracking_bandwidth_hz
    # reflected inertias written out from the SPEC's table: link 2 about A, link 3 as a point mass at B, rotor
    j_theta = 0.26 * 0.104**2 + 1.5e-3 + 0.25 * 0.191**2 + 1.0e-3
    j_zeta = 2.4 + 0.26 + 0.25 + 430.0
    J = np.array([j_theta] * 3 + [j_zeta] * 3)
    np.testing.assert_allclose(p.kp_array, J * w**2)
    np.testing.assert_allclose(p.kd_array, 2 * p.tracking_damping * J * w)
    # the closed loop of each decoupled axis has the requested natural frequency and damping ratio
    for kp, kd, j in zip(p.kp_array, p.kd_array, J):
        poles = np.roots([j, kd, kp])
        np.testing.assert_allclose(np.abs(poles), w, rtol=1e-6)
    q = p.replace(kp=(1.0,) * 6, kd=(2.0,) * 6)
    np.testing.assert_array_equal(q.kp_array, np.ones(6))
    np.testing.assert_array_equal(q.kd_array, 2 * np.ones(6))


@pytest.mark.parametrize("field, value", [("kp", (1.0,) * 5), ("kd", (-1.0,) * 6), ("tracking_bandwidth_hz", 0.0),
                                          ("tracking_damping", float("nan"))])
def test_bad_gains_are_rejected(field, value):
    with pytest.raises(pkm_env.InvalidInputError, match=field):
        pkm_env.RobotParams(**{field: value})


def _plan(task, zeta):
    t = task.sample_times()
    X, Xd, Xdd = task.pose(t)
    z = np.broadcast_to(zeta, (t.size, 3))
    return t, X, Xd, Xdd, z, np.zeros_like(z), np.zeros_like(z)


def test_controller_is_feedforward_on_the_reference_and_saturates(robot):
    task = make_task("rotate-singular")
    plan = _plan(task, task.start_zeta)
    ctrl = TrackingController.from_plan(robot.params, *plan)
    t = plan[0]
    q, qd, _ = robot.full_coordinates(*plan[1:])
    ff = robot.inverse_dynamics(*plan[1:])
    for k in [0, 300, 751, 1500]:
        np.testing.assert_allclose(ctrl(t[k], q[k], qd[k]), ff[k], atol=1e-9)
    # a large error saturates every actuator at its limit, with the sign of the error
    q_off = q[300].copy()
    q_off[ACTUATED_IDX] += np.array([0.5, -0.5, 0.5, 0.01, -0.01, 0.01])
    np.testing.assert_allclose(ctrl(t[300], q_off, qd[300]), -np.sign([0.5, -0.5, 0.5, 1, -1, 1]) *
                               robot.params.effort_limit_array)
    # theta errors are wrapped: a state 2 pi away is on the reference
    q_wrap = q[300].copy()
    q_wrap[ACTUATED_IDX[:3]] += 2 * np.pi
    np.testing.assert_allclose(ctrl(t[300], q_wrap, qd[300]), ff[300], atol=1e-9)


def test_static_disturbance_deflection_matches_the_stiffness(robot):
    """At rest, the deflection under a moment equals J kp^-1 (-holding efforts) of the linearised PD."""
    X0, z0 = np.array([0.01, -0.02, 0.2]), np.array([0.05, -0.02, 0.03])
    t = np.linspace(0.0, 0.6, 601)
    plan = (t, *(np.broadcast_to(a, (t.size, 3)) for a in (X0, np.zeros(3), np.zeros(3), z0, np.zeros(3), np.zeros(3))))
    moment = -0.3
    res = simulate_disturbed(robot, *plan, moment=moment)
    assert res.completed
    hold = robot.inverse_dynamics(X0, 0 * X0, 0 * X0, z0, 0 * z0, 0 * z0, wrench=[0, 0, moment])
    dTheta = -hold / robot.params.kp_array
    dX = robot.jacobian(X0, z0) @ dTheta
    got = res.X[-1] - X0
    np.testing.assert_allclose(got, dX, rtol=0.02, atol=1e-3 * np.abs(dX).max())
    assert res.as_dict()["disturbed_final_error_mm"] == pytest.approx(1000 * np.hypot(*dX[:2]), rel=0.02)
    assert res.as_dict()["disturbed_final_error_deg"] == pytest.approx(np.rad2deg(abs(dX[2])), rel=0.02)
    assert res.trajectory.residual.max() < 1e-9


def test_disturbed_rotate_singular_from_the_most_rigid_start(robot):
    task = make_task("rotate-singular")
    plan = _plan(task, task.start_zeta)
    undisturbed = simulate_disturbed(robot, *plan, moment=0.0)
    assert undisturbed.completed
    assert undisturbed.as_dict()["disturbed_max_error_mm"] < 1e-6       # feed-forward is exact
    assert undisturbed.as_dict()["disturbed_max_error_deg"] < 1e-4
    res = simulate_disturbed(robot, *plan)
    assert res.moment == robot.params.disturbance_moment
    d = res.as_dict()
    assert set(d) == set(DISTURBED_KEYS) and all(math.isfinite(v) for v in d.values())
    assert d["disturbed_max_error_deg"] > 0.1                          # the moment visibly rotates the platform
    assert d["disturbed_max_error_deg"] >= d["disturbed_final_error_deg"]
    assert res.trajectory.residual.max() < 1e-9
    assert np.all(np.abs(res.trajectory.efforts) <= robot.params.effort_limit_array)
    # the 2 ms step of the study agrees with a 0.5 ms one
    fine = simulate_disturbed(robot, *plan, max_step=5e-4)
    for k in DISTURBED_KEYS:
        assert d[k] == pytest.approx(fine.as_dict()[k], rel=1e-4, abs=1e-9)


def test_plan_through_the_singularity_stops_with_inf_scores(robot):
    task = make_task("rotate-singular")
    res = simulate_disturbed(robot, *_plan(task, np.zeros(3)))
    assert not res.completed
    assert "singularity" in [e.kind for e in res.events]
    assert all(v == math.inf for v in res.as_dict().values())
    assert np.all(np.isfinite(res.X)) and res.t[-1] < task.duration


def test_simulate_disturbed_rejects_mismatched_shapes(robot):
    task = make_task("rotate-singular")
    t, X, Xd, Xdd, z, zd, zdd = _plan(task, task.start_zeta)
    with pytest.raises(pkm_env.InvalidInputError, match="zeta"):
        simulate_disturbed(robot, t, X, Xd, Xdd, z[:-1], zd, zdd)
    with pytest.raises(pkm_env.InvalidInputError, match="moment"):
        simulate_disturbed(robot, t, X, Xd, Xdd, z, zd, zdd, moment=float("inf"))


def test_disturbance_study_does_not_depend_on_the_plan_sampling(robot):
    task = make_task("rotate-singular")
    out = []
    for n in (1501, 2001):                                   # 1 ms and 0.75 ms spacing
        t = np.linspace(0.0, task.duration, n)
        X, Xd, Xdd = task.pose(t)
        z = np.broadcast_to(task.start_zeta + np.array([0.0, 0.04, -0.03]), (n, 3))
        res = simulate_disturbed(robot, t, X, Xd, Xdd, z, np.zeros_like(z), np.zeros_like(z))
        assert res.completed and res.t[-1] == pytest.approx(task.duration)
        out.append(res.as_dict())
    for k in DISTURBED_KEYS:
        assert out[1][k] == pytest.approx(out[0][k], rel=1e-4)
