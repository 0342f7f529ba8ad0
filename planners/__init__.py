"""Redundancy-resolution planners of the paper (section 4) behind one interface, scipy-style.

>>> import pkm_env, planners
>>> robot = pkm_env.Robot()
>>> result = planners.plan("ddp", robot, pkm_env.make_task("rotate-singular"))
>>> result.zeta.shape          # (N, 3) at 1 ms

Names (:data:`PLANNERS`): ``truncated`` (SLSQP over zeta at t_i and t_f), ``ikr`` (high-gain inverse
kinematic resolution), ``ddp`` (DDP tracking the IKR reference with an acceleration penalty) and
``ddp-effort`` (the same plus penalties on effort, speed and stroke excess, raised until the limits hold) and
``optimal`` (the largest minimum kappa_inv under the limits as hard constraints, certified at 1 ms; needs
casadi, the extra ``bench``).
"""

from __future__ import annotations

import importlib
import math
import time
from dataclasses import dataclass, field

import numpy as np

from pkm_env.errors import InvalidInputError

__all__ = ["PLANNERS", "PlanResult", "plan"]

#: planner name -> (module, function); every function takes ``(robot, task, **options)``
PLANNERS: dict[str, tuple[str, str]] = {
    "truncated": ("planners.truncated_sqp", "plan_truncated"),
    "ikr": ("planners.ikr", "plan_ikr"),
    "ddp": ("planners.global_opt", "plan_ddp"),
    "ddp-effort": ("planners.global_opt", "plan_ddp_effort"),
    "optimal": ("planners.optimal", "plan_optimal"),
}


@dataclass(frozen=True, eq=False)
class PlanResult:
    """A planned motion of the redundant joints, sampled at 1 ms, and how it was obtained.

    Attributes
    ----------
    planner : str
    t : (N,) ndarray [s], from 0 to the task's duration
    zeta, zetadot, zetaddot : (N, 3) ndarray [m], [m/s], [m/s^2]; zetaddot is constant over each interval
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


def _require_positive(**values) -> None:
    """Raise :class:`InvalidInputError` for any value that is not a finite number > 0."""
    for name, v in values.items():
        if not (isinstance(v, (int, float, np.number)) and math.isfinite(v) and v > 0):
            raise InvalidInputError(f"{name} must be a finite number > 0, got {v!r}")


def get_planner(name: str):
    """The function registered as ``name``; unknown names raise an error listing the valid ones."""
    if name not in PLANNERS:
        raise InvalidInputError(f"unknown planner {name!r}; valid: {', '.join(PLANNERS)}")
    module, func = PLANNERS[name]
    return getattr(importlib.import_module(module), func)


def plan(name: str, robot, task, **options) -> PlanResult:
    """Plan the redundant joints' motion along ``task`` with the planner ``name``.

    Parameters
    ----------
    name : str
        One of :data:`PLANNERS`.
    robot : Robot
    task : Task
    **options
        Keyword options of that planner (see its module); unknown ones raise ``InvalidInputError``.

    Returns
    -------
    PlanResult

    """
    func = get_planner(name)
    import inspect

    allowed = [p for p in inspect.signature(func).parameters if p not in ("robot", "task")]
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise InvalidInputError(f"planner {name!r} got unknown option(s) {', '.join(unknown)}; "
                                f"valid: {', '.join(allowed)}")
    t0 = time.perf_counter()
    out = func(robot, task, **options)
    wall = time.perf_counter() - t0
    arrays = {k: np.asarray(out[k], dtype=float) for k in ("t", "zeta", "zetadot", "zetaddot")}
    for a in arrays.values():
        a.setflags(write=False)
    return PlanResult(planner=name, settings=dict(out.get("settings", {})),
                      planning_time_s=float(max(wall, out.get("planning_time_s", 0.0))),
                      success=bool(out["success"]), message=str(out["message"]), nit=int(out["nit"]),
                      diagnostics=dict(out.get("diagnostics", {})), task_id=task.task_id, seed=task.seed,
                      **arrays)
