"""The pieces of :mod:`planners.optimal`: its grid, its starts, the effort model and one SQP attempt.

* :func:`step_grid`: ``N`` intervals of whole control steps (the env's ``dt``) from the start state to the
  end of the path, so that the plan's acceleration changes only at step boundaries and the env's
  velocity commands execute it exactly (:mod:`pkm_env.execution`).
* :func:`initial_guess`: the grid dynamic programme of :mod:`planners.optimal_bound` from the start
  state (``"dp"``) or the start held (``"hold"``), fitted to a motion of the double integrator.
* :func:`effort_model`: the efforts' ratios at the check points and their first-order model.
* :func:`executed`: the env actions of a node motion and the 1 ms motion the env executes with them.
* :func:`sqp_attempt`: sequential linearisation of the efforts around an IPOPT solve of the elastic NLP
  (:mod:`planners.optimal_nlp`), certification of the executed motion, and repairs.
"""

from __future__ import annotations

import numpy as np

from pkm_env.envs.action_modes import AccelerationMode
from pkm_env.execution import actions_for, execute
from pkm_env.scores import score_motion

from ._common import zoh_rollout
from .optimal_bound import dp_start

__all__ = ["step_grid", "initial_guess", "effort_model", "executed", "sqp_attempt", "repaired_fraction",
           "REPAIR_FLOOR", "node_motion", "point_states", "true_ratios", "lam_tau", "point_margins", "GUESSES",
           "tracked_motion", "project_reachable", "reachable_guess"]

#: the smallest fraction of a limit (effort, speed, stroke) a repair asks of the NLP
REPAIR_FLOOR = 0.05
#: IPOPT statuses that count as solved
SOLVED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
#: an elastic slack below this (a fraction of the limit) counts as none
SLACK_TOL = 1e-6
#: the largest effort ratio and slope (per m, m/s, m/s^2) the linear effort model keeps (see effort_model)
RATIO_CAP, SLOPE_CAP = 20.0, 1e5


def step_grid(n_steps: int, n_intervals: int, dt: float, t0: float = 0.0):
    """``n_steps`` control steps of ``dt`` [s] from ``t0`` [s] split into ``n_intervals`` whole-step intervals.

    Returns ``counts`` (N,) steps per interval (they differ by at most one), ``h`` (N,) [s], and ``tp``
    (2 N + 1,) [s], the times of the nodes (even entries) and of the midpoints (odd entries).
    """
    counts = np.array([a.size for a in np.array_split(np.arange(int(n_steps)), int(n_intervals))], dtype=int)
    h = counts * float(dt)
    tn = t0 + np.concatenate([[0.0], np.cumsum(h)])
    tp = np.empty(2 * counts.size + 1)
    tp[0::2] = tn
    tp[1::2] = tn[:-1] + 0.5 * h
    return counts, h, tp


def repaired_fraction(rho: float, excess: float, repair_margin: float) -> float:
    """The fraction of a limit for the next solve after the 1 ms check found ``excess`` x that limit.

    ``rho / excess - repair_margin`` (an excess below 1 leaves ``rho`` less the margin), not below
    :data:`REPAIR_FLOOR`; a non-finite excess also gives the floor.
    """
    if not np.isfinite(excess):
        return REPAIR_FLOOR
    return max(float(rho) / max(float(excess), 1.0) - float(repair_margin), REPAIR_FLOOR)


def point_states(xs, us, h):
    """Zeta at the rigidity points (2 N + 1, 3) and zeta, zetadot, u at the effort points (3 N, 3) each."""
    hh = h[:, None]
    z, zd = xs[:-1, :3], xs[:-1, 3:]
    zm = z + 0.5 * hh * zd + 0.125 * hh * hh * us
    zdm = zd + 0.5 * hh * us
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
    # near a singularity the ratios and their slopes explode (1e19 was seen), which ruins the NLP's
    # conditioning (IPOPT's linear solver then takes seconds per iteration): such a point's model is
    # scaled down to ratios <= RATIO_CAP and slopes <= SLOPE_CAP (the same direction, a weaker bound; the
    # next linearisation, nearer, is exact again)
    big = np.maximum(np.max(np.abs(r0), axis=-1) / RATIO_CAP, np.max(np.abs(J), axis=(1, 2)) / SLOPE_CAP)
    f = 1.0 / np.maximum(big, 1.0)
    return r0 * f[:, None], J * f[:, None, None], base


def true_ratios(robot, poses, ze, zde, ue):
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


def lam_tau(robot, Xp, zp):
    """Feasible epigraph values for a motion: lam (P,) slightly above e_max(M), tau below min kappa^2.

    Points where a chain cannot close get ``lam = 1`` (and do not bound ``tau``).
    """
    p = robot.params
    reach = np.all(robot.reachability_margin(Xp, zp) >= 0.0, axis=-1)
    lam, tau = np.ones(len(zp)), 1e-6
    if np.any(reach):
        A, _ = robot.velocity_matrices(Xp[reach], zp[reach])
        A = A * np.array([1.0, 1.0, 1.0 / p.h]) / p.l3
        e = np.linalg.eigvalsh(np.einsum("kij,kil->kjl", A, A))
        lam[reach] = 1.02 * e[:, -1]
        tau = max(0.95 * float(np.min(e[:, 0] / lam[reach])), 1e-6)
    return lam, tau


def _fit_motion(x0, z_target, h, tn, eps, times=None, weights=None):
    """The motion from the state ``x0`` (6,) fitting positions ``z_target`` [m] at the nodes ``tn`` (N + 1,).

    ``times``: fit at these times instead (any within the grid, e.g. the nodes and midpoints; then
    ``z_target`` has one row per time), with ``weights`` (one per time, default 1). Least squares plus
    ``eps |u|^2``; returns states (N + 1, 6) and
    controls (N, 3) [m/s^2], consistent with the dynamics (the NLP then starts without defects): with
    ``u_i`` held over interval i, ``z(t) = z_0 + zd_0 (t - t_0) + sum_i c_i(t) u_i``, ``c_i`` the double
    integral of the interval's indicator.
    """
    ti = tn[:-1]
    t = tn if times is None else np.asarray(times, float)
    tau = np.clip(t[:, None] - ti[None, :], 0.0, None)                                   # (M, N)
    G = np.where(tau < h[None, :], 0.5 * tau * tau, h[None, :] * (tau - 0.5 * h[None, :]))
    free = x0[:3] + (t - tn[0])[:, None] * x0[3:]
    Gw = G if weights is None else G * np.asarray(weights, float)[:, None]
    A = Gw.T @ G + float(eps) * np.eye(h.size)
    us = np.linalg.solve(A, Gw.T @ (z_target - free))                                     # (N, 3)
    Gn = np.where(np.arange(tn.size)[:, None] > np.arange(h.size)[None, :],
                  h[None, :] * (tn[:, None] - ti[None, :] - 0.5 * h[None, :]), 0.0)       # (N + 1, N)
    z = x0[:3] + (tn - tn[0])[:, None] * x0[3:] + Gn @ us
    zd = x0[3:] + np.concatenate([np.zeros((1, 3)), np.cumsum(h[:, None] * us, axis=0)])
    return np.concatenate([z, zd], axis=1), us


def project_reachable(params, X, zeta, margin: float) -> np.ndarray:
    """Zeta (P, 3) moved, chain by chain, to the nearest value where the chain closes with ``margin`` [m].

    X : (P, 3) poses. Chain i's span ``d = |C_i - O_i - zeta_i u_i|`` depends on zeta_i alone: a quadratic
    in zeta_i, so the reachable zeta_i (``|l2 - l3| + margin <= d <= l2 + l3 - margin``, within the stroke)
    are at most two intervals, and the projection is exact. Values already reachable are kept; where none
    is reachable the zeta of the smallest violation is taken.
    """
    p = params
    X = np.asarray(X, float)
    zeta = np.array(zeta, float)
    gam = p.gamma_array
    ag = X[:, 2:3] + gam[None, :]                                                    # (P, 3)
    C = X[:, None, :2] + p.h * np.stack([-np.sin(ag), np.cos(ag)], axis=-1)          # (P, 3, 2)
    w = C - p.guide_origins[None]
    c = np.sum(w * p.guide_directions[None], axis=-1)                                # closest zeta to C
    dmin2 = np.sum(w * w, axis=-1) - c * c
    lo, hi = abs(p.l2 - p.l3) + margin, p.l2 + p.l3 - margin
    outer = np.sqrt(np.maximum(hi * hi - dmin2, 0.0))                                # |zeta - c| <= outer
    inner = np.sqrt(np.maximum(lo * lo - dmin2, 0.0))                                # |zeta - c| >= inner
    zmax = p.zeta_max
    cand = np.stack([c - outer, c - inner, c + inner, c + outer], axis=-1)           # the intervals' ends
    cand = np.clip(cand, -zmax, zmax)
    keep = np.abs(zeta - c) <= outer
    keep &= np.abs(zeta - c) >= inner
    near = np.take_along_axis(cand, np.argmin(np.abs(cand - zeta[..., None]), axis=-1)[..., None], -1)[..., 0]
    return np.where(keep, zeta, near)


#: the starts :func:`initial_guess` makes
GUESSES = ("dp", "track", "hold")


def _dp_target(robot, task, x0, tn, grid_points):
    """The grid motion of :func:`planners.optimal_bound.dp_start` from ``x0``'s zeta: times (S,), zeta (S, 3)."""
    p = robot.params
    spacing = 2.0 * p.zeta_max / (grid_points - 1)
    S = int(np.ceil((tn[-1] - tn[0]) * 0.95 * p.zeta_speed_limit / spacing)) + 1
    ts = np.linspace(tn[0], tn[-1], max(S, 3))
    return ts, dp_start(robot, task, ts, grid_points=grid_points, zeta0=x0[:3])[0]


def tracked_motion(robot, task, x0, ts, target, dt: float, steps: int, *, bandwidth_hz: float = 2.0):
    """The motion of a PD tracking ``target`` (S, 3) [m] at ``ts`` (S,) [s] within the env's limits.

    Each step's acceleration is held inside the env's limit-aware interval
    (:class:`pkm_env.envs.action_modes.AccelerationMode`: stroke, zeta speed and zeta force by construction).
    From the state ``x0`` (6,) at ``ts[0]``, ``steps`` steps of ``dt``. Returns the step-end times
    (steps + 1,) [s], zeta and zetadot (steps + 1, 3).
    """
    am = AccelerationMode(robot.params, dt)
    K = max(int(round(dt / 1e-3)), 1)
    s = np.concatenate([[0.0], np.arange(1, K + 1) * (dt / K)])
    wn = 2.0 * np.pi * float(bandwidth_hz)
    t = ts[0] + dt * np.arange(steps + 1)
    z, zd = np.empty((steps + 1, 3)), np.empty((steps + 1, 3))
    z[0], zd[0] = x0[:3], x0[3:]
    for k in range(steps):
        X, Xd, Xdd = task.pose(t[k] + s)
        box, _ = am.interval(z[k], zd[k], X, Xd, Xdd, s)
        zt = np.array([np.interp(t[k + 1], ts, target[:, i]) for i in range(3)])
        a = np.clip(wn * wn * (zt - z[k]) - 2.0 * wn * zd[k], box.lo, box.hi)
        z[k + 1] = z[k] + zd[k] * dt + 0.5 * a * dt * dt
        zd[k + 1] = zd[k] + a * dt
    return t, z, zd


def initial_guess(robot, task, x0, h, tp, *, guess: str = "dp", grid_points: int = 21, fit: float = 1e-6,
                  dt: float = 0.01):
    """A start for the NLP from the state ``x0`` (6,): states (N + 1, 6) and controls (N, 3).

    ``"dp"``: the grid motion of :func:`planners.optimal_bound.dp_start` from ``x0``'s zeta (``grid_points``
    per axis, about one cell of zeta speed limit apart), interpolated linearly at the nodes and fitted to a
    motion. ``"track"``: that grid motion tracked within the env's limit-aware acceleration interval
    (:func:`tracked_motion`, steps of ``dt``): a start that keeps the stroke, the zeta speeds and forces.
    ``"hold"``: zeta held (braking any initial speed over the first interval).
    """
    N = h.size
    tn = tp[0::2]
    x0 = np.asarray(x0, float)
    if guess == "hold":
        return _fit_motion(x0, np.tile(x0[:3], (N + 1, 1)), h, tn, fit)
    if guess not in GUESSES:
        raise ValueError(f"guess must be one of {GUESSES}, got {guess!r}")
    ts, zs = _dp_target(robot, task, x0, tn, grid_points)
    if guess == "dp":
        return _fit_motion(x0, np.stack([np.interp(tn, ts, zs[:, i]) for i in range(3)], axis=1), h, tn, fit)
    t, z, zd = tracked_motion(robot, task, x0, ts, zs, dt, int(round((tn[-1] - tn[0]) / dt)))
    xs, us = node_motion(t, z, zd, tn)
    return _fit_motion(x0, xs[:, :3], h, tn, fit)


def reachable_guess(robot, poses, x0, xs, us, h, tp, margin: float, *, bounds=None, rounds: int = 4,
                    fit: float = 1e-6):
    """A start ``(xs, us)`` whose rigidity points all close their chains, or the closest found.

    Where a point of the guess is out of reach, its zeta is projected into reach with ``margin``
    (:func:`project_reachable`, chain by chain) and the motion is fitted again to all the points (nodes
    and midpoints), ``rounds`` times at most. ``bounds`` (6,): the NLP's bounds on ``|zeta|, |zetadot|``,
    to which IPOPT clips a start (the check sees the clipped one). Returns ``(xs, us, ok)``.
    """
    X = poses[:, 0:3]
    weights = np.ones(tp.size)
    for _ in range(int(rounds) + 1):
        if bounds is not None:
            xs = np.concatenate([xs[:1], np.clip(xs[1:], -bounds, bounds)])
        zp = point_states(xs, us, h)[0]
        bad = np.any(robot.reachability_margin(X, zp) < 0.0, axis=-1)
        if not np.any(bad):
            return xs, us, True
        target = project_reachable(robot.params, X, zp, 2.0 * margin)
        target[0] = x0[:3]
        weights[bad] *= 10.0              # the points still out of reach count more in the next fit
        xs, us = _fit_motion(np.asarray(x0, float), target, h, tp[0::2], fit, times=tp, weights=weights)
    return xs, us, False


def executed(task, x0, us, counts, dt: float, v_max: float, t0: float):
    """The env actions (S, 3) float32 of the node motion ``(x0, us)`` and the 1 ms motion they execute.

    The plan's step ends are rolled out exactly from ``x0`` (6,) with ``us`` (N, 3) held over ``counts``
    (N,) steps each; :func:`pkm_env.execution.actions_for` turns them into the env's actions and
    :func:`pkm_env.execution.execute` gives the motion the env performs (what is certified).
    """
    z, zd = zoh_rollout(x0[:3], x0[3:], np.repeat(us, counts, axis=0), dt)
    te = t0 + dt * np.arange(z.shape[0])
    actions = actions_for(te, z, zd, dt, v_max, t0=t0, zeta0=x0[:3], zetadot0=x0[3:])
    return actions, execute(task, actions, dt, v_max, t0=t0, zeta0=x0[:3], zetadot0=x0[3:])


class Budget:
    """The IPOPT iterations a planning call may spend (``limit``), and an optional clock deadline."""

    def __init__(self, limit: int, deadline=None, clock=None):
        self.limit, self.spent, self.deadline, self.clock = int(limit), 0, deadline, clock
        self.start_limit = self.limit          # the part of it the current start may use (``spent`` up to it)
        self.timed_out = self.exhausted = False

    def out(self) -> bool:
        """True once the iterations (of the call or of the start) or the deadline are used up."""
        if self.deadline is not None and self.clock() > self.deadline:
            self.timed_out = True
        if self.spent >= self.limit:
            self.exhausted = True
        return self.timed_out or self.exhausted or self.spent >= self.start_limit

    def left(self) -> int:
        """Iterations left to the current start (at least 1 while not out)."""
        return max(min(self.limit, self.start_limit) - self.spent, 1)


def point_margins(robot, poses, tp, x0, margin: float, ramp_s: float = 0.2) -> np.ndarray:
    """[m] the reach margin asked at each rigidity point (P,): ``margin``, less near a start closer to the limit.

    The start state is fixed, so a start within ``margin`` of a chain's reach limit could not meet it; the
    margin asked then grows linearly from 90 % of the start's own margin to ``margin`` over ``ramp_s`` [s].
    """
    m0 = float(np.min(robot.reachability_margin(poses[0, 0:3], x0[:3])))
    if m0 >= margin:
        return np.full(tp.size, float(margin))
    ramp = np.clip((tp - tp[0]) / ramp_s, 0.0, 1.0)
    return np.minimum(float(margin), 0.9 * max(m0, 0.0) + ramp * (float(margin) - 0.9 * max(m0, 0.0)))


def _trust_box(xs, us, radius, accel_box: float):
    """Bounds on states (N + 1, 6) and controls (N, 3) around a linearisation point.

    zeta within ``radius`` [m] of it and zetadot within ``radius / 0.5 s``, the accelerations within
    ``+-accel_box`` [m/s^2] (no bound for None).
    """
    r = np.r_[np.full(3, np.inf if radius is None else radius), np.full(3, np.inf if radius is None else 2 * radius)]
    a = np.inf if accel_box is None else float(accel_box)
    return ((xs - r, np.full(us.shape, -a)), (xs + r, np.full(us.shape, a)))


def sqp_attempt(robot, task, nlp, grid, x0, xs, us, *, rho, budget, options):
    """Sequential linearisation, certification of the executed motion and repairs from ``(xs, us)``.

    ``grid``: ``dict(counts, h, tp, poses, dt, t0, sign)``; ``rho``: the starting fractions (``effort``,
    ``speed``, ``stroke``, ``margin``); ``options``: ``max_outer``, ``linear_tol``, ``max_repair``,
    ``repair_margin``, ``terminal_rest``, ``penalty``, ``trust_radius``, ``trust_min``, ``trust_max`` [m]
    (the trust region of zeta around each linearisation point) and ``accel_box`` [m/s^2]. Returns a dict:
    ``actions``, ``motion``, ``scores`` (of the executed motion from ``t0``), ``log``, ``nit``, ``solve_s``,
    ``tau``, ``rho``, ``solved`` (the last solve converged with no elastic slack), ``slack`` (the largest
    elastic slack of the last solve: how far the linear model says the limits are from reach).
    """
    p = robot.params
    h, tp, poses, counts = grid["h"], grid["tp"], grid["poses"], grid["counts"]
    Xp = poses[:, 0:3]
    pe = poses[nlp.effort_pose_index]
    lam, tau = lam_tau(robot, Xp, point_states(xs, us, h)[0])
    w = nlp.pack(xs, us, lam, tau)
    rho = dict(rho)
    log, nit, solve_s, solved, slack = [], 0, 0.0, False, np.inf
    radius = options["trust_radius"]
    lam_g = lam_x = None
    scores = actions = motion = None
    invalid = False
    for repair in range(int(options["max_repair"]) + 1):
        for outer in range(int(options["max_outer"])):
            if budget.out():
                log.append(dict(repair=repair, outer=outer, status="time_limit" if budget.timed_out else
                                "iteration_budget", iterations=0, solve_time_s=0.0))
                break
            xs, us, _, _ = nlp.unpack(w)
            _, ze, zde, ue = point_states(xs, us, h)
            r0, J, ref = effort_model(robot, pe, ze, zde, ue)
            margins = point_margins(robot, poses, tp, x0, rho["margin"])
            box = _trust_box(xs, us, radius, options["accel_box"])
            kw = dict(rho_effort=rho["effort"], rho_speed=rho["speed"], rho_stroke=rho["stroke"], margin=margins,
                      terminal_rest=options["terminal_rest"], linear=(ref, r0, J), penalty=options["penalty"],
                      deadline=budget.deadline, clock=budget.clock, max_iter=budget.left(), box=box)
            w_new, info = nlp.solve(w, h, poses, x0, grid["sign"], lam_g0=lam_g, lam_x0=lam_x, **kw)
            nit += info["iterations"]
            budget.spent += info["iterations"]
            solve_s += info["solve_time_s"]
            if not info["success"] and lam_g is not None and not budget.out():     # warm re-solve failed: cold
                log.append(dict(repair=repair, outer=outer, status=info["status"], iterations=info["iterations"],
                                solve_time_s=info["solve_time_s"], warm=True))
                kw["max_iter"] = budget.left()
                w_new, info = nlp.solve(w, h, poses, x0, grid["sign"], **kw)
                nit += info["iterations"]
                budget.spent += info["iterations"]
                solve_s += info["solve_time_s"]
            if not np.all(np.isfinite(w_new)):
                log.append(dict(repair=repair, outer=outer, status=info["status"], finite=False))
                break
            if info["status"] == "Invalid_Number_Detected" and info["iterations"] == 0:
                # IPOPT's start (its own bound push included) met a point out of reach: no solve can start
                log.append(dict(repair=repair, outer=outer, status=info["status"], iterations=0, solve_time_s=0.0))
                invalid = True
                break
            xs_n, us_n, _, tau_n = nlp.unpack(w_new)
            _, ze, zde, ue = point_states(xs_n, us_n, h)
            r_true = true_ratios(robot, pe, ze, zde, ue)
            r_lin = r0 + np.einsum("eij,ej->ei", J, np.concatenate([ze, zde, ue], axis=1) - ref)
            gap = float(np.max(np.abs(r_true - r_lin)))
            slack = float(np.max(nlp.slack(w_new), initial=0.0))
            log.append(dict(repair=repair, outer=outer, status=info["status"], iterations=info["iterations"],
                            solve_time_s=info["solve_time_s"], kappa_nodes=float(np.sqrt(max(tau_n, 0.0))),
                            linear_gap=gap, slack=slack, peak_ratio_points=float(np.max(np.abs(r_true)))))
            if not np.isfinite(gap):
                break
            w = w_new           # an iterate IPOPT did not certify is still kept: the 1 ms check below is the judge
            lam_g, lam_x = (info["lam_g"], info["lam_x"]) if info["success"] else (None, None)
            if radius is not None:      # the trust region: shrinks after a poor linear model, grows after a good one
                tol = options["linear_tol"]
                radius *= 0.5 if gap > 10.0 * tol else (2.0 if gap < tol else 1.0)
                radius = min(max(radius, options["trust_min"]), options["trust_max"])
            solved = bool(info["status"] in SOLVED and slack <= SLACK_TOL)
            if gap <= options["linear_tol"] and solved:
                break
        xs, us, _, tau_n = nlp.unpack(w)
        actions, motion = executed(task, x0, us, counts, grid["dt"], p.zeta_speed_limit, grid["t0"])
        if invalid:
            scores = score_motion(robot, task, *motion, disturbance=False, start_time=grid["t0"])
            break
        scores = score_motion(robot, task, *motion, disturbance=False, start_time=grid["t0"])
        if log:
            log[-1].update(certified=bool(scores.feasible), min_rigidity=float(scores.min_rigidity),
                           peak_effort_ratio=float(scores.peak_effort_ratio))
        if scores.feasible or repair == int(options["max_repair"]) or budget.out():
            break
        # repair: lower the fraction of each failing limit by its excess at 1 ms
        if scores.peak_effort_ratio > 1.0 and np.isfinite(scores.peak_effort_ratio):
            rho["effort"] = repaired_fraction(rho["effort"], scores.peak_effort_ratio, options["repair_margin"])
        if not scores.speed_ok:
            rho["speed"] = repaired_fraction(rho["speed"], np.max(np.abs(motion.zetadot)) / p.zeta_speed_limit,
                                             options["repair_margin"])
        if not scores.stroke_ok:
            rho["stroke"] = repaired_fraction(rho["stroke"], np.max(np.abs(motion.zeta)) / p.zeta_max,
                                              options["repair_margin"])
        if not scores.reachable or scores.singularity_crossing:
            rho["margin"] = 2.0 * rho["margin"]
    return dict(actions=actions, motion=motion, scores=scores, log=log, nit=nit, solve_s=solve_s,
                tau=float(tau_n), rho=rho, solved=solved, slack=slack)
