"""Truncated optimisation (paper section 4.1): SLSQP over zeta at t_i and t_f, quintic in between.

``zeta(t) = zeta_i + (zeta_f - zeta_i) s(t / T)`` with the quintic rest-to-rest law, and

``min_{zeta_i, zeta_f, g} g``  s.t.  ``g >= |tau_k(t_j)| / limit_k`` for every actuator k and sample t_j
(the paper's max torque, made unit free, in epigraph form), ``|zeta| <= zeta_max`` (bounds; the quintic
stays between its end values), every chain reachable with a margin of at least ``reach_margin`` along the
whole path, no sign change of ``det(A_hat)`` between samples, and the zeta speed limit (the quintic's
peak rate ``1.875 |zeta_f - zeta_i| / T``). The planner chooses its own start (multi-start SLSQP): its
result's ``start`` is ``zeta_i`` at rest, where the env is started to execute it.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import minimize

from pkm_env.execution import State
from pkm_env.tasks import quintic, rigidity_grid, zeta_grid

from . import _require_positive
from ._common import PLAN_DT, efforts_along

__all__ = ["plan_truncated", "quintic_motion"]

_BIG = 1e6


def quintic_motion(task, t, zeta_i, zeta_f):
    """zeta, zetadot, zetaddot (N, 3) of the quintic from ``zeta_i`` to ``zeta_f`` (3,) [m] at ``t`` (N,)."""
    s, ds, dds = quintic(np.asarray(t) / task.duration)
    d = np.asarray(zeta_f, float) - np.asarray(zeta_i, float)
    T = task.duration
    return (zeta_i + s[:, None] * d, (ds / T)[:, None] * d, (dds / T**2)[:, None] * d)


def plan_truncated(robot, task, *, n_samples: int = 76, reach_margin: float = 2e-3, speed_limit: bool = True,
                   starts=None, maxiter: int = 100, ftol: float = 1e-8):
    """Minimise the peak effort ratio over the quintic's end values (6 variables) with SLSQP.

    Parameters
    ----------
    n_samples : int
        Samples of the path where efforts and constraints are evaluated during the optimisation
        (the plan itself is returned at 1 ms).
    reach_margin : float
        [m] smallest reach margin allowed along the path.
    speed_limit : bool
        Also constrain the zeta speed (not in the paper, which bounds only the stroke).
    starts : (S, 6) array_like, optional
        Initial guesses ``[zeta_i, zeta_f]``; default: zeta = 0, the task's start zeta held constant,
        and the best constant zeta of a coarse grid.
    maxiter, ftol :
        SLSQP options.

    """
    _require_positive(reach_margin=reach_margin, ftol=ftol)
    if int(n_samples) < 3 or int(maxiter) < 1:
        raise ValueError("n_samples must be >= 3 and maxiter >= 1")
    t0 = time.perf_counter()
    p = robot.params
    T = task.duration
    ts = np.linspace(0.0, T, int(n_samples))
    X, _, _ = task.pose(ts)
    zmax, vlim = p.zeta_max, p.speed_limit_array[3:]
    lim = p.effort_limit_array

    def evaluate_batch(V):
        """Effort ratios (m, n, 6), reach margins (m, n, 3) and det(A_hat) (m, n) for end values V (m, 6)."""
        V = np.atleast_2d(V)
        m = V.shape[0]
        s, ds, dds = quintic(ts / T)
        d = V[:, None, 3:6] - V[:, None, :3]                                     # (m, 1, 3)
        z = (V[:, None, :3] + s[:, None] * d).reshape(-1, 3)
        zd = ((ds / T)[:, None] * d).reshape(-1, 3)
        zdd = ((dds / T**2)[:, None] * d).reshape(-1, 3)
        Xb = np.tile(X, (m, 1))
        tb = np.tile(ts, m)
        eff = efforts_along(robot, task, tb, z, zd, zdd) / lim
        eff = np.where(np.isfinite(eff), eff, _BIG)
        margin = robot.reachability_margin(Xb, z)
        ok = np.all(margin >= 0.0, axis=-1)
        det = np.zeros(z.shape[0])
        if np.any(ok):
            det[ok] = robot.det_A_hat(Xb[ok], z[ok])
        return eff.reshape(m, -1, 6), margin.reshape(m, -1, 3), det.reshape(m, -1)

    def constraints_batch(V):
        V = np.atleast_2d(V)
        eff, margin, det = evaluate_batch(V[:, :6])
        g = V[:, 6:7]
        d0 = np.where(det[:, :1] != 0, det[:, :1], 1.0)
        parts = [g - eff.reshape(len(V), -1), g + eff.reshape(len(V), -1),
                 (margin.reshape(len(V), -1) - reach_margin) * 100.0, det / d0]
        if speed_limit:
            rate = 1.875 * (V[:, 3:6] - V[:, :3]) / T
            parts += [1.0 - rate / vlim, 1.0 + rate / vlim]
        return np.concatenate(parts, axis=1)

    def constraints(v):
        return constraints_batch(v)[0]

    def constraints_jac(v, h=1e-7):
        """Forward differences in the six zeta values, batched in one evaluation; exact in g."""
        V = np.tile(v, (7, 1))
        V[1:, :6] += h * np.eye(6)
        c = constraints_batch(V)
        jac = np.empty((c.shape[1], 7))
        jac[:, :6] = ((c[1:] - c[0]) / h).T
        n_eff = 2 * len(ts) * 6
        jac[:, 6] = 0.0
        jac[:n_eff, 6] = 1.0
        return jac

    def evaluate(v):
        eff, margin, det = evaluate_batch(np.asarray(v)[None, :6])
        return eff[0], margin[0], det[0]

    if starts is None:
        Z = zeta_grid(zmax, 9)
        kap, _ = rigidity_grid(p, X[:: max(1, len(ts) // 15)], Z)
        best_const = Z[int(np.argmax(np.min(kap, axis=0)))]
        starts = [np.zeros(6), np.tile(task.start_zeta, 2), np.tile(best_const, 2)]
    starts = np.atleast_2d(np.asarray(starts, dtype=float))
    bounds = [(-zmax, zmax)] * 6 + [(0.0, None)]
    best, runs, nit = None, [], 0
    for s0 in starts:
        eff0, _, _ = evaluate(np.concatenate([s0, [0.0]]))
        v0 = np.concatenate([s0, [float(np.max(np.abs(eff0)))]])
        res = minimize(lambda v: v[6], v0, jac=lambda v: np.eye(7)[6], method="SLSQP", bounds=bounds,
                       constraints=[{"type": "ineq", "fun": constraints, "jac": constraints_jac}],
                       options={"maxiter": int(maxiter), "ftol": ftol})
        nit += int(res.nit)
        feas = bool(np.min(constraints(res.x)) >= -1e-6)
        peak = float(np.max(np.abs(evaluate(res.x)[0])))
        runs.append(dict(start=s0.tolist(), peak_effort_ratio=peak, feasible=feas, message=str(res.message)))
        if feas and (best is None or peak < best[1]):
            best = (res.x, peak, res)
    t = task.sample_times(PLAN_DT)
    if best is None:
        x = np.tile(task.start_zeta, 2)
        success, message = False, "no start converged to a point satisfying the constraints"
    else:
        x, success, message = best[0][:6], True, str(best[2].message)
    zeta, zetadot, zetaddot = quintic_motion(task, t, x[:3], x[3:6])
    # the plan starts at rest at its own zeta_i (the paper's choice): the env is started there to execute it
    return dict(t=t, zeta=zeta, zetadot=zetadot, zetaddot=zetaddot, nit=nit, success=success, message=message,
                start=State(0.0, np.array(x[:3], float), np.zeros(3)),
                planning_time_s=time.perf_counter() - t0,
                settings=dict(n_samples=int(n_samples), reach_margin=reach_margin, speed_limit=speed_limit,
                              maxiter=int(maxiter), ftol=ftol, n_starts=len(starts)),
                diagnostics=dict(zeta_i=x[:3].tolist(), zeta_f=x[3:6].tolist(), runs=runs))
