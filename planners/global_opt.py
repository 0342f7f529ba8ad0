"""The paper's global optimisation (``ddp``) and its effort-aware variant (``ddp-effort``).

``ddp``: the high-gain IKR motion is the reference; DDP (:mod:`planners.ddp`) trades tracking it against
zeta accelerations, from rest at ``task.start_zeta``, warm-started with the IKR accelerations, on nodes
every ``node_samples`` ms; the plan is the exact piecewise-constant-acceleration motion at 1 ms.

``ddp-effort``: the same cost plus dead-zone-squared penalties on the effort ratios (inverse dynamics),
zeta speed and stroke; the weights of the violated terms are raised in an outer loop until the 1 ms
scores (:func:`pkm_env.scores.score_motion`) respect every limit.
"""

from __future__ import annotations

import time

import numpy as np

from pkm_env.execution import actions_for, execute
from pkm_env.scores import score_motion

from . import _require_positive
from ._common import upsample_zoh
from .ddp import StageModel, solve
from .ikr import DEFAULTS as IKR_DEFAULTS
from .ikr import phi, plan_ikr

__all__ = ["plan_ddp", "plan_ddp_effort", "node_grid", "DDP_DEFAULTS"]

DDP_DEFAULTS = {"w_track": 1e4, "w_acc": 1.0, "w_terminal": 1e3, "w_terminal_speed": 1e2, "node_samples": 5,
                "ikr_gain": IKR_DEFAULTS["gain"], "max_iter": 100, "tol": 1e-9}


def node_grid(n_samples: int, sample_dt: float, node_samples: int):
    """Split ``n_samples`` intervals of ``sample_dt`` into DDP intervals of ``node_samples`` (last shorter).

    Returns ``counts`` (N,) samples per interval and ``dt`` (N,) [s].
    """
    full, rest = divmod(int(n_samples), int(node_samples))
    counts = np.array([node_samples] * full + ([rest] if rest else []), dtype=int)
    return counts, counts * sample_dt


def _setup(robot, task, reference, node_samples, ikr_gain, state=None):
    if reference is None:
        reference = (plan_ikr(robot, task, gain=ikr_gain) if state is None else
                     plan_ikr(robot, task, gain=ikr_gain, zeta0=state.zeta, t_start=state.t))
    t = reference["t"]
    dt_s = t[1] - t[0]
    counts, dt = node_grid(t.size - 1, dt_s, node_samples)
    nodes = np.concatenate([[0], np.cumsum(counts)])
    ref_nodes = reference["zeta"][nodes]
    # warm start: the IKR accelerations averaged over each DDP interval
    csum = np.concatenate([np.zeros((1, 3)), np.cumsum(reference["zetaddot"][:-1], axis=0)])
    u0 = (csum[nodes[1:]] - csum[nodes[:-1]]) / counts[:, None]
    # from rest, as the robot starts (or from the mid-episode state)
    x0 = np.concatenate([task.start_zeta, np.zeros(3)]) if state is None else np.r_[state.zeta, state.zetadot]
    return reference, t, counts, dt, ref_nodes, u0, x0


def _to_plan(t, counts, x0, us):
    uf = np.repeat(us, counts, axis=0)
    return upsample_zoh(x0[:3], x0[3:], uf, t[1] - t[0], 1)


def _executed_scores(robot, task, t, zeta, zetadot, dt):
    """SPEC scores of the motion the env executes when it replays a 1 ms plan from ``t[0]`` (one judge)."""
    v_max = robot.params.zeta_speed_limit
    a = actions_for(t, zeta, zetadot, dt, v_max, t0=float(t[0]))
    m = execute(task, a, dt, v_max, t0=float(t[0]), zeta0=zeta[0], zetadot0=zetadot[0])
    return score_motion(robot, task, *m, disturbance=False, start_time=float(t[0]))


def _penalised(robot, task, base, terms, weights, *, w_track, w_acc, w_terminal, w_terminal_speed,
               node_samples, max_iter, tol, rho, growth, max_outer, dt=None, **model_options):
    """Outer loop: add dead-zone penalties on ``terms`` and raise the violated ones' weights.

    ``dt`` [s]: judge the limits on the motion the env executes at that control period (one judge), not on
    the plan's own 1 ms samples (None).
    """
    internals = base["_internals"]
    model0, x0, res = internals["model"], internals["x0"], internals["result"]
    t = base["t"]
    counts, _ = node_grid(t.size - 1, t[1] - t[0], int(node_samples))
    us, nit, log, ok = res.us, 0, [], False
    w = {k: float(weights[k]) for k in terms}
    zeta, zetadot, zetaddot = base["zeta"], base["zetadot"], base["zetaddot"]
    zmax = robot.params.zeta_max
    for outer in range(int(max_outer) + 1):
        if "effort" in terms:
            own = score_motion(robot, task, t, zeta, zetadot, zetaddot, disturbance=False, start_time=float(t[0]))
            s = own if dt is None else _executed_scores(robot, task, t, zeta, zetadot, dt)
            # the env's command cannot exceed the speed limit: a plan above it is executed clipped (off the plan),
            # so the plan's own speed counts as well as the executed motion's
            viol = {"effort": s.peak_effort_ratio > 1.0, "speed": not (s.speed_ok and own.speed_ok),
                    "stroke": not (s.stroke_ok and own.stroke_ok)}
            entry = dict(peak_effort_ratio=float(s.peak_effort_ratio), speed_ok=s.speed_ok, stroke_ok=s.stroke_ok)
        else:
            viol = {"stroke": bool(np.max(np.abs(zeta)) > zmax)}
            entry = dict(max_abs_zeta=float(np.max(np.abs(zeta))))
        log.append(dict(outer=outer, **entry))
        if not any(viol.values()):
            ok = True
            break
        if outer == int(max_outer):
            break
        if outer > 0:
            for key, bad in viol.items():
                if bad:
                    w[key] *= growth
        log[-1]["solve_weights"] = dict(w)
        model = StageModel(model0.dt, model0.reference, w_track=w_track, w_acc=w_acc, w_terminal=w_terminal,
                           w_terminal_speed=w_terminal_speed, robot=robot, task=task,
                           w_effort=w.get("effort", 0.0), w_speed=w.get("speed", 0.0),
                           w_stroke=w.get("stroke", 0.0), rho=rho, t0=model0.t0, **model_options)
        r = solve(model, x0, us, max_iter=int(max_iter), tol=tol)
        if not np.isfinite(r.initial_cost) and internals.get("u_ikr") is not None:
            # the last iterate leaves the reachable set (infinite efforts): restart from the IKR controls
            r = solve(model, x0, internals["u_ikr"], max_iter=int(max_iter), tol=tol)
            log[-1]["restarted_from_ikr"] = True
        nit += r.nit
        if np.isfinite(r.cost):
            us = r.us
            zeta, zetadot, zetaddot = _to_plan(t, counts, x0, us)
            log[-1].update(cost=float(r.cost), ddp_message=r.message, ddp_nit=r.nit)
    return dict(zeta=zeta, zetadot=zetadot, zetaddot=zetaddot, nit=nit, ok=ok, log=log, weights=w, us=us)


def plan_ddp(robot, task, *, w_track: float = DDP_DEFAULTS["w_track"], w_acc: float = DDP_DEFAULTS["w_acc"],
             w_terminal: float = DDP_DEFAULTS["w_terminal"],
             w_terminal_speed: float = DDP_DEFAULTS["w_terminal_speed"],
             node_samples: int = DDP_DEFAULTS["node_samples"], ikr_gain: float = DDP_DEFAULTS["ikr_gain"],
             max_iter: int = DDP_DEFAULTS["max_iter"], tol: float = DDP_DEFAULTS["tol"],
             keep_stroke: bool = True, w_stroke: float = 1e3, reference=None, state=None):
    """DDP tracking the high-gain IKR reference with an acceleration penalty (the paper's method).

    Parameters
    ----------
    w_track, w_acc, w_terminal, w_terminal_speed : float
        Cost weights, see :mod:`planners.ddp`.
    node_samples : int
        1 ms samples per DDP interval (5: nodes every 5 ms).
    ikr_gain : float
        [m^2/s] gain of the IKR reference.
    keep_stroke : bool
        If the optimum leaves the stroke (it smooths a reference that sits at a stroke end), add a
        stroke penalty (initial weight ``w_stroke`` [1/s]) and raise it until the plan is inside.
    reference : dict, optional
        A precomputed IKR plan (the dict :func:`planners.ikr.plan_ikr` returns), to share it.
    state : State, optional
        Plan the rest of the path from this mid-episode state (the IKR reference then flows from it).

    """
    _require_positive(w_track=w_track, w_acc=w_acc, ikr_gain=ikr_gain, tol=tol, w_stroke=w_stroke)
    if int(node_samples) < 1 or int(max_iter) < 1:
        raise ValueError("node_samples and max_iter must be integers >= 1")
    t0 = time.perf_counter()
    ref, t, counts, dt, ref_nodes, u0, x0 = _setup(robot, task, reference, int(node_samples), ikr_gain, state)
    model = StageModel(dt, ref_nodes, w_track=w_track, w_acc=w_acc, w_terminal=w_terminal,
                       w_terminal_speed=w_terminal_speed, t0=float(t[0]))
    res = solve(model, x0, u0, max_iter=int(max_iter), tol=tol)
    zeta, zetadot, zetaddot = _to_plan(t, counts, x0, res.us)
    settings = dict(w_track=w_track, w_acc=w_acc, w_terminal=w_terminal, w_terminal_speed=w_terminal_speed,
                    node_samples=int(node_samples), ikr_gain=ikr_gain, max_iter=int(max_iter), tol=tol)
    diagnostics = dict(cost=res.cost, reference_cost=res.initial_cost, ddp_time_s=res.solve_time_s,
                       reference_time_s=ref.get("planning_time_s", 0.0), n_nodes=int(dt.size),
                       cost_history=[float(c) for c in res.history])
    out = dict(t=t, zeta=zeta, zetadot=zetadot, zetaddot=zetaddot, nit=res.nit, success=res.converged,
               message=res.message, settings=settings, diagnostics=diagnostics,
               _internals=dict(model=model, x0=x0, result=res, reference=ref, u_ikr=u0))
    if keep_stroke and np.max(np.abs(zeta)) > robot.params.zeta_max:
        pen = _penalised(robot, task, out, ("stroke",), {"stroke": w_stroke}, w_track=w_track, w_acc=w_acc,
                         w_terminal=w_terminal, w_terminal_speed=w_terminal_speed, node_samples=node_samples,
                         max_iter=max_iter, tol=tol, rho=0.999, growth=10.0, max_outer=6)
        out.update(zeta=pen["zeta"], zetadot=pen["zetadot"], zetaddot=pen["zetaddot"], nit=res.nit + pen["nit"])
        out["success"] = bool(res.converged and pen["ok"])
        out["message"] = res.message + ("; stroke penalty added" if pen["ok"] else "; stroke still violated")
        diagnostics.update(stroke_outer_log=pen["log"], stroke_weight=pen["weights"]["stroke"],
                           cost_without_stroke_penalty=res.cost)
    settings.update(keep_stroke=keep_stroke, w_stroke=w_stroke)
    out["planning_time_s"] = time.perf_counter() - t0
    return out


def plan_ddp_effort(robot, task, *, start=None, dt: float = 0.01, w_track: float = DDP_DEFAULTS["w_track"],
                    w_acc: float = DDP_DEFAULTS["w_acc"],
                    w_terminal: float = DDP_DEFAULTS["w_terminal"],
                    w_terminal_speed: float = DDP_DEFAULTS["w_terminal_speed"],
                    node_samples: int = DDP_DEFAULTS["node_samples"], ikr_gain: float = DDP_DEFAULTS["ikr_gain"],
                    max_iter: int = DDP_DEFAULTS["max_iter"], tol: float = DDP_DEFAULTS["tol"],
                    w_effort: float = 1e3, w_speed: float = 1e3, w_stroke: float = 1e3, rho: float = 0.97,
                    growth: float = 10.0, max_outer: int = 6, inner_tol: float = 1e-7, inner_max_iter: int = 60,
                    w_rigidity: float = 0.0, rigidity_floor_fraction: float = 0.5, reference=None):
    """DDP with penalties on effort, zeta speed and stroke excess, raised until the 1 ms limits hold.

    The limits are judged on the motion the env executes when it replays the plan at its control period
    ``dt`` (:mod:`pkm_env.execution`: one judge).

    Parameters
    ----------
    start : State, optional
        Plan the rest of the path from this mid-episode state (default: rest at ``task.start_zeta``).
    dt : float
        [s] the env's control period.
    w_effort, w_speed, w_stroke : float
        [1/s] initial weights of the dead-zone-squared penalties on the ratios to the limits.
    rho : float
        The penalties start at ``rho`` times each limit.
    growth : float
        Factor applied to a violated term's weight in each outer iteration.
    max_outer : int
        Outer iterations at most; ``success`` is False if the limits still fail after them.
    inner_tol, inner_max_iter :
        Stopping test (expected decrease relative to the cost) and iteration cap of each penalised DDP
        solve; the limits are judged at 1 ms after each, so these only trade time for cost.
    w_rigidity, rigidity_floor_fraction : float
        Weight [1/s] of a penalty on the smooth rigidity ``3 / cond_F(A_hat)`` falling below
        ``rigidity_floor_fraction`` times its minimum along the IKR reference. Off by default: on the
        benchmark tasks it is inactive, and on the held-out task where ``ddp-effort`` loses rigidity
        (seed 10026) weights of 1e5-1e7 made the limits fail without restoring rigidity.
    Other parameters as :func:`plan_ddp`.

    """
    _require_positive(w_effort=w_effort, w_speed=w_speed, w_stroke=w_stroke, rho=rho, growth=growth,
                      inner_tol=inner_tol, inner_max_iter=inner_max_iter)
    t0 = time.perf_counter()
    state = None if start is None or (start.t == 0.0 and np.array_equal(start.zeta, task.start_zeta)
                                      and not np.any(start.zetadot)) else start
    base = plan_ddp(robot, task, w_track=w_track, w_acc=w_acc, w_terminal=w_terminal,
                    w_terminal_speed=w_terminal_speed, node_samples=node_samples, ikr_gain=ikr_gain,
                    max_iter=max_iter, tol=tol, keep_stroke=False, reference=reference, state=state)
    model0 = base["_internals"]["model"]
    ref_rigidity = model0.reference.shape[0] and float(np.min(phi(
        robot.params, task.pose(model0.t)[0], model0.reference, w_stroke=0.0, w_reach=0.0)))
    floor = float(rigidity_floor_fraction) * ref_rigidity
    pen = _penalised(robot, task, base, ("effort", "speed", "stroke"),
                     {"effort": w_effort, "speed": w_speed, "stroke": w_stroke}, w_track=w_track, w_acc=w_acc,
                     w_terminal=w_terminal, w_terminal_speed=w_terminal_speed, node_samples=node_samples,
                     max_iter=inner_max_iter, tol=inner_tol, rho=rho, growth=growth, max_outer=max_outer,
                     w_rigidity=float(w_rigidity), rigidity_floor=floor, dt=float(dt))
    msg = "limits respected at 1 ms" if pen["ok"] else "limits still violated after the outer loop"
    costs = [e["cost"] for e in pen["log"] if "cost" in e]
    diag = dict(base["diagnostics"], outer_log=pen["log"], final_weights=pen["weights"], rigidity_floor=floor,
                penalised_cost=costs[-1] if costs else base["diagnostics"]["cost"])
    return dict(t=base["t"], zeta=pen["zeta"], zetadot=pen["zetadot"], zetaddot=pen["zetaddot"],
                nit=base["nit"] + pen["nit"], success=pen["ok"], message=msg, start=start,
                planning_time_s=time.perf_counter() - t0,
                settings=dict(base["settings"], w_effort=w_effort, w_speed=w_speed, w_stroke=w_stroke, rho=rho,
                              growth=growth, max_outer=int(max_outer), inner_tol=inner_tol,
                              inner_max_iter=int(inner_max_iter), w_rigidity=w_rigidity,
                              rigidity_floor_fraction=rigidity_floor_fraction),
                diagnostics=diag)
