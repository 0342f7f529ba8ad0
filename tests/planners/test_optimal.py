"""The ``optimal`` planner (max-min kappa_inv under hard limits), its NLP terms, the bound and the DP start."""

import numpy as np
import pytest

import pkm_env
from pkm_env.scores import score_motion

pytest.importorskip("casadi")

from planners.optimal import effort_model, node_motion, step_grid  # noqa: E402
from planners.optimal_bound import dp_start, path_bound  # noqa: E402
from planners.optimal_nlp import effort_constraints, kinematics_function, point_constraints, psd_coefficients  # noqa: E402,E501

TASKS = ["rotate-singular", "line-singular"]


@pytest.mark.parametrize("task_id", TASKS)
def test_plan_respects_every_limit_at_1ms(planned, task_id):
    robot, task, res = planned("optimal", task_id)
    s = score_motion(robot, task, res.t, res.zeta, res.zetadot, res.zetaddot, disturbance=False)
    assert res.success and s.feasible
    assert s.peak_effort_ratio <= 1.0 and s.speed_ok and s.stroke_ok and s.reachable and not s.singularity_crossing
    assert np.sign(robot.det_A_hat(task.X_start, res.zeta[0])) == task.branch_sign
    np.testing.assert_allclose(res.zeta[0], task.start_zeta, atol=1e-12)
    np.testing.assert_allclose(res.zetadot[0], 0.0, atol=1e-12)
    # the samples are one piecewise-constant-acceleration motion (the environment's convention)
    dt = np.diff(res.t)[:, None]
    np.testing.assert_allclose(res.zetadot[1:], res.zetadot[:-1] + dt * res.zetaddot[1:], atol=1e-10)
    np.testing.assert_allclose(res.zeta[1:], res.zeta[:-1] + dt * res.zetadot[:-1] + 0.5 * dt**2 * res.zetaddot[1:],
                               atol=1e-10)
    # a plan in env actions: one per control step, and the acceleration changes only at step boundaries
    assert res.native is None and res.actions.shape == (150, 3) and res.actions.dtype == np.float32
    acc = res.zetaddot[1:].reshape(150, 10, 3)
    assert np.abs(acc - acc[:, :1]).max() < 1e-9


@pytest.mark.parametrize("task_id", TASKS)
def test_at_least_as_rigid_as_ddp_effort(planned, task_id):
    robot, task, res = planned("optimal", task_id)
    _, _, de = planned("ddp-effort", task_id)
    k = score_motion(robot, task, res.t, res.zeta, res.zetadot, res.zetaddot, disturbance=False).min_rigidity
    k_de = score_motion(robot, task, de.t, de.zeta, de.zetadot, de.zetaddot, disturbance=False).min_rigidity
    assert k >= k_de
    assert res.diagnostics["min_rigidity_1ms"] == pytest.approx(k, abs=1e-12)


@pytest.mark.parametrize("task_id", TASKS)
def test_never_above_the_path_bound(planned, task_id):
    robot, task, res = planned("optimal", task_id)
    b = path_bound(robot, task, n_samples=60)
    k = robot.rigidity(task.pose(res.t)[0], res.zeta)
    # any pose of the path is visited: the plan's kappa there is at most the pose's best (+ search error)
    assert np.min(k) <= b["bound"] + b["search_error"] + 1e-9
    # and at every sampled pose, the plan (interpolated in s) is below that pose's best
    s_plan = np.clip(pkm_env.tasks.quintic(res.t / task.duration)[0], 0, 1)
    k_at = np.interp(b["s"], s_plan, k)
    assert np.all(k_at <= b["best"] + b["search_error"] + 2e-3)


def test_bound_beats_the_grid_and_covers_ddp_effort(planned):
    robot, task, de = planned("ddp-effort", "rotate-singular")
    b = path_bound(robot, task, n_samples=40)
    k_de = score_motion(robot, task, de.t, de.zeta, de.zetadot, de.zetaddot, disturbance=False).min_rigidity
    assert b["bound"] >= task.branch_bound - 1e-12       # the local search only improves the 13^3 grid
    assert b["bound"] >= k_de
    assert np.all(b["best"] >= b["grid_best"] - 1e-12)
    # each maximum is on the branch, inside the stroke, and its kappa_inv is what the model computes
    assert np.all(np.abs(b["zeta"]) <= robot.params.zeta_max)
    np.testing.assert_allclose(robot.rigidity(b["X"], b["zeta"]), b["best"], rtol=1e-9)
    assert np.all(np.sign(robot.det_A_hat(b["X"], b["zeta"])) == task.branch_sign)


def test_dp_start_moves_within_the_speed_limit_and_reports_its_minimum(robot):
    task = pkm_env.make_task("line-singular")
    times = np.linspace(0.0, task.duration, 9)
    z, kmin = dp_start(robot, task, times, grid_points=13)
    spacing = 2 * robot.params.zeta_max / 12
    steps = np.abs(np.diff(z[1:], axis=0))
    radius = max(1, int(np.floor(robot.params.zeta_speed_limit * (times[1] - times[0]) / spacing)))
    assert np.all(steps <= radius * spacing + 1e-12)
    k = robot.rigidity(task.pose(times)[0][1:], z[1:])
    assert np.min(k) >= kmin - 0.02 - 1e-12              # pass 2 keeps the motions within `slack` of it


def test_psd_coefficients_characterise_semidefinite_matrices(rng):
    import casadi as ca

    S = ca.SX.sym("S", 3, 3)
    f = ca.Function("f", [S], [psd_coefficients(S)])
    for _ in range(200):
        Q = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        e = rng.uniform(-1, 1, 3)
        M = Q @ np.diag(e) @ Q.T
        c = np.asarray(f(M)).ravel()
        assert bool(np.all(c >= -1e-12)) == bool(np.all(e >= 0))


def _rows_numpy(robot, X, z):
    A, _ = robot.velocity_matrices(X, z)
    return A * np.array([1.0, 1.0, 1.0 / robot.params.h]) / robot.params.l3


def test_casadi_kinematics_and_epigraph_against_numpy(robot, rng):
    """Rows of A_hat / l3 (algebraic CasADi form vs the model's angles), and the epigraph at kappa_inv^2."""
    kin = kinematics_function(robot.params)
    pc = point_constraints(robot.params)
    task = pkm_env.make_task("rotate-singular")
    done = 0
    while done < 10:
        X = task.X_start + rng.uniform(0, 0.2) * (task.X_end - task.X_start) + np.r_[rng.uniform(-0.01, 0.01, 2), 0]
        z = task.start_zeta + rng.uniform(-0.02, 0.02, 3)
        if not robot.is_reachable(X, z):
            continue
        done += 1
        rows, d2 = (np.asarray(a) for a in kin(z, X))
        np.testing.assert_allclose(rows, _rows_numpy(robot, X, z), atol=1e-12)
        M = rows.T @ rows
        e = np.linalg.eigvalsh(M)
        kappa = robot.rigidity(X, z)
        # (lam, tau) = (e_max, kappa^2) is on the boundary; a larger tau is infeasible
        g = np.asarray(pc(z, e[-1], kappa**2, X, np.sign(robot.det_A_hat(X, z)))).ravel()
        assert np.all(g[:6] >= -1e-9) and g[9] > 0
        g2 = np.asarray(pc(z, e[-1], 1.01 * kappa**2, X, 1.0)).ravel()
        assert np.any(g2[:6] < 0)


def test_constraint_gradients_against_finite_differences(robot, rng):
    """AD Jacobians of the point constraints in zeta vs central differences of the numpy model."""
    import casadi as ca

    pc = point_constraints(robot.params)
    z, X = ca.SX.sym("z", 3), ca.SX.sym("X", 3)
    lam, tau = 3.1, 0.5
    jac = ca.Function("j", [z, X], [ca.jacobian(pc(z, lam, tau, X, 1.0), z)])
    task = pkm_env.make_task("line-singular")

    def numpy_constraints(X0, z0):
        rows = _rows_numpy(robot, X0, z0)
        M = rows.T @ rows
        out = []
        for B in (lam * np.eye(3) - M, M - tau * lam * np.eye(3)):
            out += [np.trace(B), sum(np.linalg.det(B[np.ix_(i, i)]) for i in ([0, 1], [0, 2], [1, 2])),
                    np.linalg.det(B)]
        return np.r_[out, np.zeros(3), np.linalg.det(rows)]          # (the spans d^2 are not compared)

    done = 0
    while done < 4:
        X0 = task.X_start + rng.uniform(0, 0.2) * (task.X_end - task.X_start)
        z0 = task.start_zeta + rng.uniform(-0.02, 0.02, 3)
        h = 1e-6
        if not (robot.is_reachable(X0, z0 + 2 * h) and robot.is_reachable(X0, z0 - 2 * h)
                and np.all(np.abs(z0) < robot.params.zeta_max - 2 * h)):
            continue
        done += 1
        fd = np.stack([(numpy_constraints(X0, z0 + h * e) - numpy_constraints(X0, z0 - h * e)) / (2 * h)
                       for e in np.eye(3)], axis=1)
        ad = np.asarray(jac(z0, X0))
        np.testing.assert_allclose(ad[:6], fd[:6], rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(ad[9], fd[9], rtol=1e-5, atol=1e-6)


def test_effort_model_jacobian_against_central_differences(robot, rng):
    """The linear effort model: Jacobian (forward differences, exact in u) vs central differences."""
    task = pkm_env.make_task("line-singular")
    tt = rng.uniform(0.0, 0.2, 5)
    poses = np.concatenate(task.pose(tt), axis=1)
    ze = np.clip(task.start_zeta + rng.uniform(0.0, 0.02, (5, 3)), -0.29, 0.29)
    zde, ue = rng.normal(0, 0.1, (5, 3)), rng.normal(0, 1.0, (5, 3))
    r0, J, base = effort_model(robot, poses, ze, zde, ue)
    lim = robot.params.effort_limit_array
    for i in range(9):
        h = 1e-5
        d = np.zeros(9)
        d[i] = h
        fp, fm = base + d, base - d
        rp = robot.inverse_dynamics(poses[:, :3], poses[:, 3:6], poses[:, 6:], fp[:, :3], fp[:, 3:6], fp[:, 6:]) / lim
        rm = robot.inverse_dynamics(poses[:, :3], poses[:, 3:6], poses[:, 6:], fm[:, :3], fm[:, 3:6], fm[:, 6:]) / lim
        np.testing.assert_allclose(J[:, :, i], (rp - rm) / (2 * h), rtol=2e-4, atol=1e-4)
    # the CasADi linear constraint evaluates the same model
    f = effort_constraints(robot.params, "linear")
    k = 2
    out = np.asarray(f(ze[k] + 1e-3, zde[k], ue[k], base[k], r0[k], J[k].T.ravel())).ravel()
    np.testing.assert_allclose(out, r0[k] + J[k] @ np.r_[np.full(3, 1e-3), np.zeros(6)], atol=1e-12)


def test_step_grid_and_node_motion_round_trip():
    counts, dt, tp = step_grid(1500, 40, 1e-3)
    assert counts.sum() == 1500 and counts.max() - counts.min() <= 1 and tp[-1] == pytest.approx(1.5)
    c10, h10, tp10 = step_grid(200, 30, 0.01, t0=0.4)        # whole env steps from a mid-episode start
    assert c10.sum() == 200 and np.all(np.isin(c10, (6, 7))) and tp10[0] == 0.4 and tp10[-1] == pytest.approx(2.4)
    np.testing.assert_allclose(h10, 0.01 * c10)
    t = np.linspace(0, 1.5, 1501)
    zeta = np.stack([np.sin(t), t**2, np.cos(t)], 1)
    xs, us = node_motion(t, zeta, np.stack([np.cos(t), 2 * t, -np.sin(t)], 1), tp[0::2])
    np.testing.assert_allclose(xs[:, :3], zeta[np.r_[0, np.cumsum(counts)]], atol=1e-12)
    assert us.shape == (40, 3)


def test_unknown_option_and_bad_values_raise(robot):
    import planners
    from pkm_env.errors import InvalidInputError

    task = pkm_env.make_task("rotate-singular")
    with pytest.raises(InvalidInputError, match="valid"):
        planners.plan("optimal", robot, task, bogus=1)
    with pytest.raises(InvalidInputError, match="rho_effort"):
        planners.plan("optimal", robot, task, rho_effort=-1.0)


def test_repairs_never_ask_for_a_negative_fraction_of_a_limit():
    """Held-out task 10097 once crashed IPOPT: a repair after a 1 ms peak effort of ~500 x the limit asked
    for rho_effort = 0.995 / 500 - 0.002 < 0, so the NLP's bounds had lb > ub. The repair now stops at the
    floor, and the NLP refuses a fraction outside (0, 1] by name."""
    from planners.optimal import REPAIR_FLOOR, repaired_fraction
    from planners.optimal_nlp import MaxMinNLP

    assert repaired_fraction(0.995, 1.2, 2e-3) == pytest.approx(0.995 / 1.2 - 2e-3)
    assert repaired_fraction(0.995, 0.9, 2e-3) == pytest.approx(0.993)          # below the limit: the margin only
    assert repaired_fraction(0.995, 500.0, 2e-3) == REPAIR_FLOOR
    assert repaired_fraction(0.5, np.inf, 2e-3) == REPAIR_FLOOR
    nlp = MaxMinNLP(pkm_env.Robot().params, 3, effort_model="linear")
    kw = dict(rho_effort=0.9, rho_speed=0.9, rho_stroke=0.9, margin=1e-3, terminal_rest=False)
    lbx, ubx, lbg, ubg = nlp.bounds(np.zeros(6), **kw)
    assert np.all(lbg <= ubg) and np.all(lbx <= ubx)
    for name in ("rho_effort", "rho_speed", "rho_stroke"):
        with pytest.raises(ValueError, match=name):
            nlp.bounds(np.zeros(6), **{**kw, name: -0.0019})


@pytest.mark.parametrize("model", ["linear", "exact"])
def test_nlp_assembly_matches_the_numpy_model(robot, model):
    """The NLP's constraint vector at a consistent motion: dynamics defects 0, efforts = the numpy ratios at
    the effort points (exact model, or the linear one at its own linearisation point), kappa epigraph >= 0."""
    import casadi as ca

    from planners._common import zoh_rollout
    from planners.optimal_nlp import MaxMinNLP
    from planners.optimal_sqp import lam_tau, point_states, true_ratios

    task = pkm_env.make_task("rotate-singular")
    N = 3
    counts, dt, tp = step_grid(1500, N, 1e-3)
    poses = np.concatenate(task.pose(tp), axis=1)
    us = np.array([[0.3, 0.2, 0.1], [-0.1, 0.0, 0.2], [0.05, -0.2, 0.0]])
    xs = [np.r_[task.start_zeta, np.zeros(3)]]
    for k in range(N):
        z, zd = zoh_rollout(xs[-1][:3], xs[-1][3:], us[k:k + 1], dt[k])
        xs.append(np.r_[z[-1], zd[-1]])
    xs = np.array(xs)
    zp, ze, zde, ue = point_states(xs, us, dt)
    lam, tau = lam_tau(robot, poses[:, :3], zp)
    nlp = MaxMinNLP(robot.params, N, effort_model=model)
    pe = poses[nlp.effort_pose_index]
    parts = [dt, poses.ravel(), [float(task.branch_sign)]]
    if model == "linear":
        r0, J, ref = effort_model(robot, pe, ze, zde, ue)
        parts += [ref.ravel(), r0.ravel(), np.transpose(J, (0, 2, 1)).ravel()]
    g = ca.Function("g", [nlp._nlp["x"], nlp._nlp["p"]], [nlp._nlp["g"]])
    out = np.asarray(g(nlp.pack(xs, us, lam, tau), np.concatenate(parts))).ravel()
    np.testing.assert_allclose(out[nlp._slices["dyn"]], 0.0, atol=1e-12)
    eff = out[nlp._slices["effort"]].reshape(-1, 6)
    np.testing.assert_allclose(eff, true_ratios(robot, pe, ze, zde, ue), rtol=1e-7, atol=1e-9)
    pt = out[nlp._slices["point"]].reshape(-1, 10)
    assert np.all(pt[:, :6] >= 0) and np.all(pt[:, 9] > 0)
    np.testing.assert_allclose(out[nlp._slices["mid_stroke"]].reshape(-1, 3), zp[1::2], atol=1e-14)


def test_reference_from_optimal_is_not_worse(planned):
    from planners.ipopt_reference import maxmin_reference

    robot, task, res = planned("optimal", "rotate-singular")
    ref = maxmin_reference(robot, task, n_intervals=40, starts=("optimal",), time_limit_s=600.0)
    k = res.diagnostics["min_rigidity_1ms"]
    assert ref["feasible"] and ref["best"] == "optimal" and ref["min_rigidity"] >= k - 1e-3
    assert ref["time_limit_s"] == 600.0 and ref["runs"][0]["timed_out"] is False
    # the best plan passed the independent 1 ms check (energy-based efforts), which agrees with score_motion
    assert ref["check"]["peak_effort_ratio"] <= 1.0 + 1e-6 and ref["runs"][0]["independent_check"]["passed"]
    s = score_motion(robot, task, ref["plan"]["t"], ref["plan"]["zeta"], ref["plan"]["zetadot"],
                     ref["plan"]["zetaddot"], disturbance=False)
    assert s.feasible and s.min_rigidity == pytest.approx(ref["min_rigidity"], abs=1e-12)
    assert ref["check"]["peak_effort_ratio"] == pytest.approx(s.peak_effort_ratio, rel=1e-8)


def test_reach_projection_against_a_scan(robot, rng):
    """:func:`project_reachable`: the nearest zeta (chain by chain) where the chain closes with the margin."""
    from planners.optimal_sqp import project_reachable

    X = np.c_[rng.uniform(-0.15, 0.15, (60, 2)), rng.uniform(-1.0, 1.0, 60)]
    Z = rng.uniform(-0.3, 0.3, (60, 3))
    P = project_reachable(robot.params, X, Z, 1e-3)
    grid = np.linspace(-0.3, 0.3, 3001)
    for j in range(60):
        for i in range(3):
            zz = np.tile(P[j], (grid.size, 1))
            zz[:, i] = grid
            ok = grid[robot.reachability_margin(np.tile(X[j], (grid.size, 1)), zz)[:, i] >= 1e-3 - 1e-12]
            if ok.size:
                assert abs(P[j, i] - ok[np.argmin(np.abs(ok - Z[j, i]))]) <= 2e-4
                assert robot.reachability_margin(X[j], P[j])[i] >= 1e-3 - 1e-12
    kept = np.all(robot.reachability_margin(X, Z) >= 1e-3, axis=-1)
    np.testing.assert_array_equal(P[kept], Z[kept])             # already reachable: unchanged


def test_a_warm_start_with_its_own_iterations_costs_the_default_starts_nothing(robot):
    """``warm_iter``: the warm start spends its iterations outside ``max_total_iter``, so the starts after it
    make the very attempts of a call without it (same evidence, same actions, to the bit); shared (None),
    its iterations come off theirs."""
    import planners
    from pkm_env.execution import Motion

    task = pkm_env.make_task("random", seed=20003)
    default = planners.plan("optimal", robot, task)
    n = 151
    t = np.linspace(0.0, task.duration, n)
    hold = Motion(t, np.repeat(task.start_zeta[None], n, 0), np.zeros((n, 3)), np.zeros((n, 3)))
    warm = planners.plan("optimal", robot, task, warm=hold, warm_iter=1)
    tried = warm.diagnostics["starts_tried"]
    assert tried[0]["start"] == "warm" and tried[0]["iterations"] == 1 and not tried[0]["solved"]
    assert tried[1:] == default.diagnostics["starts_tried"]
    assert warm.nit == default.nit + 1 and warm.diagnostics["used"] == default.diagnostics["used"]
    np.testing.assert_array_equal(warm.actions, default.actions)
    assert warm.settings["warm_iter"] == 1 and default.settings["warm_iter"] is None
    # shared, in a budget the default starts need whole: the warm start's iterations cut theirs short
    shared = planners.plan("optimal", robot, task, warm=hold, max_total_iter=default.nit)
    after = shared.diagnostics["starts_tried"]
    assert after[0]["start"] == "warm" and after[0]["iterations"] >= 1 and shared.nit <= default.nit
    assert sum(e["iterations"] for e in after[1:]) <= default.nit - after[0]["iterations"] and after[1:] != tried[1:]
    for bad in (0, 2.5, True):
        with pytest.raises(ValueError, match="warm_iter"):
            planners.plan("optimal", robot, task, warm=hold, warm_iter=bad)
    with pytest.raises(ValueError, match="without warm"):
        planners.plan("optimal", robot, task, warm_iter=10)


def test_accept_fraction_lets_the_next_starts_try_below_the_path_bound(robot):
    """``accept_fraction``: a certified plan far below the task's path-wise bound no longer ends the search, from
    rest or from a mid-path state; its first attempt is the default call's, and the plan is the most rigid
    certified attempt, so never less rigid; 0 (default) keeps the first certified plan."""
    import planners
    from pkm_env.execution import State

    task = pkm_env.make_task("random", seed=20756)        # the DP start certifies at 0.645, the bound is higher
    default = planners.plan("optimal", robot, task)
    first = default.diagnostics["starts_tried"]
    assert len(first) == 1 and first[0]["certified"] and first[0]["min_rigidity"] < 0.97 * task.branch_bound
    assert default.settings["accept_fraction"] == 0.0
    wider = planners.plan("optimal", robot, task, accept_fraction=0.97)
    tried = wider.diagnostics["starts_tried"]
    assert tried[0] == first[0] and len(tried) > 1
    best = max(e["min_rigidity"] for e in tried if e.get("certified"))
    got = score_motion(robot, task, wider.t, wider.zeta, wider.zetadot, wider.zetaddot, disturbance=False)
    assert wider.success and got.min_rigidity == pytest.approx(best, abs=1e-9)
    assert got.min_rigidity > default.diagnostics["min_rigidity_1ms"] + 1e-3
    # from a mid-path state (on the default plan, 0.5 s in): every start tries when none can reach 10x the bound
    i = int(np.argmin(np.abs(default.t - 0.5)))
    assert default.t[i] == pytest.approx(0.5, abs=1e-12)
    state = State(0.5, default.zeta[i].copy(), default.zetadot[i].copy())
    mid = planners.plan("optimal", robot, task, start=state)
    every = planners.plan("optimal", robot, task, start=state, accept_fraction=10.0)
    assert len(mid.diagnostics["attempts"]) < len(every.diagnostics["attempts"])
    assert every.diagnostics["starts_tried"][0] == mid.diagnostics["starts_tried"][0]
    for bad in (-0.1, float("nan"), float("inf"), True, "0.9"):
        with pytest.raises(ValueError, match="accept_fraction"):
            planners.plan("optimal", robot, task, accept_fraction=bad)
