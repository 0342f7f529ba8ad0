"""Validation of the DDP against an independent solver: the same discretised problem in CasADi + IPOPT.

Needs the extra ``bench`` (``pip install "pkm-env[bench]"``, i.e. casadi). Two independent pieces:

* :func:`casadi_inverse_dynamics`: the efforts written again, from the kinetic energy of the bodies
  (not from eq. 18): with the 6 independent coordinates ``p = (zeta, X)``, every body's velocity is
  ``d pos(p) / dp pdot`` (chain angles from eq. (4)), ``Q = d/dt dT/dpdot - dT/dp`` by automatic
  differentiation, and the efforts solve ``(dTheta/dp)^T tau = Q - [0, wrench]`` (virtual work).
* :func:`solve_ipopt`: the cost of :class:`planners.ddp.StageModel` (tracking, accelerations, terminal
  and, optionally, the dead-zone-squared effort/speed/stroke penalties) on the same nodes, by direct
  multiple shooting; or, with ``hard_limits=True``, the limits as hard constraints instead of penalties.
* :func:`maxmin_reference`: the reference of the ``optimal`` planner: its max-min rigidity problem on a
  fine grid, from several starts (a wall-time limit per start), certified at 1 ms, and its plan checked
  again at 1 ms by :func:`independent_check` (the energy-based efforts and the algebraic kinematics).
"""

from __future__ import annotations

import functools
import time

import numpy as np

import planners

from .casadi_dynamics import casadi_inverse_dynamics, require_casadi
from .ddp import rollout
from .optimal import plan_optimal
from .optimal_nlp import build, kinematics_function

__all__ = ["casadi_inverse_dynamics", "solve_ipopt", "IpoptResult", "maxmin_reference", "independent_check"]


class IpoptResult(dict):
    """Outcome of :func:`solve_ipopt` as a plain dict.

    Keys: ``us`` (N, 3), ``xs`` (N + 1, 6), ``cost``, ``setup_time_s``, ``solve_time_s``, ``iterations``,
    ``status``.
    """


def solve_ipopt(model, x0, *, us0=None, hard_limits: bool = False, tol: float = 1e-10, print_level: int = 0,
                max_iter: int = 500) -> IpoptResult:
    """Solve the discretised problem of ``model`` (a :class:`planners.ddp.StageModel`) with IPOPT.

    Parameters
    ----------
    model : StageModel
        Its nodes, weights and penalties define the problem (``robot``/``task`` needed for efforts).
    x0 : (6,) array_like
        Fixed initial state.
    us0 : (N, 3) array_like, optional
        Initial guess of the controls (states rolled out from it); default zeros (cold start).
    hard_limits : bool
        False: the same penalised cost as the DDP. True: no penalties, but ``|tau / limit| <= rho``,
        ``|zetadot| <= rho v_max`` and ``|zeta| <= rho zeta_max`` as constraints at every node.

    """
    ca = require_casadi()
    t_setup = time.perf_counter()
    N = model.N
    dt = model.dt
    xs_sym = ca.MX.sym("x", 6, N + 1)
    us_sym = ca.MX.sym("u", 3, N)
    ref = model.reference
    J = 0
    g, lbg, ubg = [xs_sym[:, 0] - x0], [0.0] * 6, [0.0] * 6
    for k in range(N):
        xk, uk = xs_sym[:, k], us_sym[:, k]
        nxt = ca.vertcat(xk[:3] + dt[k] * xk[3:] + 0.5 * dt[k] ** 2 * uk, xk[3:] + dt[k] * uk)
        g.append(xs_sym[:, k + 1] - nxt)
        lbg += [0.0] * 6
        ubg += [0.0] * 6
        e = xk[:3] - ref[k]
        J += dt[k] * (model.w_track * ca.sumsqr(e) + model.w_acc * ca.sumsqr(uk))
    eN = xs_sym[:3, N] - ref[N]
    J += model.w_terminal * ca.sumsqr(eN) + model.w_terminal_speed * ca.sumsqr(xs_sym[3:, N])
    use_effort = model.w_effort > 0 or hard_limits
    if use_effort:
        f = casadi_inverse_dynamics(model.robot.params).map(N)
        Xn, Xdn, Xddn = model.task.pose(model.t[:-1])
        tau = f(xs_sym[:3, :N], xs_sym[3:, :N], us_sym, Xn.T, Xdn.T, Xddn.T)       # (6, N)
        r = tau / model.effort_limits[:, None]
    zr = xs_sym[:3, :N] / model.zeta_max if use_effort or model.w_stroke > 0 else None
    vr = xs_sym[3:, :N] / model.speed_limits[:, None] if use_effort or model.w_speed > 0 else None
    rho = model.rho
    dtr = ca.DM(dt).T
    rho_dm = ca.DM(rho)
    if not hard_limits:
        def pen(ratio):
            return ca.sum2(dtr * ca.sum1(ca.fmax(ca.fabs(ratio) - rho_dm, 0) ** 2))
        if model.w_effort > 0:
            J += model.w_effort * pen(r)
        if model.w_speed > 0:
            J += model.w_speed * pen(vr)
        if model.w_stroke > 0:
            J += model.w_stroke * pen(zr)
    else:
        for ratio in (r, vr, zr):
            flat = ca.reshape(ratio, -1, 1)
            g.append(flat)
            lbg += [-rho] * flat.shape[0]
            ubg += [rho] * flat.shape[0]
    w = ca.vertcat(ca.reshape(xs_sym, -1, 1), ca.reshape(us_sym, -1, 1))
    nlp = {"x": w, "f": J, "g": ca.vertcat(*g)}
    opts = {"ipopt.tol": tol, "ipopt.print_level": print_level, "print_time": False, "ipopt.max_iter": max_iter,
            "ipopt.acceptable_tol": tol}
    solver = ca.nlpsol("ipopt_reference", "ipopt", nlp, opts)
    us0 = np.zeros((N, 3)) if us0 is None else np.asarray(us0, dtype=float)
    xs0 = rollout(model, np.asarray(x0, float), us0)
    w0 = np.concatenate([xs0.T.reshape(-1, order="F"), us0.T.reshape(-1, order="F")])
    setup = time.perf_counter() - t_setup
    t_solve = time.perf_counter()
    sol = solver(x0=w0, lbg=lbg, ubg=ubg)
    solve_time = time.perf_counter() - t_solve
    wopt = np.asarray(sol["x"]).ravel()
    xs = wopt[: 6 * (N + 1)].reshape(N + 1, 6)
    us = wopt[6 * (N + 1):].reshape(N, 3)
    stats = solver.stats()
    out = IpoptResult(xs=xs, us=us, cost=float(sol["f"]), setup_time_s=setup, solve_time_s=solve_time,
                      iterations=int(stats.get("iter_count", -1)), status=str(stats.get("return_status")))
    return out


@functools.lru_cache(maxsize=4)
def _check_functions(params):
    return casadi_inverse_dynamics(params), kinematics_function(params)


def independent_check(robot, task, t, zeta, zetadot, zetaddot) -> dict:
    """A 1 ms motion checked by the pieces written a second time, not by the planners' models.

    t : (T,) [s]; zeta, zetadot, zetaddot : (T, 3) [m, m/s, m/s^2]. The efforts at every sample from
    :func:`casadi_inverse_dynamics` (kinetic energy and virtual work, not eq. 18 nor the linear model the
    NLPs use), and kappa_inv = sqrt(e_min / e_max) of ``M = A^T A`` with ``A`` the rows of ``A_hat / l3``
    of the algebraic :func:`planners.optimal_nlp.kinematics_function` (not the angle-based model). Returns
    ``peak_effort_ratio`` (max over samples and efforts of ``|tau| / limit``), ``min_rigidity`` and
    ``n_samples``; a sample where a chain cannot close gives NaN (so the maxima are NaN too).
    """
    f_tau, f_kin = _check_functions(robot.params)
    X, Xd, Xdd = task.pose(np.asarray(t, float))
    T = len(t)
    tau = np.asarray(f_tau.map(T)(np.asarray(zeta).T, np.asarray(zetadot).T, np.asarray(zetaddot).T, X.T, Xd.T,
                                  Xdd.T)).T                                         # (T, 6)
    ratio = np.abs(tau) / robot.params.effort_limit_array
    rows = np.asarray(f_kin.map(T)(np.asarray(zeta).T, X.T)[0]).reshape(3, T, 3)   # [i, t, j] = row i of sample t
    A = np.transpose(rows, (1, 0, 2))                                               # (T, 3, 3): rows of A_hat / l3
    if not np.all(np.isfinite(A)):
        kappa = np.nan
    else:
        e = np.linalg.eigvalsh(np.einsum("kij,kil->kjl", A, A))
        kappa = float(np.min(np.sqrt(np.maximum(e[:, 0], 0.0) / e[:, -1])))
    return dict(peak_effort_ratio=float(np.max(ratio)) if np.all(np.isfinite(ratio)) else float("nan"),
                min_rigidity=kappa, n_samples=int(T))


def maxmin_reference(robot, task, *, n_intervals: int = 120, starts=("optimal", "ddp-effort", "dp", "hold"),
                     linear_tol: float = 1e-4, tol: float = 1e-8, max_iter: int = 1000, max_outer: int = 15,
                     time_limit_s: float | None = 120.0) -> dict:
    """The reference of the ``optimal`` planner: its max-min problem on a fine grid, from several starts.

    The same NLP (:class:`planners.optimal_nlp.MaxMinNLP`, IPOPT) with ``n_intervals`` intervals (120: 12.5 ms
    on the benchmark tasks, four times finer than ``optimal``), the limits at their full values (no
    fractions below 1 except where the 1 ms repair lowers them), the efforts re-linearised until their
    model matches the true ratios at every check point to ``linear_tol`` (so the solution satisfies the
    exact constraints there: an SQP on the efforts), a tighter IPOPT tolerance, and several starts: the
    motions of the ``optimal`` and ``ddp-effort`` planners resampled at the nodes, the grid dynamic programme
    and the motion holding ``start_zeta``. Every solution is certified at 1 ms by
    :func:`pkm_env.scores.score_motion` (inside :func:`planners.optimal.plan_optimal`).

    Not independent of ``optimal``: the NLP, its linearised effort model and the start of the same name
    are shared. What is independent is the final check: the best plan is checked again at every 1 ms
    sample by :func:`independent_check` (the energy-based CasADi efforts, the algebraic kinematics),
    recorded in ``check``; a plan it finds over a limit by more than 1e-6 is not counted as feasible.

    time_limit_s : float or None
        [s] CPU-time budget of each start's solve (``plan_optimal(time_limit_s=..., time_limit_clock="cpu")``:
        CPU, so that a loaded machine does not weaken the reference; the start planner's own time apart);
        ``runs[i]["timed_out"]`` records where it ran out (the last iterate is still certified and may
        count). None: no limit.

    Returns a dict: ``best`` (the start with the largest certified min kappa_inv, or None), ``min_rigidity``,
    ``feasible``, ``plan`` (``t, zeta, zetadot, zetaddot`` of the best), ``check`` (:func:`independent_check`
    of the best, or None), ``runs`` (one per start: success, min kappa_inv, iterations, wall time, timed out),
    ``setup_time_s`` (the solver's build, once per process), ``solve_time_s`` (all starts) and the settings
    (``n_intervals``, ``time_limit_s``, ``starts``).
    """
    t = task.sample_times(1e-3)
    N = min(int(n_intervals), t.size - 1)
    t0 = time.perf_counter()
    build(robot.params, N, "linear", "ipopt", 1e-4, float(tol), int(max_iter), (), True, elastic=True)
    setup = time.perf_counter() - t0
    # a grid of whole milliseconds (dt = 1 ms: finer than the env's 10 ms steps), the limits at their full values
    opts = dict(dt=1e-3, n_intervals=N, rho_effort=1.0, rho_speed=1.0, rho_stroke=1.0, linear_tol=linear_tol,
                tol=tol, max_iter=max_iter, max_outer=max_outer, solver_options=(), time_limit_s=time_limit_s,
                time_limit_clock="cpu", max_total_iter=10**6)
    runs, cands, total = [], [], 0.0
    for name in starts:
        t1 = time.perf_counter()
        if name in ("dp", "hold"):
            start_s = 0.0
            out = plan_optimal(robot, task, guesses=(name,), **opts)
        else:
            res = planners.plan(name, robot, task)
            start_s = time.perf_counter() - t1
            out = plan_optimal(robot, task, warm=res, guesses=(), **opts)
        wall = time.perf_counter() - t1
        total += wall
        d = out["diagnostics"]
        runs.append(dict(start=name, feasible=bool(out["success"]), min_rigidity=d["min_rigidity_1ms"],
                         iterations=int(out["nit"]), wall_time_s=wall, start_planner_s=start_s,
                         timed_out=bool(d["timed_out"]), statuses=[e["status"] for e in d["log"]]))
        if out["success"]:
            cands.append((d["min_rigidity_1ms"], name, {k: out[k] for k in ("t", "zeta", "zetadot", "zetaddot")}))
    best = check = None
    for k, name, pl in sorted(cands, key=lambda c: -c[0]):      # the most rigid one the independent check passes
        c = independent_check(robot, task, pl["t"], pl["zeta"], pl["zetadot"], pl["zetaddot"])
        ok = np.isfinite(c["peak_effort_ratio"]) and c["peak_effort_ratio"] <= 1.0 + 1e-6
        for r in runs:
            if r["start"] == name:
                r["independent_check"] = dict(c, passed=bool(ok))
        if ok:
            best, check = (k, name, pl), c
            break
    return dict(best=None if best is None else best[1], min_rigidity=None if best is None else best[0],
                feasible=best is not None, plan=None if best is None else best[2], check=check, runs=runs,
                setup_time_s=setup, solve_time_s=total, n_intervals=N, time_limit_s=time_limit_s,
                starts=list(starts))
