"""``optimal``: the most rigid motion under hard limits (max-min kappa_inv), as env actions, in bounded time.

Problem: maximise ``min_t kappa_inv(X(t), zeta(t))`` over the motions of zeta from the start state (rest at
``task.start_zeta``, the branch of SPEC section 5, or a mid-episode :class:`pkm_env.execution.State`),
subject to the six effort limits, the zeta speed limit, the stroke, a reach margin and no sign change of
``det(A_hat)``, all as hard constraints.

Method (:mod:`planners.optimal_sqp` has the pieces, :mod:`planners.optimal_nlp` the NLP):

1. A grid of ``N`` intervals (``n_intervals``, 30) of whole control steps of the env (``dt``, 10 ms), the
   acceleration held over each: the plan is a sequence of env actions that the env executes exactly (one
   judge). The rigidity epigraph and the reach / branch constraints at the nodes and midpoints, the
   efforts at both ends and the middle of every interval. A start near a chain's reach limit is not asked
   the full reach margin at once (it grows over 0.2 s from the start's own).
2. Sequential linearisation of the efforts: their ratios to the limits at the check points are replaced
   by their first-order model around the current motion (scaled down where it explodes near a
   singularity), the NLP (exact kinematics, smooth epigraph) is solved by IPOPT, and the model is rebuilt
   at the new motion until the true ratios agree with it (``linear_tol``). Optionally (``elastic``) the
   effort limits are elastic, a priced slack per check point, and (``trust_radius``) each step stays in a
   trust region; both are off by default (measured: fewer tasks solved on 200 test tasks).
3. Certification: the motion the env executes with the plan's actions, by
   :func:`pkm_env.scores.score_motion` at 1 ms. A limit that fails between the check points is repaired
   (its fraction lowered by the excess) and the NLP re-solved, at most ``max_repair`` times.
4. Starts, in order, until one is certified from a converged solve (and, with ``accept_fraction``, within
   that fraction of the task's path-wise bound): a ``warm`` motion if given (e.g. a
   policy's rollout or the previous MPC plan), the grid dynamic programme (``"dp"``), optionally that grid
   motion tracked inside the env's limit-aware acceleration interval (``"track"``), and the start held
   (``"hold"``). A start whose check points leave a chain's reach is first projected into reach (chain by
   chain, exactly, then refitted); one that cannot be is skipped. The most rigid certified attempt wins.
5. A bounded time: all solves of a call share ``max_total_iter`` IPOPT iterations, each start at most
   ``start_iter`` of them (a deterministic budget: the same plan on any machine, at any load; a ``warm``
   start may be given its own ``warm_iter`` outside it, so that it costs the other starts nothing); a running
   solve stops when they are spent, and IPOPT gives up steps that need a Hessian regularisation above 1e6
   (they cost up to 20 factorisations each). Without a certified plan the result says "no feasible motion
   found" with its evidence in ``diagnostics["starts_tried"]``: every start with its iterations, its 1 ms
   peak effort ratio and min rigidity (or why it was skipped), and the task's path-wise bound.
"""

from __future__ import annotations

import time

import numpy as np

from pkm_env.execution import check_state, n_steps
from pkm_env.scores import score_motion

from . import _require_positive, plan
from .casadi_dynamics import require_casadi
from .optimal_nlp import build
from .optimal_sqp import (
    GUESSES,
    REPAIR_FLOOR,
    Budget,
    effort_model,
    executed,
    initial_guess,
    node_motion,
    point_states,
    reachable_guess,
    repaired_fraction,
    sqp_attempt,
    step_grid,
    true_ratios,
)

require_casadi()   # ImportError (with the install hint) at import: the registry reports the planner unavailable

__all__ = ["plan_optimal", "OPTIMAL_DEFAULTS", "step_grid", "effort_model", "initial_guess", "node_motion",
           "repaired_fraction", "REPAIR_FLOOR", "point_states", "true_ratios"]

OPTIMAL_DEFAULTS = {"n_intervals": 30, "rho_effort": 0.995, "rho_speed": 0.999, "rho_stroke": 1.0, "margin": 1e-3,
                    "terminal_rest": False, "max_outer": 8, "linear_tol": 2e-3, "max_repair": 4,
                    "repair_margin": 2e-3, "w_acc": 1e-4, "tol": 1e-6, "max_iter": 300,
                    "guesses": ("dp", "track", "hold"), "max_total_iter": 400, "penalty": 100.0,
                    "trust_radius": None, "elastic": False,
                    "start_iter": 250, "accept_fraction": 0.0,
                    # IPOPT may stop at "acceptable" accuracy: the efforts are re-linearised anyway, the last
                    # (warm) solve and the 1 ms check decide
                    # a restoration phase stops after 20 iterations, and a step whose Hessian needs a
                    # regularisation above 1e6 is given up (in ill-conditioned cases IPOPT raised it to 1e16 over
                    # ~20 factorisations per iteration, or MUMPS spent 0.3 s per restoration iteration: 10-30 s
                    # for one solve)
                    "solver_options": (("ipopt.acceptable_tol", 1e-3), ("ipopt.acceptable_iter", 2),
                                       ("ipopt.acceptable_obj_change_tol", 1e-6), ("ipopt.max_resto_iter", 20),
                                       ("ipopt.max_hessian_perturbation", 1e6))}


def plan_optimal(robot, task, *, start=None, dt: float = 0.01, n_intervals: int = OPTIMAL_DEFAULTS["n_intervals"],
                 rho_effort: float = OPTIMAL_DEFAULTS["rho_effort"], rho_speed: float = OPTIMAL_DEFAULTS["rho_speed"],
                 rho_stroke: float = OPTIMAL_DEFAULTS["rho_stroke"], margin: float = OPTIMAL_DEFAULTS["margin"],
                 terminal_rest: bool = OPTIMAL_DEFAULTS["terminal_rest"],
                 max_outer: int = OPTIMAL_DEFAULTS["max_outer"], linear_tol: float = OPTIMAL_DEFAULTS["linear_tol"],
                 max_repair: int = OPTIMAL_DEFAULTS["max_repair"],
                 repair_margin: float = OPTIMAL_DEFAULTS["repair_margin"], w_acc: float = OPTIMAL_DEFAULTS["w_acc"],
                 tol: float = OPTIMAL_DEFAULTS["tol"], max_iter: int = OPTIMAL_DEFAULTS["max_iter"],
                 guesses=OPTIMAL_DEFAULTS["guesses"], warm=None, warm_iter=None,
                 penalty: float = OPTIMAL_DEFAULTS["penalty"],
                 trust_radius=OPTIMAL_DEFAULTS["trust_radius"], elastic: bool = OPTIMAL_DEFAULTS["elastic"],
                 start_iter: int = OPTIMAL_DEFAULTS["start_iter"],
                 accept_fraction: float = OPTIMAL_DEFAULTS["accept_fraction"], fallback: bool = False,
                 solver_options=OPTIMAL_DEFAULTS["solver_options"], time_limit_s=None,
                 max_total_iter: int = OPTIMAL_DEFAULTS["max_total_iter"], time_limit_clock: str = "wall"):
    """Maximise the minimum kappa_inv along ``task`` under hard limits; see the module docstring.

    Parameters
    ----------
    start : State, optional
        Plan the rest of the path from this mid-episode state (default: rest at ``task.start_zeta``).
    dt : float
        [s] the env's control period: the intervals are whole multiples of it (1 ms gives the finer grid
        of the IPOPT reference, whose actions are then for an env at 1 ms).
    n_intervals : int
        Intervals of the NLP (whole control steps each, lengths differing by at most one step; fewer when
        fewer steps are left): 30 for every duration, so that one solver built per process serves every task
        (the interval lengths are parameters); 50 ms on the 1.5 s benchmark tasks.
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
    guesses : tuple of str
        The starts tried after ``warm``, in order: ``"dp"`` (the grid dynamic programme), ``"track"``
        and ``"hold"`` (:func:`planners.optimal_sqp.initial_guess`).
    warm : tuple or Motion, optional
        A first start: ``(xs (N + 1, 6), us (N, 3))`` on this grid, or a motion with ``t, zeta, zetadot``
        (resampled at the nodes), e.g. a policy's rollout or the previous MPC plan.
    warm_iter : int, optional
        IPOPT iterations the ``warm`` start may spend outside ``max_total_iter`` (at most ``start_iter``):
        the starts after it then have the whole budget and find what they find without it (the same
        attempts, to the bit), so a warm start costs no task that the default starts solve; the call may
        then spend ``max_total_iter + warm_iter`` iterations. None (default, and MPC's re-plans): the warm
        start shares ``max_total_iter`` with the starts after it.
    elastic, penalty : bool, float
        Elastic effort limits, and the price of a unit of slack in the NLP's objective (against
        kappa_inv^2 <= 1).
    trust_radius : float or None
        [m] the first trust region of zeta around a linearisation point (halved after a poor linear model,
        doubled after a good one); None: none.
    start_iter : int
        IPOPT iterations one start may use of ``max_total_iter``.
    accept_fraction : float
        A certified plan from a converged solve ends the search over the starts when its min kappa_inv is
        at least this fraction (>= 0) of the task's path-wise bound (``task.branch_bound``; from a mid-path
        state the bound of the rest of the path is at least it); else the next start tries with the
        iterations left. 0 (default): the first certified plan from a converged solve ends the search.
        Measured on the 1000-task test set (docs/planners.md): 0.97 solves the same 981 tasks, 0.0021 more
        rigid on average (32 tasks by more than 1e-3, none less), in about twice the time (median 0.595 s
        against 0.285 s per task).
    fallback : bool
        Also start from the ``ddp-effort`` plan when no start gave a certified plan (off by default: its own
        planning, 1-7 s, is outside the iteration budget; the planner before the third wave did this).
    solver_options : tuple of (str, value)
        Extra IPOPT options (``("ipopt.mu_init", 1e-3)``, ...).
    max_total_iter : int
        IPOPT iterations of the whole call, all solves and starts (400): the deterministic bound on its time.
    time_limit_s : float, optional
        [s] also stop at this time on ``time_limit_clock`` (``"wall"`` or ``"cpu"``, this process's CPU time).
        Not deterministic (the result depends on the machine); used by the IPOPT reference. None: no limit.

    """
    _require_positive(rho_effort=rho_effort, rho_speed=rho_speed, rho_stroke=rho_stroke, margin=margin,
                      linear_tol=linear_tol, repair_margin=repair_margin, w_acc=w_acc, tol=tol, penalty=penalty,
                      start_iter=start_iter)
    if not (isinstance(accept_fraction, (int, float, np.number)) and not isinstance(accept_fraction, bool)
            and np.isfinite(accept_fraction) and accept_fraction >= 0):
        raise ValueError(f"accept_fraction must be a finite number >= 0, got {accept_fraction!r}")
    if trust_radius is not None:
        _require_positive(trust_radius=trust_radius)
    if time_limit_s is not None:
        _require_positive(time_limit_s=time_limit_s)
    if warm_iter is not None and (isinstance(warm_iter, bool) or not isinstance(warm_iter, (int, np.integer))
                                  or warm_iter < 1 or warm is None):
        raise ValueError(f"warm_iter must be None or an integer >= 1 with warm= given, got {warm_iter!r}"
                         f"{'' if warm is not None else ' without warm'}")
    if time_limit_clock not in ("wall", "cpu"):
        raise ValueError(f"time_limit_clock must be 'wall' or 'cpu', got {time_limit_clock!r}")
    if int(max_outer) < 1 or int(max_iter) < 1 or int(max_repair) < 0 or int(n_intervals) < 1 \
            or int(max_total_iter) < 1:
        raise ValueError("max_outer, max_iter, n_intervals and max_total_iter must be integers >= 1, "
                         "max_repair >= 0")
    unknown = [g for g in guesses if g not in GUESSES]
    if unknown or (not guesses and warm is None):
        raise ValueError(f"guesses must be a non-empty tuple of {', '.join(map(repr, GUESSES))} (or warm= given), "
                         f"got {guesses!r}")
    t_start = time.perf_counter()
    clock = time.perf_counter if time_limit_clock == "wall" else time.process_time
    p = robot.params
    state = check_state(robot, task, start, dt)
    t0 = float(state.t)
    S = n_steps(task.duration, dt) - int(round(t0 / dt))
    N = min(int(n_intervals), S)
    counts, h, tp = step_grid(S, N, dt, t0)
    poses = np.concatenate(task.pose(tp), axis=1)                          # (P, 9); past the end: X_end at rest
    grid = dict(counts=counts, h=h, tp=tp, poses=poses, dt=float(dt), t0=t0, sign=task.branch_sign)
    t_build = time.perf_counter()
    nlp = build(p, N, "linear", "ipopt", float(w_acc), float(tol), int(max_iter), tuple(solver_options), True,
                elastic=bool(elastic))
    setup_s = time.perf_counter() - t_build
    budget = Budget(max_total_iter, None if time_limit_s is None else clock() + float(time_limit_s), clock)
    x0 = np.r_[state.zeta, state.zetadot]
    rho = dict(effort=float(rho_effort), speed=float(rho_speed), stroke=float(rho_stroke), margin=float(margin))
    options = dict(max_outer=max_outer, linear_tol=float(linear_tol), max_repair=max_repair,
                   repair_margin=float(repair_margin), terminal_rest=bool(terminal_rest), penalty=float(penalty),
                   trust_radius=trust_radius, trust_min=0.005, trust_max=2.0 * p.zeta_max,
                   accel_box=None)
    starts = ([("warm", warm)] if warm is not None else []) + [(g, None) for g in guesses]
    if fallback:
        starts.append(("ddp-effort", None))
    tries, skipped = [], []
    bound = float(task.branch_bound)      # from a mid-path state the rest of the path's bound is at least it
    warm_spent = 0                         # with warm_iter: the warm start's iterations, outside the budget
    warm_share = int(start_iter) if warm_iter is None else min(int(start_iter), int(warm_iter))
    for name, value in starts:
        if warm_iter is not None:
            budget.limit = int(max_total_iter) + (int(warm_iter) if name == "warm" else warm_spent)
        budget.start_limit = budget.limit
        if budget.out():
            break
        if name == "ddp-effort" and any(tr["scores"].feasible for _, tr in tries):
            break
        if name in ("warm", "ddp-effort"):
            if name == "ddp-effort":
                value = plan("ddp-effort", robot, task, start=state, dt=dt)
            xs, us = _warm_nodes(value, tp[0::2])
            xs = np.concatenate([x0[None], xs[1:]])          # from the start state itself
        else:
            xs, us = initial_guess(robot, task, x0, h, tp, guess=name, dt=dt)
        bounds = np.r_[np.full(3, rho_stroke * p.zeta_max), np.full(3, rho_speed * p.zeta_speed_limit)]
        xs, us, reachable = reachable_guess(robot, poses, x0, xs, us, h, tp, float(margin), bounds=bounds)
        if not reachable:
            skipped.append(name)              # IPOPT cannot start where a chain cannot close (NaN): the next one
            continue
        budget.start_limit = budget.spent + (warm_share if name == "warm" else int(start_iter))   # one start's share
        attempt = sqp_attempt(robot, task, nlp, grid, x0, xs, us, rho=rho, budget=budget, options=options)
        tries.append((name, attempt))
        if name == "warm":
            warm_spent = budget.spent
        # a converged certified plan ends the search when it is near the path-wise bound; a poorer one lets
        # the next start try for more with the iterations left (the best certified attempt is kept)
        if attempt["scores"].feasible and attempt["solved"] and \
                attempt["scores"].min_rigidity >= float(accept_fraction) * bound:
            break
    if not tries:                          # no start reachable: the start state held, judged as it is
        xs, us = initial_guess(robot, task, x0, h, tp, guess="hold", dt=dt)
        tries.append(("hold", _unsolved(robot, task, grid, x0, us, p)))
    best_name, best = tries[0]
    for name, tr in tries:                       # the most rigid certified attempt
        bs = best["scores"]
        if tr["scores"].feasible and (not bs.feasible or tr["scores"].min_rigidity > bs.min_rigidity):
            best_name, best = name, tr
    ok = bool(best["scores"].feasible)
    motion = best["motion"]
    log = [dict(e, attempt=nm) for nm, tr in tries for e in tr["log"]]
    evidence = [dict(start=nm, iterations=tr["nit"], certified=bool(tr["scores"].feasible),
                     solved=bool(tr["solved"]), peak_effort_ratio=float(tr["scores"].peak_effort_ratio),
                     min_rigidity=float(tr["scores"].min_rigidity), elastic_slack=float(tr["slack"]))
                for nm, tr in tries] + [dict(start=nm, skipped="a chain cannot close at its check points")
                                        for nm in skipped]
    settings = dict(n_intervals=int(N), dt=float(dt), rho_effort=rho_effort, rho_speed=rho_speed,
                    rho_stroke=rho_stroke, margin=margin, terminal_rest=bool(terminal_rest), max_outer=int(max_outer),
                    linear_tol=linear_tol, max_repair=int(max_repair), repair_margin=repair_margin, w_acc=w_acc,
                    tol=tol, max_iter=int(max_iter), guesses=list(guesses), warm=warm is not None,
                    warm_iter=None if warm_iter is None else int(warm_iter),
                    penalty=float(penalty), elastic=bool(elastic), trust_radius=trust_radius,
                    start_iter=int(start_iter), accept_fraction=float(accept_fraction), fallback=bool(fallback),
                    max_total_iter=int(max_total_iter),
                    solver_options=dict(solver_options),
                    time_limit_s=time_limit_s, time_limit_clock=time_limit_clock)
    diagnostics = dict(log=log, starts_tried=evidence, final_fractions=best["rho"], used=best_name,
                       attempts=[nm for nm, _ in tries], nlp_setup_time_s=setup_s, timed_out=budget.timed_out,
                       iteration_budget_spent=budget.exhausted, iterations=budget.spent,
                       nlp_setup_time_first_build_s=nlp.setup_time_s,
                       ipopt_time_s=sum(tr["solve_s"] for _, tr in tries),
                       min_rigidity_1ms=float(best["scores"].min_rigidity),
                       epigraph_kappa=float(np.sqrt(max(best["tau"], 0.0))), n_check_points=int(nlp.n_points),
                       branch_bound=float(task.branch_bound), start_time=t0)
    if ok:
        msg = "limits respected at 1 ms"
    else:
        spent = "the iteration budget spent" if budget.exhausted else "every start tried"
        peak = min(e.get("peak_effort_ratio", np.inf) for e in evidence)
        msg = (f"no feasible motion found ({spent}: {', '.join(e['start'] for e in evidence)}; least peak effort "
               f"ratio {peak:.3g} at 1 ms; path-wise bound {task.branch_bound:.3g})")
    return dict(t=motion.t, zeta=motion.zeta, zetadot=motion.zetadot, zetaddot=motion.zetaddot,
                actions=best["actions"], nit=int(budget.spent), success=ok, message=msg,
                planning_time_s=time.perf_counter() - t_start, settings=settings, diagnostics=diagnostics)


def _unsolved(robot, task, grid, x0, us, p):
    """An attempt's dict for a motion no solve started from (scored as it is)."""
    actions, motion = executed(task, x0, us, grid["counts"], grid["dt"], p.zeta_speed_limit, grid["t0"])
    scores = score_motion(robot, task, *motion, disturbance=False, start_time=grid["t0"])
    return dict(actions=actions, motion=motion, scores=scores, log=[], nit=0, solve_s=0.0, tau=0.0, rho={},
                solved=False, slack=np.inf)


def _warm_nodes(warm, tn):
    """``(xs, us)`` at the node times ``tn`` from a warm start: a pair on the grid or a motion to resample."""
    if isinstance(warm, tuple) and len(warm) == 2:
        xs, us = (np.asarray(a, float) for a in warm)
        if xs.shape != (tn.size, 6) or us.shape != (tn.size - 1, 3):
            raise ValueError(f"warm: expected xs ({tn.size}, 6) and us ({tn.size - 1}, 3) on this grid, got "
                             f"{xs.shape} and {us.shape}")
        return xs, us
    return node_motion(np.asarray(warm.t, float), np.asarray(warm.zeta, float), np.asarray(warm.zetadot, float), tn)
