"""``mpc``: the ``optimal`` planner in closed loop, re-planning the rest of the path every few control steps.

:class:`RecedingHorizon` is the controller: at the first step it plans the whole path with ``optimal``;
every ``replan_every`` steps it plans the rest of the path again from the state reached
(``plan_optimal(start=State(...))``), warm-started from the shifted previous plan, and switches to the new
plan only if it is certified (feasible to the end of the path from that state) and keeps at least the
previous plan's remaining minimum rigidity; otherwise the previous plan, certified to the end, goes on.
So the executed motion keeps every limit whenever the first plan did, and its minimum rigidity is at
least the first plan's. With fewer than ``min_steps`` steps left it stops re-planning (the certified plan
runs out). A failed first plan is replaced by the first certified re-plan. Where an uncertified plan has
left the stroke or the reach (the env ends the episode there) no re-plan starts, and the plan goes on.

:func:`plan_mpc` (``PLANNERS["mpc"]``) runs the controller against the env's own model of the motion
(:mod:`pkm_env.execution`): in the nominal env the states it re-plans from are the states the env
reaches, so the env's closed-loop rollout (:class:`baselines.planner_policy.PlannerPolicy` with
``"mpc"``, which re-plans from the measured state) performs the same motion, bit for bit.
"""

from __future__ import annotations

import time

import numpy as np

from pkm_env.errors import InvalidInputError, UnreachableError
from pkm_env.execution import State, check_state, execute, n_steps, step_ends
from pkm_env.scores import score_motion

from .optimal import OPTIMAL_DEFAULTS, plan_optimal

__all__ = ["plan_mpc", "RecedingHorizon", "MPC_DEFAULTS"]

MPC_DEFAULTS = {"replan_every": 10, "min_steps": 30, "replan_iter": 100}


class RecedingHorizon:
    """The ``mpc`` controller for one task (see the module docstring).

    Parameters
    ----------
    robot : Robot
    task : Task
    dt : float
        [s] the env's control period.
    replan_every : int
        Control steps between re-plans.
    min_steps : int
        No re-plan with fewer steps than this left.
    replan_iter : int
        IPOPT iterations of one re-plan (``max_total_iter`` of ``optimal``; the first plan has ``optimal``'s).
    **options
        Options of :func:`planners.optimal.plan_optimal` for every plan.

    Attributes
    ----------
    plans, replans_accepted, planning_time_s, nit : int, int, float, int
        Plans made (the first included), re-plans that replaced the current plan, their wall time and
        IPOPT iterations.

    """

    def __init__(self, robot, task, dt: float = 0.01, *, replan_every: int = MPC_DEFAULTS["replan_every"],
                 min_steps: int = MPC_DEFAULTS["min_steps"], replan_iter: int = MPC_DEFAULTS["replan_iter"],
                 **options):
        if int(replan_every) < 1 or int(min_steps) < 1 or int(replan_iter) < 1:
            raise ValueError("replan_every, min_steps and replan_iter must be integers >= 1")
        self.robot, self.task, self.dt = robot, task, float(dt)
        self.replan_every, self.min_steps, self.replan_iter = int(replan_every), int(min_steps), int(replan_iter)
        self.options = options
        self.steps = n_steps(task.duration, dt)
        self.current = None            # (k0, plan dict, its scores' min rigidity over its remainder)
        self.plans = self.replans_accepted = self.nit = 0
        self.planning_time_s = 0.0
        self.log = []

    def _plan(self, k: int, state: State, first: bool):
        opts = dict(self.options)
        if not first:
            opts["max_total_iter"] = self.replan_iter
            opts["warm"] = _Remainder(self.current[1], state.t)
        t0 = time.perf_counter()
        out = plan_optimal(self.robot, self.task, start=state, dt=self.dt, **opts)
        self.planning_time_s += time.perf_counter() - t0
        self.plans += 1
        self.nit += int(out["nit"])
        return out

    def _can_start(self, state: State) -> bool:
        """Whether a re-plan can start from ``state`` (else it is logged as skipped).

        An uncertified plan may leave the stroke or the reach (where the env ends the episode); from there
        no plan can start, and the current plan goes on.
        """
        try:
            check_state(self.robot, self.task, state, self.dt)
        except (InvalidInputError, UnreachableError) as err:
            self.log.append(dict(step=int(round(state.t / self.dt)), accepted=False, success=False, nit=0,
                                 skipped=str(err)))
            return False
        return True

    def action(self, k: int, state: State) -> np.ndarray:
        """The float32 action (3,) of step ``k`` from ``state`` (the env's state at ``k dt``)."""
        if self.current is None:
            out = self._plan(k, state, True)
            self.current = (k, out, out["diagnostics"]["min_rigidity_1ms"] if out["success"] else -1.0)
            self.log.append(dict(step=k, accepted=True, success=bool(out["success"]), nit=int(out["nit"])))
        elif (k - self.current[0]) % self.replan_every == 0 and self.steps - k >= self.min_steps \
                and self._can_start(state):
            out = self._plan(k, state, False)
            k0, prev, prev_kmin = self.current
            rest = _rest_min_rigidity(self.robot, self.task, prev, k - k0, self.dt) if prev["success"] else -1.0
            new_kmin = out["diagnostics"]["min_rigidity_1ms"] if out["success"] else -1.0
            take = out["success"] and new_kmin >= rest - 1e-12
            if take:
                self.current = (k, out, new_kmin)
                self.replans_accepted += 1
            self.log.append(dict(step=k, accepted=bool(take), success=bool(out["success"]), nit=int(out["nit"]),
                                 min_rigidity=float(new_kmin), previous_rest=float(rest)))
        k0, plan, _ = self.current
        actions = plan["actions"]
        return np.asarray(actions[min(k - k0, len(actions) - 1)], np.float32)


class _Remainder:
    """The motion of a plan dict from ``t0`` on (a warm start for the next plan: ``t, zeta, zetadot``)."""

    def __init__(self, plan: dict, t0: float):
        keep = plan["t"] >= t0 - 1e-9
        self.t, self.zeta, self.zetadot = plan["t"][keep], plan["zeta"][keep], plan["zetadot"][keep]


def _rest_min_rigidity(robot, task, plan: dict, k: int, dt: float) -> float:
    """The minimum kappa_inv of a plan dict's executed motion from its step ``k`` on."""
    t0 = plan["t"][0] + k * dt
    keep = plan["t"] >= t0 - 1e-9
    s = score_motion(robot, task, plan["t"][keep], plan["zeta"][keep], plan["zetadot"][keep], plan["zetaddot"][keep],
                     disturbance=False, start_time=float(plan["t"][keep][0]))
    return float(s.min_rigidity)


def plan_mpc(robot, task, *, start=None, dt: float = 0.01, replan_every: int = MPC_DEFAULTS["replan_every"],
             min_steps: int = MPC_DEFAULTS["min_steps"], replan_iter: int = MPC_DEFAULTS["replan_iter"],
             max_total_iter: int = OPTIMAL_DEFAULTS["max_total_iter"], guesses=OPTIMAL_DEFAULTS["guesses"]):
    """Run :class:`RecedingHorizon` on the env's model of the motion from ``start``; returns its actions.

    Parameters
    ----------
    start : State, optional
        The state to start from (default: rest at ``task.start_zeta``).
    replan_every, min_steps, replan_iter : int
        See :class:`RecedingHorizon`.
    max_total_iter : int
        IPOPT iterations of the first plan (``optimal``'s budget).
    guesses : tuple of str
        ``optimal``'s starts of every plan (after the warm start of a re-plan).

    """
    t0 = time.perf_counter()
    state = start_state = check_state(robot, task, start, dt)
    ctrl = RecedingHorizon(robot, task, dt, replan_every=replan_every, min_steps=min_steps, replan_iter=replan_iter,
                           max_total_iter=max_total_iter, guesses=tuple(guesses))
    k_start = int(round(state.t / dt))
    v_max = robot.params.zeta_speed_limit
    actions = []
    for k in range(k_start, ctrl.steps):
        a = ctrl.action(k, state)
        actions.append(a)
        z, zd = step_ends(state.zeta, state.zetadot, np.clip(a.astype(np.float64), -1.0, 1.0)[None] * v_max, dt)
        state = State((k + 1) * dt, z[-1], zd[-1])
    first = ctrl.log[0]
    actions = np.array(actions, np.float32)
    motion = execute(task, actions, dt, v_max, t0=float(k_start * dt), zeta0=start_state.zeta,
                     zetadot0=start_state.zetadot)
    ok = bool(score_motion(robot, task, *motion, disturbance=False, start_time=float(k_start * dt)).feasible)
    settings = dict(replan_every=replan_every, min_steps=min_steps, replan_iter=replan_iter,
                    max_total_iter=max_total_iter, guesses=list(guesses), dt=float(dt))
    diagnostics = dict(plans=ctrl.plans, replans_accepted=ctrl.replans_accepted, log=ctrl.log,
                       first_plan_success=bool(first["success"]), optimal_time_s=ctrl.planning_time_s)
    msg = "limits respected at 1 ms" if ok else "no feasible motion found by any plan"
    return dict(actions=actions, nit=ctrl.nit, success=ok, message=msg,
                planning_time_s=time.perf_counter() - t0, settings=settings, diagnostics=diagnostics)
