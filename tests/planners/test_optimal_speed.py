"""The pieces added to make ``optimal`` fast and its reference bounded: the consistent start fit, the DP's
reachable box, the invariant form of the PSD conditions, the time limit, the independent 1 ms check."""

import itertools

import numpy as np
import pytest

import pkm_env
from pkm_env.scores import score_motion

pytest.importorskip("casadi")

from planners._common import zoh_rollout  # noqa: E402
from planners.optimal import plan_optimal, step_grid  # noqa: E402
from planners.optimal_bound import _branch_kappa, _zeta_grid, dp_start  # noqa: E402
from planners.optimal_nlp import psd_coefficients, shifted_psd_conditions  # noqa: E402
from planners.optimal_sqp import _fit_motion  # noqa: E402


def test_fit_motion_is_consistent_and_recovers_a_motion(rng):
    """Unequal intervals: a motion rolled out interval by interval is fitted back (eps -> 0), and any fit
    is a motion of the double integrator from rest."""
    counts, dt, tp = step_grid(1003, 7, 1e-3)
    tn = tp[0::2]
    zeta0 = np.array([0.01, -0.02, 0.03])
    us = rng.normal(0, 1.0, (7, 3))
    xs = [np.r_[zeta0, np.zeros(3)]]
    for k in range(7):                                  # the exact rollout, one interval at a time
        z, zd = zoh_rollout(xs[-1][:3], xs[-1][3:], us[k:k + 1], dt[k])
        xs.append(np.r_[z[-1], zd[-1]])
    xs = np.array(xs)
    xf, uf = _fit_motion(np.r_[zeta0, np.zeros(3)], xs[:, :3], dt, tn, 1e-14)
    np.testing.assert_allclose(uf, us, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(xf, xs, atol=1e-9)
    # a target that is no motion (noise): the fit still is one
    xg, ug = _fit_motion(np.r_[zeta0, np.zeros(3)], xs[:, :3] + rng.normal(0, 1e-3, xs[:, :3].shape), dt, tn, 1e-6)
    h = dt[:, None]
    np.testing.assert_allclose(xg[0], np.r_[zeta0, np.zeros(3)], atol=1e-15)
    np.testing.assert_allclose(xg[1:, 3:], xg[:-1, 3:] + h * ug, atol=1e-12)
    np.testing.assert_allclose(xg[1:, :3], xg[:-1, :3] + h * xg[:-1, 3:] + 0.5 * h * h * ug, atol=1e-12)


def test_dp_start_max_min_against_brute_force(robot):
    """On a 5^3 grid and 3 samples (one cell per step), every path from the start is enumerated."""
    task = pkm_env.make_task("line-singular", robot=robot)
    n = 5
    times = np.array([0.0, 0.1, 0.2])
    z, kmin = dp_start(robot, task, times, grid_points=n)
    ax, Z = _zeta_grid(robot.params.zeta_max, n)
    K = _branch_kappa(robot.params, task.pose(times)[0], Z, task.branch_sign).reshape(3, n, n, n)
    s = tuple(int(np.argmin(np.abs(ax - v))) for v in task.start_zeta)
    best = -1.0
    steps = list(itertools.product((-1, 0, 1), repeat=3))
    for a in steps:
        c1 = tuple(np.add(s, a))
        if min(c1) < 0 or max(c1) >= n:
            continue
        for b in steps:
            c2 = tuple(np.add(c1, b))
            if min(c2) < 0 or max(c2) >= n:
                continue
            best = max(best, min(K[0][s], K[1][c1], K[2][c2]))
    assert kmin == pytest.approx(best, abs=1e-15)
    assert z.shape == (3, 3)


def test_shifted_psd_conditions_equal_the_coefficients_of_both_matrices(rng):
    import casadi as ca

    M, lam, mu = ca.SX.sym("M", 3, 3), ca.SX.sym("lam"), ca.SX.sym("mu")
    c1 = M[0, 0] + M[1, 1] + M[2, 2]
    c2 = (M[0, 0] * M[1, 1] - M[0, 1] ** 2) + (M[0, 0] * M[2, 2] - M[0, 2] ** 2) + (M[1, 1] * M[2, 2] - M[1, 2] ** 2)
    f = ca.Function("f", [M, lam, mu], [shifted_psd_conditions(c1, c2, ca.det(M), lam, mu)])
    g = ca.Function("g", [M, lam, mu], [ca.vertcat(psd_coefficients(lam * ca.SX.eye(3) - M),
                                                   psd_coefficients(M - mu * ca.SX.eye(3)))])
    for _ in range(50):
        R = rng.normal(size=(3, 3))
        S = R.T @ R
        la, m = rng.uniform(0, 5), rng.uniform(0, 2)
        np.testing.assert_allclose(np.asarray(f(S, la, m)), np.asarray(g(S, la, m)), rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("clock", ["wall", "cpu"])
def test_time_limit_stops_and_is_recorded(robot, clock):
    task = pkm_env.make_task("line-singular", robot=robot)
    out = plan_optimal(robot, task, time_limit_s=1e-3, time_limit_clock=clock)
    d = out["diagnostics"]
    assert d["timed_out"] and out["settings"]["time_limit_s"] == 1e-3
    assert {e["status"] for e in d["log"]} <= {"time_limit", "User_Requested_Stop"} and d["log"]
    # the iterate is still certified at 1 ms: success says what score_motion says
    s = score_motion(robot, task, out["t"], out["zeta"], out["zetadot"], out["zetaddot"], disturbance=False)
    assert out["success"] == bool(s.feasible)
    with pytest.raises(ValueError, match="time_limit_clock"):
        plan_optimal(robot, task, time_limit_s=1.0, time_limit_clock="gpu")


@pytest.mark.parametrize("task_id", ["rotate-singular", "line-singular"])
def test_independent_check_agrees_with_score_motion(planned, task_id):
    """Energy-based efforts and algebraic kinematics vs eq. 18 and the angle-based model, at 1 ms."""
    from planners.ipopt_reference import independent_check

    robot, task, res = planned("ddp-effort", task_id)
    c = independent_check(robot, task, res.t, res.zeta, res.zetadot, res.zetaddot)
    s = score_motion(robot, task, res.t, res.zeta, res.zetadot, res.zetaddot, disturbance=False)
    assert c["n_samples"] == res.t.size
    assert c["peak_effort_ratio"] == pytest.approx(s.peak_effort_ratio, rel=1e-8)
    assert c["min_rigidity"] == pytest.approx(s.min_rigidity, abs=1e-7)


def test_iteration_budget_stops_the_running_solve(robot):
    """The budget is shared by every solve of the call and stops a running one (deterministically)."""
    task = pkm_env.make_task("rotate-singular", robot=robot)
    out = plan_optimal(robot, task, max_total_iter=5)
    d = out["diagnostics"]
    assert d["iteration_budget_spent"] and not d["timed_out"] and out["nit"] == 5
    solves = [e for e in d["log"] if e["status"] != "iteration_budget"]
    assert solves[0]["status"] == "Iteration_Cap" and solves[0]["iterations"] == 5
    assert out["nit"] == sum(e["iterations"] for e in solves)
    assert not out["success"] and out["message"].startswith("no feasible motion found")
    ev = d["starts_tried"]
    assert [e["start"] for e in ev] == ["dp"] and ev[0]["iterations"] == 5       # the evidence of the verdict
    again = plan_optimal(robot, task, max_total_iter=5)
    np.testing.assert_array_equal(again["actions"], out["actions"])             # the same plan, bit for bit
