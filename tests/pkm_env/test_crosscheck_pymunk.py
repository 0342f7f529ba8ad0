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
    res = pymunk_inverse(pkm_env.Robot(preset), dt=1e-4, iterations=20)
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


def test_wrapped_theta_in_the_path_gives_the_same_efforts(robot):
    t = 1e-4 * np.arange(301)
    q, qd, _ = robot.full_coordinates(*REFERENCE_MOTION(t))
    results = []
    for shift in (0.0, 2 * np.pi):
        path = q[1:].copy()
        path[:, [1, 4, 7]] += shift * np.array([1, -1, 1])
        drv = PymunkDriver(robot, iterations=50)
        drv.reset(q[0], qd[0])
        results.append(drv.drive(path)[0])
    np.testing.assert_allclose(results[1], results[0], atol=1e-6 * np.abs(results[0]).max())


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


def test_disturbance_study_agrees_with_pymunk(robot):
    """simulate_disturbed (analytic, RK4 2 ms) against the same controller and moment in pymunk (1e-4 s)."""
    from pkm_env.crosscheck.compare import pymunk_tracking
    from pkm_env.disturbance import simulate_disturbed
    from pkm_env.tasks import make_task

    task = make_task("rotate-singular")
    t = task.sample_times()[:801]                                   # the first 0.8 s
    X, Xd, Xdd = task.pose(t)
    z = np.broadcast_to(task.start_zeta + np.array([0.0, 0.04, -0.03]), (t.size, 3))   # asymmetric: x, y move too
    zd = np.zeros_like(z)
    ana = simulate_disturbed(robot, t, X, Xd, Xdd, z, zd, zd)
    pm = pymunk_tracking(robot, t, X, Xd, Xdd, z, zd, zd, dt=1e-4)
    d = ana.as_dict()
    assert d["disturbed_max_error_mm"] > 0.3 and d["disturbed_max_error_deg"] > 1.0
    for key in ["final_error_mm", "final_error_deg", "max_error_mm", "max_error_deg"]:
        assert pm[key] == pytest.approx(d["disturbed_" + key], rel=0.01)
    X_pm = pm["X"][::2]                                             # analytic samples every 2 ms
    assert np.abs(X_pm[:, :2] - ana.X[:, :2]).max() < 5e-6
    assert np.abs(X_pm[:, 2] - ana.X[:, 2]).max() < np.deg2rad(0.02)


def test_pkm_crosscheck_command(capsys):
    import json

    from training.cli import main

    assert main(["crosscheck", "--preset", "links_only", "--no-mujoco", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["ok"] is True and len(out["rows"]) == 10
    assert {r["check"] for r in out["rows"]} >= {"pymunk inverse dynamics (dt 1e-4)", "pymunk forward dynamics 0.5 s"}
    assert all(r["value"] <= r["tolerance"] for r in out["rows"])
    from pkm_env.crosscheck.compare import format_table

    table = format_table(out["rows"]).splitlines()
    assert len(table) == 2 + 10 and all(line.endswith("yes") for line in table[2:])
