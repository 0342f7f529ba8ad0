"""Redundancy-resolution planners of the paper (section 4) behind one interface, scipy-style.

>>> import pkm_env, planners
>>> robot = pkm_env.Robot()
>>> result = planners.plan("ddp", robot, pkm_env.make_task("rotate-singular"))
>>> result.zeta.shape          # (N, 3) at 1 ms

Names (:data:`PLANNERS`): ``truncated`` (SLSQP over zeta at t_i and t_f), ``ikr`` (high-gain inverse
kinematic resolution), ``ddp`` (DDP tracking the IKR reference with an acceleration penalty) and
``ddp-effort`` (the same plus penalties on effort, speed and stroke excess, raised until the limits hold),
``optimal`` (the largest minimum kappa_inv under the limits as hard constraints, certified at 1 ms; needs
casadi, the extra ``bench``) and ``mpc`` (``optimal`` re-planned in closed loop every few control steps).

**One judge.** A plan is a sequence of the env's velocity-mode actions (:mod:`pkm_env.execution`): whatever
a planner computes, :func:`plan` returns its actions at the env's control period ``dt`` and the motion the
env executes with them, sampled at 1 ms. That motion is what :func:`pkm_env.scores.score_motion` scores
(``pkm evaluate --planner``) and what the env replays, so both judge the same motion.

**From any state.** ``plan(..., start=State(t, zeta, zetadot))`` plans the rest of the path from a state
reached mid-episode (``optimal``, ``ddp-effort`` and ``mpc``); the result then runs from ``start.t``.
"""

from __future__ import annotations

import importlib
import inspect
import math
import time
from dataclasses import dataclass, field

import numpy as np

from pkm_env.errors import InvalidInputError
from pkm_env.execution import Motion, State, actions_for, check_dt, check_state, execute

__all__ = ["PLANNERS", "PlanResult", "State", "plan", "DEFAULT_DT", "FROM_ANY_STATE", "CLOSED_LOOP", "closed_loop"]

#: [s] the env's default control period: plans are sequences of its actions
DEFAULT_DT = 0.01
#: planners that plan from a mid-episode state (``start=``)
FROM_ANY_STATE = ("optimal", "ddp-effort", "mpc")

#: planner name -> (module, function); every function takes ``(robot, task, **options)``
PLANNERS: dict[str, tuple[str, str]] = {
    "truncated": ("planners.truncated_sqp", "plan_truncated"),
    "ikr": ("planners.ikr", "plan_ikr"),
    "ddp": ("planners.global_opt", "plan_ddp"),
    "ddp-effort": ("planners.global_opt", "plan_ddp_effort"),
    "optimal": ("planners.optimal", "plan_optimal"),
    "mpc": ("planners.mpc", "plan_mpc"),
}


@dataclass(frozen=True, eq=False)
class PlanResult:
    """A plan: the env actions of a planner and the motion they execute, sampled at 1 ms.

    Attributes
    ----------
    planner : str
    t : (N,) ndarray [s], from ``start.t`` (0 for a whole task) to the task's duration
    zeta, zetadot, zetaddot : (N, 3) ndarray [m], [m/s], [m/s^2]; the motion the env executes with
        ``actions`` (zetaddot constant over each control step)
    settings : dict
        The options used (defaults filled in).
    planning_time_s : float
        Wall time of the planner, references and outer loops included.
    success : bool
    message : str
    nit : int
        Iterations of the solver (Heun steps for ``ikr``).
    diagnostics : dict
        Solver-specific numbers (final cost, stopping reason, ...).
    task_id : str
    seed : int or None
    actions : (S, 3) float32 ndarray
        The env's velocity-mode actions, one per control step from ``start.t`` to the end of the path.
    dt : float
        [s] the control period of ``actions``.
    start : State
        Where the plan starts (rest at ``task.start_zeta`` unless given; ``truncated`` picks its own zeta).
    native : Motion or None
        The planner's own 1 ms motion before it became env actions (what the paper's method computes,
        e.g. the high-gain IKR above the speed limit, which no velocity command can exceed); None for a
        planner that plans in env actions (``optimal``, ``mpc``).

    """

    planner: str
    t: np.ndarray
    zeta: np.ndarray
    zetadot: np.ndarray
    zetaddot: np.ndarray
    settings: dict
    planning_time_s: float
    success: bool
    message: str
    nit: int
    diagnostics: dict = field(default_factory=dict)
    task_id: str = ""
    seed: int | None = None
    actions: np.ndarray | None = None
    dt: float = DEFAULT_DT
    start: State | None = None
    native: Motion | None = None


def _require_positive(**values) -> None:
    """Raise :class:`InvalidInputError` for any value that is not a finite number > 0."""
    for name, v in values.items():
        if not (isinstance(v, (int, float, np.number)) and math.isfinite(v) and v > 0):
            raise InvalidInputError(f"{name} must be a finite number > 0, got {v!r}")


#: planners that also run in closed loop, as a controller re-planning from the measured state:
#: name -> (module, class); the class takes ``(robot, task, dt, **options)`` and has ``action(k, state)``
CLOSED_LOOP: dict[str, tuple[str, str]] = {"mpc": ("planners.mpc", "RecedingHorizon")}


def closed_loop(name: str, robot, task, dt: float = DEFAULT_DT, **options):
    """The closed-loop controller of planner ``name`` (one of :data:`CLOSED_LOOP`) for ``task``."""
    if name not in CLOSED_LOOP:
        raise InvalidInputError(f"planner {name!r} has no closed-loop controller; those that do: "
                                f"{', '.join(CLOSED_LOOP)}")
    module, cls = CLOSED_LOOP[name]
    return getattr(importlib.import_module(module), cls)(robot, task, check_dt(dt)[0], **options)


def get_planner(name: str):
    """The function registered as ``name``; unknown names raise an error listing the valid ones."""
    if name not in PLANNERS:
        raise InvalidInputError(f"unknown planner {name!r}; valid: {', '.join(PLANNERS)}")
    module, func = PLANNERS[name]
    return getattr(importlib.import_module(module), func)


def plan(name: str, robot, task, *, start: State | None = None, dt: float = DEFAULT_DT, **options) -> PlanResult:
    """Plan the redundant joints' motion along ``task`` with the planner ``name``, as env actions.

    Parameters
    ----------
    name : str
        One of :data:`PLANNERS`.
    robot : Robot
    task : Task
    start : State, optional
        Plan the rest of the path from this state (planners of :data:`FROM_ANY_STATE`); default: from rest
        at ``task.start_zeta``. Outside the stroke, over the speed limit, unreachable or not at a step
        boundary before the end of the path, it raises an error that names it.
    dt : float
        [s] the env's control period the actions are for (default 10 ms).
    **options
        Keyword options of that planner (see its module); unknown ones raise ``InvalidInputError``.

    Returns
    -------
    PlanResult
        The planner's actions and the motion the env executes with them (module docstring).

    """
    func = get_planner(name)
    dt = check_dt(dt)[0]
    allowed = [p for p in inspect.signature(func).parameters if p not in ("robot", "task", "start", "dt")]
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise InvalidInputError(f"planner {name!r} got unknown option(s) {', '.join(unknown)}; "
                                f"valid: {', '.join(allowed)}")
    if start is not None and name not in FROM_ANY_STATE:
        raise InvalidInputError(f"planner {name!r} plans from rest at the task's start only; start= is taken by "
                                f"{', '.join(FROM_ANY_STATE)}")
    state = check_state(robot, task, start, dt)
    t0 = time.perf_counter()
    with single_threaded():
        out = func(robot, task, **({"start": state, "dt": dt} if name in FROM_ANY_STATE else {}), **options)
        begin = out.get("start") or state
        begin = State(float(begin.t), np.array(begin.zeta, float), np.array(begin.zetadot, float))
        v_max = robot.params.zeta_speed_limit
        actions, native = out.get("actions"), None
        if actions is None:              # a planner of its own motion: the env actions that replay it
            native = Motion(*(np.asarray(out[k], dtype=float) for k in ("t", "zeta", "zetadot", "zetaddot")))
            for a in native:
                a.setflags(write=False)
            actions = actions_for(native.t, native.zeta, native.zetadot, dt, v_max, t0=begin.t, zeta0=begin.zeta,
                                  zetadot0=begin.zetadot)
        actions = np.asarray(actions, dtype=np.float32)
        motion = execute(task, actions, dt, v_max, t0=begin.t, zeta0=begin.zeta, zetadot0=begin.zetadot)
    wall = time.perf_counter() - t0
    arrays = dict(zip(("t", "zeta", "zetadot", "zetaddot"), motion))
    for a in (*arrays.values(), actions):
        a.setflags(write=False)
    return PlanResult(planner=name, settings=dict(out.get("settings", {})),
                      planning_time_s=float(max(wall, out.get("planning_time_s", 0.0))),
                      success=bool(out["success"]), message=str(out["message"]), nit=int(out["nit"]),
                      diagnostics=dict(out.get("diagnostics", {})), task_id=task.task_id, seed=task.seed,
                      actions=actions, dt=dt, start=begin, native=native, **arrays)


def single_threaded():
    """A context in which the numeric libraries (BLAS, OpenMP) use one thread (``threadpoolctl``).

    A planner's arithmetic then does not depend on the thread count of the process it runs in (a Ray
    worker sets ``OMP_NUM_THREADS=1``, a plain process uses every core): the same plan, bit for bit, serially,
    with ``--workers`` and on Ray.
    """
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1)
