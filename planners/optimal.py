"""``optimal``: the most rigid motion under hard limits (max-min kappa_inv), certified at 1 ms.

Problem: maximise ``min_t kappa_inv(X(t), zeta(t))`` over the motions of zeta from rest at
``task.start_zeta`` (the branch of SPEC section 5), subject to the six effort limits, the zeta speed limit,
the stroke, a reach margin and no sign change of ``det(A_hat)``, all as hard constraints.

Method (:mod:`planners.optimal_nlp` holds the NLP):

1. A coarse grid: ``N`` intervals of whole milliseconds (``n_intervals``, 30), the acceleration held
   over each, so the plan is exact at 1 ms. The rigidity epigraph and the reach / branch constraints at the
   nodes and midpoints, the efforts at both ends and the middle of every interval.
2. Sequential linearisation of the efforts (an SQP on the hardest part of the model): the efforts' ratios
   to the limits at the check points are replaced by their first-order model around the current motion
   (numpy inverse dynamics of :class:`pkm_env.Robot`; Jacobians by forward differences in zeta and zetadot,
   exact in the acceleration, in which the efforts are affine), the NLP (exact kinematics, smooth epigraph)
   is solved by IPOPT, and the model is rebuilt at the new motion until the true ratios at the check points
   agree with the model (``linear_tol``). The CasADi solver is built once per robot and grid size and cached
   for the process.
3. Certification: :func:`pkm_env.scores.score_motion` at 1 ms. If a limit fails between the check points,
   repair: the fraction of that limit used by the NLP is lowered by the excess (plus ``repair_margin``, and
   never below :data:`REPAIR_FLOOR`: a motion far over a limit, e.g. through a singularity, would otherwise
   ask for a negative fraction, an ill-posed NLP) and the problem re-solved from the last motion, at most
   ``max_repair`` times. If no certified plan results,
   ``success`` is False and the last motion is returned.

Start: the motion holding ``start_zeta`` (no warm start from another planner is needed).
"""

from __future__ import annotations

import time

import numpy as np

from pkm_env.scores import score_motion

from . import _require_positive, plan
from ._common import upsample_zoh
from .casadi_dynamics import require_casadi
from .optimal_bound import dp_start
from .optimal_nlp import build

require_casadi()   # ImportError (with the install hint) at import: the registry reports the planner unavailable

__all__ = ["plan_optimal", "OPTIMAL_DEFAULTS", "interval_grid", "effort_model", "initial_guess", "node_motion"]

OPTIMAL_DEFAULTS = {"n_intervals": 30, "rho_effort": 0.995, "rho_speed": 0.999, "rho_stroke": 1.0, "margin": 1e-3,
                    "terminal_rest": False, "max_outer": 8, "linear_tol": 2e-3, "max_repair": 4,
                    "repair_margin": 2e-3, "w_acc": 1e-4, "tol": 1e-6, "max_iter": 300, "start": "dp",
                    "max_total_iter": 600,
                    # IPOPT may stop at "acceptable" accuracy: the efforts are re-linearised anyway, the last
                    # (warm) solve and the 1 ms check decide
                    "solver_options": (("ipopt.acceptable_tol", 1e-3), ("ipopt.acceptable_iter", 2),
                                       ("ipopt.acceptable_obj_change_tol", 1e-6))}


_SOLVED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
#: the smallest fraction of a limit (effort, speed, stroke) a repair asks of the NLP
REPAIR_FLOOR = 0.05


def repaired_fraction(rho: float, excess: float, repair_margin: float) -> float:
    """The fraction of a limit for the next solve after the 1 ms check found ``excess`` x that limit.

    ``rho / excess - repair_margin`` (an excess below 1 leaves ``rho`` less the margin), not below
    :data:`REPAIR_FLOOR`; a non-finite excess also gives the floor.
    """
    if not np.isfinite(excess):
        return REPAIR_FLOOR
    return max(float(rho) / max(float(excess), 1.0) - float(repair_margin), REPAIR_FLOOR)


def interval_grid(n_samples: int, n_intervals: int, sample_dt: float):
    """Split ``n_samples`` sample intervals of ``sample_dt`` [s] into ``n_intervals`` whole-sample intervals.

    Returns ``counts`` (N,) samples per interval (they differ by at most one), ``dt`` (N,) [s], and ``tp``
    (2 N + 1,) [s], the times of the nodes (even entries) and of the midpoints (odd entries).
    """
    counts = np.array([a.size for a in np.array_split(np.arange(int(n_samples)), int(n_intervals))], dtype=int)
    dt = counts * float(sample_dt)
    tn = np.concatenate([[0.0], np.cumsum(dt)])
    tp = np.empty(2 * counts.size + 1)
    tp[0::2] = tn
    tp[1::2] = tn[:-1] + 0.5 * dt
    return counts, dt, tp


def _point_states(xs, us, dt):
    """Zeta at the rigidity points (2 N + 1, 3) and zeta, zetadot, u at the effort points (3 N, 3) each."""
    h = dt[:, None]
    z, zd = xs[:-1, :3], xs[:-1, 3:]
    zm = z + 0.5 * h * zd + 0.125 * h * h * us
    zdm = zd + 0.5 * h * us
    zp = np.empty((2 * us.shape[0] + 1, 3))
    zp[0::2] = xs[:, :3]
    zp[1::2] = zm
    ze = np.concatenate([z, xs[1:, :3], zm])
    zde = np.concatenate([zd, xs[1:, 3:], zdm])
    return zp, ze, zde, np.concatenate([us, us, us])


def effort_model(robot, poses, ze, zde, ue, *, step: float = 1e-6):
    """Effort ratios ``r0`` (E, 6) and their Jacobian ``J`` (E, 6, 9) w.r.t. ``(zeta, zetadot, u)``.

    poses : (E, 9) ``X, Xdot, Xddot``; ze, zde, ue : (E, 3). Forward differences of ``step`` [m], [m/s] in
    zeta and zetadot; in ``u`` the efforts are affine, so a unit difference is exact. One batched call of
    :meth:`pkm_env.Robot.inverse_dynamics` on ``10 E`` rows.
    """
    E = ze.shape[0]
    lim = robot.params.effort_limit_array
    base = np.concatenate([ze, zde, ue], axis=1)                            # (E, 9)
    d = np.concatenate([np.zeros((1, 9)), step * np.eye(9)[:6], np.eye(9)[6:]])   # (10, 9)
    allx = (base[None] + d[:, None]).reshape(-1, 9)
    P = np.tile(poses, (10, 1))
    # rows where a chain cannot close (or nearly: the difference step) get r = 0, J = 0: the reach
    # constraints of the NLP bring them back, the next linearisation sees them
    ok = np.all(robot.reachability_margin(P[:, 0:3], allx[:, 0:3]) >= 0.0, axis=-1)
    ok = np.tile(np.all(ok.reshape(10, E), axis=0), 10)
    tau = np.zeros((10 * E, 6))
    if np.any(ok):
        tau[ok] = robot.inverse_dynamics(P[ok, 0:3], P[ok, 3:6], P[ok, 6:9], allx[ok, 0:3], allx[ok, 3:6],
                                         allx[ok, 6:9])
    r = (tau / lim).reshape(10, E, 6)
    r0 = r[0]
    J = np.empty((E, 6, 9))
    J[:, :, :6] = np.transpose((r[1:7] - r0) / step, (1, 2, 0))
    J[:, :, 6:] = np.transpose(r[7:10] - r0, (1, 2, 0))
    return r0, J, base


def _true_ratios(robot, poses, ze, zde, ue):
    """Effort ratios (E, 6) of the numpy model at the effort points; ``inf`` where a chain cannot close."""
    out = np.full(ze.shape[:-1] + (6,), np.inf)
    ok = np.all(robot.reachability_margin(poses[:, 0:3], ze) >= 0.0, axis=-1)
    if np.any(ok):
        out[ok] = robot.inverse_dynamics(poses[ok, 0:3], poses[ok, 3:6], poses[ok, 6:9], ze[ok], zde[ok],
                                         ue[ok]) / robot.params.effort_limit_array
    return out


def node_motion(plan_t, zeta, zetadot, tn):
    """States (len(tn), 6) and controls (len(tn) - 1, 3) of a 1 ms motion resampled at the node times ``tn``."""
    z = np.stack([np.interp(tn, plan_t, zeta[:, i]) for i in range(3)], axis=1)
    zd = np.stack([np.interp(tn, plan_t, zetadot[:, i]) for i in range(3)], axis=1)
    return np.concatenate([z, zd], axis=1), np.diff(zd, axis=0) / np.diff(tn)[:, None]


def _lam_tau_safe(robot, Xp, zp):
    """:func:`_lam_tau` where every point is reachable; lam = 1 at unreachable points and tau tiny otherwise."""
    reach = np.all(robot.reachability_margin(Xp, zp) >= 0.0, axis=-1)
    if np.all(reach):
        return _lam_tau(robot, Xp, zp)
    lam = np.ones(len(zp))
    if np.any(reach):
        lam[reach] = _lam_tau(robot, Xp[reach], zp[reach])[0]
    return lam, 1e-6


def _lam_tau(robot, Xp, zp):
    """Feasible epigraph values for a motion: lam slightly above e_max(M) at each point, tau below min kappa^2."""
    p = robot.params
    A, _ = robot.velocity_matrices(Xp, zp)
    A = A * np.array([1.0, 1.0, 1.0 / p.h]) / p.l3
    e = np.linalg.eigvalsh(np.einsum("kij,kil->kjl", A, A))
    lam = 1.02 * e[:, -1]
    tau = 0.95 * float(np.min(e[:, 0] / lam))
    return lam, max(tau, 1e-6)


def _fit_motion(zeta0, z_target, dt, tn, eps):
    """The motion from rest at ``zeta0`` fitting the node positions ``z_target`` (N + 1, 3) [m].

    Least squares plus ``eps |u|^2``; returns states (N + 1, 6) and controls (N, 3) [m/s^2], consistent with
    the dynamics (the NLP then starts without defects): ``z_k = zeta0 + sum_{i<k} h_i (t_k - t_i - h_i / 2) u_i``.
    """
    h, ti = dt, tn[:-1]
    G = np.where(np.arange(tn.size)[:, None] > np.arange(h.size)[None, :],
                 h[None, :] * (tn[:, None] - ti[None, :] - 0.5 * h[None, :]), 0.0)        # (N + 1, N)
    A = G.T @ G + float(eps) * np.eye(h.size)
    us = np.linalg.solve(A, G.T @ (z_target - zeta0))                                     # (N, 3)
    z = zeta0 + G @ us
    zd = np.concatenate([np.zeros((1, 3)), np.cumsum(h[:, None] * us, axis=0)])
    return np.concatenate([z, zd], axis=1), us


def initial_guess(robot, task, counts, dt, tp, *, start: str = "dp", grid_points: int = 21, fit: float = 1e-6):
    """A start for the NLP: states (N + 1, 6), controls (N, 3), lam (P,), tau.

    ``start="hold"``: the motion holding ``task.start_zeta``. ``"dp"``: the grid motion of
    :func:`planners.optimal_bound.dp_start` (samples ``grid_points`` per axis, about one cell of zeta speed
    limit apart), interpolated linearly at the nodes, with rates and accelerations by differences (not a
    consistent motion: the NLP closes the gaps).
    """
    N = counts.size
    tn = tp[0::2]
    if start == "hold":
        xs = np.tile(np.r_[task.start_zeta, np.zeros(3)], (N + 1, 1))
        us = np.zeros((N, 3))
    elif start == "dp":
        p = robot.params
        spacing = 2.0 * p.zeta_max / (grid_points - 1)
        S = int(np.ceil(task.duration * 0.95 * p.zeta_speed_limit / spacing)) + 1
        ts = np.linspace(0.0, task.duration, max(S, 3))
        zs, _ = dp_start(robot, task, ts, grid_points=grid_points)
        z = np.stack([np.interp(tn, ts, zs[:, i]) for i in range(3)], axis=1)
        if fit:
            xs, us = _fit_motion(task.start_zeta, z, dt, tn, fit)
        else:
            zd = np.clip(np.gradient(z, tn, axis=0), -p.zeta_speed_limit, p.zeta_speed_limit)
            zd[0] = 0.0
            xs = np.concatenate([z, zd], axis=1)
            us = np.diff(zd, axis=0) / dt[:, None]
    else:
        raise ValueError(f"start must be 'dp' or 'hold', got {start!r}")
    lam, tau = _lam_tau_safe(robot, task.pose(tp)[0], _point_states(xs, us, dt)[0])
    return xs, us, lam, tau


def _plan_arrays(x0, us, counts, sample_dt):
    return upsample_zoh(x0[:3], x0[3:], np.repeat(us, counts, axis=0), sample_dt, 1)


def plan_optimal(robot, task, *, n_intervals: int = OPTIMAL_DEFAULTS["n_intervals"],
                 rho_effort: float = OPTIMAL_DEFAULTS["rho_effort"], rho_speed: float = OPTIMAL_DEFAULTS["rho_speed"],
                 rho_stroke: float = OPTIMAL_DEFAULTS["rho_stroke"], margin: float = OPTIMAL_DEFAULTS["margin"],
                 terminal_rest: bool = OPTIMAL_DEFAULTS["terminal_rest"],
                 max_outer: int = OPTIMAL_DEFAULTS["max_outer"], linear_tol: float = OPTIMAL_DEFAULTS["linear_tol"],
                 max_repair: int = OPTIMAL_DEFAULTS["max_repair"],
                 repair_margin: float = OPTIMAL_DEFAULTS["repair_margin"], w_acc: float = OPTIMAL_DEFAULTS["w_acc"],
                 tol: float = OPTIMAL_DEFAULTS["tol"], max_iter: int = OPTIMAL_DEFAULTS["max_iter"],
                 start: str = OPTIMAL_DEFAULTS["start"], warm=None, fallback: bool = True,
                 solver_options=OPTIMAL_DEFAULTS["solver_options"], time_limit_s=None,
                 max_total_iter: int = OPTIMAL_DEFAULTS["max_total_iter"],
                 time_limit_clock: str = "wall"):
    """Maximise the minimum kappa_inv along ``task`` under hard limits; see the module docstring.

    Parameters
    ----------
    n_intervals : int
        Intervals of the NLP (whole milliseconds each, lengths differing by at most 1 ms): 30 for every
        duration, so that one solver built per process serves every task (the interval lengths are
        parameters); 50 ms on the 1.5 s benchmark tasks (40 before: the same min kappa_inv to
        about 1e-3, half the time).
    rho_effort, rho_speed, rho_stroke : float
        Fractions of the effort, zeta speed and stroke limits imposed at the check points (the repair lowers
        them where the 1 ms check fails).
    margin : float
        [m] reach margin imposed at the rigidity points.
    terminal_rest : bool
        Also require ``zetadot = 0`` at the end.
    max_outer, linear_tol : int, float
        Re-linearisations of the efforts at most, and the largest gap between the true effort ratios at the
        check points and their linear model accepted as converged.
    max_repair, repair_margin : int, float
        Repairs after a failed 1 ms check at most, and the extra fraction taken off a failing limit.
    w_acc : float
        [s^3/m^2] weight of the acceleration regulariser (picks the smoothest of the max-min motions).
    tol, max_iter : float, int
        IPOPT's tolerance and iteration cap per solve.
    start : str
        ``"dp"`` (the grid dynamic programme, default) or ``"hold"``; see :func:`initial_guess`.
    warm : tuple, optional
        ``(xs (N + 1, 6), us (N, 3))`` to start from instead (e.g. another planner's motion on this grid).
    fallback : bool
        If no certified plan results, or the certified one comes from an iterate IPOPT did not solve, solve
        again from the ``ddp-effort`` motion and return the most rigid feasible of the attempts and the
        ``ddp-effort`` plan itself (``diagnostics["used"]`` says which).
    solver_options : tuple of (str, value)
        Extra IPOPT options (``("ipopt.mu_init", 1e-3)``, ...).
    time_limit_s : float, optional
        [s] wall-time budget of the call: no solve starts after it and a running IPOPT solve is stopped
        there (an iteration callback, built into a separate cached solver); the last iterate is still
        certified at 1 ms, and ``diagnostics["timed_out"]`` records whether the budget ran out. None: no limit.
    max_total_iter : int
        IPOPT iterations of the whole call (all solves, both attempts) after which no solve starts (600;
        checked before each solve, so one solve may run past it by up to ``max_iter``); the last iterate is
        certified as with the time limit, and ``diagnostics["iteration_budget_spent"]`` records it. A
        deterministic cap on the hard tasks' tail (on 30 held-out tasks only seed 10026 reaches it).
    time_limit_clock : str
        ``"wall"`` (default) or ``"cpu"`` (this process's CPU time: a budget that a loaded machine does not
        shrink, used by the IPOPT reference).

    """
    _require_positive(rho_effort=rho_effort, rho_speed=rho_speed, rho_stroke=rho_stroke,
                      margin=margin, linear_tol=linear_tol, repair_margin=repair_margin, w_acc=w_acc, tol=tol)
    if time_limit_s is not None:
        _require_positive(time_limit_s=time_limit_s)
    if time_limit_clock not in ("wall", "cpu"):
        raise ValueError(f"time_limit_clock must be 'wall' or 'cpu', got {time_limit_clock!r}")
    clock = time.perf_counter if time_limit_clock == "wall" else time.process_time
    if int(max_outer) < 1 or int(max_iter) < 1 or int(max_repair) < 0 or int(n_intervals) < 2 \
            or int(max_total_iter) < 1:
        raise ValueError("max_outer, max_iter and max_total_iter must be integers >= 1, max_repair >= 0, "
                         "n_intervals >= 2")
    t0 = time.perf_counter()
    p = robot.params
    t = task.sample_times(1e-3)
    sample_dt = float(t[1] - t[0])
    n = t.size - 1
    N = min(int(n_intervals), n)
    counts, dt, tp = interval_grid(n, N, sample_dt)
    Xp, Xdp, Xddp = task.pose(tp)
    poses = np.concatenate([Xp, Xdp, Xddp], axis=1)                          # (P, 9)
    t_build = time.perf_counter()
    limited = time_limit_s is not None
    nlp = build(p, N, "linear", "ipopt", float(w_acc), float(tol), int(max_iter), tuple(solver_options), limited)
    setup_s = time.perf_counter() - t_build
    deadline = clock() + float(time_limit_s) if limited else None
    timed_out, budget_spent, spent = [False], [False], [0]        # spent: IPOPT iterations of the whole call

    def out_of_time():
        """True once the time limit or the iteration budget ``max_total_iter`` is used up."""
        if limited and clock() > deadline:
            timed_out[0] = True
        if spent[0] >= int(max_total_iter):
            budget_spent[0] = True
        return timed_out[0] or budget_spent[0]
    x0 = np.r_[task.start_zeta, np.zeros(3)]
    pe = poses[nlp.effort_pose_index]

    def attempt(xs, us):
        """Sequential linearisation, certification and repairs from the motion (xs, us)."""
        lam, tau = _lam_tau_safe(robot, Xp, _point_states(xs, us, dt)[0])
        w = nlp.pack(xs, us, lam, tau)
        rho = dict(effort=float(rho_effort), speed=float(rho_speed), stroke=float(rho_stroke), margin=float(margin))
        log, nit, solve_s = [], 0, 0.0
        lam_g = lam_x = None
        for repair in range(int(max_repair) + 1):
            for outer in range(int(max_outer)):
                if out_of_time():
                    log.append(dict(repair=repair, outer=outer, status="time_limit" if timed_out[0] else
                                    "iteration_budget", iterations=0, solve_time_s=0.0))
                    break
                xs, us, _, _ = nlp.unpack(w)
                _, ze, zde, ue = _point_states(xs, us, dt)
                r0, J, ref = effort_model(robot, pe, ze, zde, ue)
                kw = dict(rho_effort=rho["effort"], rho_speed=rho["speed"], rho_stroke=rho["stroke"],
                          margin=rho["margin"], terminal_rest=terminal_rest, linear=(ref, r0, J))
                kw.update(deadline=deadline, clock=clock)
                w_new, info = nlp.solve(w, dt, poses, x0, task.branch_sign, lam_g0=lam_g, lam_x0=lam_x, **kw)
                nit += info["iterations"]
                spent[0] += info["iterations"]
                solve_s += info["solve_time_s"]
                if not info["success"] and lam_g is not None and not out_of_time():   # warm re-solve failed: cold
                    log.append(dict(repair=repair, outer=outer, status=info["status"],
                                    iterations=info["iterations"], solve_time_s=info["solve_time_s"], warm=True))
                    w_new, info = nlp.solve(w, dt, poses, x0, task.branch_sign, **kw)
                    nit += info["iterations"]
                    spent[0] += info["iterations"]
                    solve_s += info["solve_time_s"]
                if not np.all(np.isfinite(w_new)):
                    log.append(dict(repair=repair, outer=outer, status=info["status"], finite=False))
                    break
                xs_n, us_n, _, tau_n = nlp.unpack(w_new)
                _, ze, zde, ue = _point_states(xs_n, us_n, dt)
                r_true = _true_ratios(robot, pe, ze, zde, ue)
                r_lin = r0 + np.einsum("eij,ej->ei", J, np.concatenate([ze, zde, ue], axis=1) - ref)
                gap = float(np.max(np.abs(r_true - r_lin)))
                log.append(dict(repair=repair, outer=outer, status=info["status"], iterations=info["iterations"],
                                solve_time_s=info["solve_time_s"], kappa_nodes=float(np.sqrt(max(tau_n, 0.0))),
                                linear_gap=gap, peak_ratio_points=float(np.max(np.abs(r_true)))))
                if not np.isfinite(gap):
                    break
                # an iterate IPOPT did not certify is still kept: the 1 ms check below is the judge
                w = w_new
                lam_g, lam_x = (info["lam_g"], info["lam_x"]) if info["success"] else (None, None)
                if gap <= linear_tol and info["success"]:
                    break
            xs, us, _, tau_n = nlp.unpack(w)
            zeta, zetadot, zetaddot = _plan_arrays(x0, us, counts, sample_dt)
            scores = score_motion(robot, task, t, zeta, zetadot, zetaddot, disturbance=False)
            log[-1].update(certified=bool(scores.feasible), min_rigidity=float(scores.min_rigidity),
                           peak_effort_ratio=float(scores.peak_effort_ratio))
            if scores.feasible or repair == int(max_repair) or out_of_time():
                break
            # repair: lower the fraction of each failing limit by its excess at 1 ms
            if scores.peak_effort_ratio > 1.0 and np.isfinite(scores.peak_effort_ratio):
                rho["effort"] = repaired_fraction(rho["effort"], scores.peak_effort_ratio, repair_margin)
            if not scores.speed_ok:
                rho["speed"] = repaired_fraction(rho["speed"], np.max(np.abs(zetadot)) / p.zeta_speed_limit,
                                                 repair_margin)
            if not scores.stroke_ok:
                rho["stroke"] = repaired_fraction(rho["stroke"], np.max(np.abs(zeta)) / p.zeta_max, repair_margin)
            if not scores.reachable or scores.singularity_crossing:
                rho["margin"] = 2.0 * rho["margin"]
        return dict(zeta=zeta, zetadot=zetadot, zetaddot=zetaddot, scores=scores, log=log, nit=nit,
                    solve_s=solve_s, tau=tau_n, rho=rho)

    if warm is not None:                       # (xs, us) of an earlier solve on the same grid
        xs, us = (np.asarray(a, float) for a in warm)
    else:
        xs, us = initial_guess(robot, task, counts, dt, tp, start=start)[:2]
    tries = [("warm" if warm is not None else start, attempt(xs, us))]
    fallback_plan = None
    first = tries[-1][1]
    solved = any(e.get("status") in _SOLVED for e in first["log"][-1:])
    if fallback and not (first["scores"].feasible and solved):
        # not certified, or certified from an iterate IPOPT did not solve (a hard task): also solve from the
        # ddp-effort motion, and keep that plan itself as a candidate
        de = plan("ddp-effort", robot, task)
        tries.append(("ddp-effort", attempt(*node_motion(de.t, de.zeta, de.zetadot, tp[0::2]))))
        sd = score_motion(robot, task, de.t, de.zeta, de.zetadot, de.zetaddot, disturbance=False)
        if sd.feasible:
            fallback_plan = (de, sd)
    name, best = tries[0]
    for nm, tr in tries:                       # the most rigid certified attempt
        bs = best["scores"]
        if tr["scores"].feasible and (not bs.feasible or tr["scores"].min_rigidity > bs.min_rigidity):
            name, best = nm, tr
    zeta, zetadot, zetaddot, scores = best["zeta"], best["zetadot"], best["zetaddot"], best["scores"]
    if fallback_plan is not None and (not scores.feasible or fallback_plan[1].min_rigidity > scores.min_rigidity):
        de, scores = fallback_plan
        name = "ddp-effort plan"
        zeta, zetadot, zetaddot = (np.array(a) for a in (de.zeta, de.zetadot, de.zetaddot))
    log = [dict(e, attempt=nm) for nm, tr in tries for e in tr["log"]]
    nit = sum(tr["nit"] for _, tr in tries)
    solve_s = sum(tr["solve_s"] for _, tr in tries)
    rho, tau_n = best["rho"], best["tau"]
    settings = dict(start=start if warm is None else "warm", n_intervals=int(N), rho_effort=rho_effort,
                    rho_speed=rho_speed, rho_stroke=rho_stroke, margin=margin, terminal_rest=bool(terminal_rest),
                    max_outer=int(max_outer), linear_tol=linear_tol, max_repair=int(max_repair),
                    repair_margin=repair_margin, w_acc=w_acc, tol=tol, max_iter=int(max_iter), fallback=bool(fallback),
                    max_total_iter=int(max_total_iter),
                    solver_options=dict(solver_options), time_limit_s=time_limit_s,
                    time_limit_clock=time_limit_clock)
    ok = bool(scores.feasible)
    diagnostics = dict(log=log, final_fractions=rho, used=name, attempts=[nm for nm, _ in tries],
                       nlp_setup_time_s=setup_s, timed_out=bool(timed_out[0]),
                       iteration_budget_spent=bool(budget_spent[0]),
                       nlp_setup_time_first_build_s=nlp.setup_time_s, ipopt_time_s=solve_s,
                       min_rigidity_1ms=float(scores.min_rigidity), epigraph_kappa=float(np.sqrt(max(tau_n, 0.0))),
                       n_check_points=int(nlp.n_points))
    msg = "limits respected at 1 ms" if ok else "no plan certified at 1 ms after the repairs"
    return dict(t=t, zeta=zeta, zetadot=zetadot, zetaddot=zetaddot, nit=nit, success=ok, message=msg,
                planning_time_s=time.perf_counter() - t0, settings=settings, diagnostics=diagnostics)
