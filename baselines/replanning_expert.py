"""DAgger labels from a fresh plan: the re-planning expert (``dagger(..., expert="replan")``).

The tracking expert of :mod:`baselines.dagger` labels a visited state by steering back to the
demonstration; once the learner is far from it, the way back is not the best motion from where it is. The
re-planning expert asks the planner instead: every ``replan_every`` steps of a learner's episode, the rest of
the path is planned from the visited state (``planners.plan("optimal", robot, task, start=State(t_k, zeta_k,
zetadot_k))``, :data:`planners.FROM_ANY_STATE`), and the steps until the next re-plan are labelled by the
critically damped tracking law of :class:`~baselines.tracking_expert.TrackingExpert` around that fresh plan (at the
re-plan's own step the state is the plan's start, so the label is the plan's first action: the expert's
action at that state). Where no certified plan exists from a visited state (the learner drove where the rest
of the path has no feasible motion) the steps keep the demonstration's label, and the round counts them.

The re-plans of a round are independent: :func:`replan_task` takes one task's visited states (a picklable
:class:`ReplanSpec`) and :func:`replan_episodes` spreads the tasks over processes or Ray
(:func:`baselines.parallel.fan_out`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import planners
from pkm_env import Robot
from pkm_env.errors import InvalidInputError, UnreachableError
from pkm_env.execution import State, step_ends
from pkm_env.tasks import make_task

from .parallel import fan_out
from .tracking_expert import TrackingExpert

__all__ = ["ReplanSpec", "replan_task", "replan_episodes", "episode_labels", "visited_state"]


@dataclass(frozen=True)
class ReplanSpec:
    """One task's re-plans: the planner's inputs for each visited state (picklable, for ``fan_out``).

    ``starts``: ``((k, zeta (3,), zetadot (3,)), ...)`` the step index and the exact state [m], [m/s] there;
    ``options``: the planner's keyword options as sorted ``(name, value)`` pairs.
    """

    task_id: str
    task_seed: int | None
    robot_params: object
    dt: float
    starts: tuple
    planner: str = "optimal"
    options: tuple = ()


def replan_task(spec: ReplanSpec) -> list:
    """Per start of ``spec``: the plan's step ends ``(zeta (S+1, 3), zetadot (S+1, 3))`` from it, or None.

    None where the planner finds no certified motion or the state is not a valid start (an error that
    :func:`pkm_env.execution.check_state` raises).
    """
    robot = Robot(spec.robot_params)
    task = make_task(spec.task_id, seed=spec.task_seed, robot=robot)
    v_max = robot.params.zeta_speed_limit
    out = []
    for k, zeta, zetadot in spec.starts:
        state = State(k * spec.dt, np.asarray(zeta, float), np.asarray(zetadot, float))
        try:
            plan = planners.plan(spec.planner, robot, task, start=state, dt=spec.dt, **dict(spec.options))
        except (InvalidInputError, UnreachableError):
            out.append(None)
            continue
        if not plan.success:
            out.append(None)
            continue
        out.append(step_ends(plan.start.zeta, plan.start.zetadot, plan.actions.astype(np.float64) * v_max, spec.dt))
    return out


def replan_episodes(episodes, robot_params, dt: float, *, planner_options=None, workers: int = 1,
                    ray_address: str | None = None, progress: bool = False, desc: str = "re-plans") -> list:
    """Per episode, :func:`replan_task`'s plans from its visited states, the episodes spread by ``fan_out``.

    ``episodes``: ``[(task_id, task_seed, visited), ...]`` with ``visited`` the ``(k, zeta, zetadot)`` of
    :func:`visited_state`; ``planner_options``: ``optimal``'s keyword options (a dict or None); ``workers``,
    ``ray_address``, ``progress``, ``desc``: :func:`baselines.parallel.fan_out`'s.
    """
    opts = tuple(sorted((planner_options or {}).items()))
    specs = [ReplanSpec(tid, ts, robot_params, dt, tuple((k, tuple(z), tuple(zd)) for k, z, zd in visited),
                        options=opts) for tid, ts, visited in episodes]
    return fan_out(replan_task, specs, workers=workers, ray_address=ray_address, progress=progress, desc=desc)


def visited_state(env) -> tuple:
    """``(k, zeta (3,), zetadot (3,))``: the step index and the exact float64 state of a single env now."""
    core = env.unwrapped._core
    return int(core.step_idx[0]), np.array(core.zeta[0], float), np.array(core.zd[0], float)


def episode_labels(demo: TrackingExpert | None, starts: list, plans: list, obs, *, labeler=None, task=None,
                   fallback=None, tracking: dict | None = None):
    """The labels (n, A) float32 of one episode's ``n`` visited observations ``obs`` (n, D).

    ``starts``: the step indices of the re-plans (ascending); ``plans``: per re-plan the step ends of
    :func:`replan_task` or None (then the demonstration ``demo`` labels those steps; with a demonstration
    the first re-plan is at step 0). In the acceleration mode ``labeler``
    (:class:`~baselines.acceleration_labels.AccelerationLabeler`) and the episode's ``task`` make the labels.
    Without a demonstration (``demo`` None, e.g. a distillation's teacher), ``fallback`` (n, A) labels the
    steps without a fresh plan (before ``starts[0]``, and after a re-plan that found none) and ``tracking``,
    ``dict(dt, tau, zeta_max, v_max)``, sets the tracking law around the fresh plans. Returns ``(labels,
    clipped, replanned)``: the labels, the number of label axes clipped to the admissible interval and the
    number of steps labelled by a fresh plan.
    """
    obs = np.asarray(obs, float)
    n = len(obs)
    if demo is None:
        if fallback is None or tracking is None:
            raise ValueError("episode_labels: without a demonstration give fallback labels and tracking settings")
        fallback = np.asarray(fallback, np.float32)
        if fallback.shape[0] != n:
            raise ValueError(f"episode_labels: fallback has {fallback.shape[0]} rows for {n} observations")
    else:
        if starts and starts[0] != 0:
            raise ValueError(f"episode_labels: with a demonstration the first re-plan is at step 0, got {starts[0]}")
        tracking = dict(dt=demo.dt, tau=demo.tau, zeta_max=demo.zeta_max, v_max=demo.v_max)
    bounds = list(starts) + [n]
    labels = [fallback[:min(starts[0], n) if starts else n]] if demo is None else []
    clipped, replanned = 0, 0
    for j, k0 in enumerate(starts):
        k1 = min(bounds[j + 1], n)
        if k1 <= k0:
            continue
        if plans[j] is None and demo is None:
            labels.append(fallback[k0:k1])
            continue
        expert = demo
        if plans[j] is not None:
            zh, vh = plans[j]
            zref = np.concatenate([np.repeat(zh[:1], k0, axis=0), zh])          # (k0 + S + 1, 3): steps < k0 unused
            vref = np.concatenate([np.repeat(vh[:1], k0, axis=0), vh])
            expert = TrackingExpert(zref, vref, **tracking)
            replanned += k1 - k0
        ks = np.arange(k0, k1)
        if labeler is None:
            labels.append(np.asarray([expert.label(int(k), o) for k, o in zip(ks, obs[k0:k1])], np.float32))
        else:
            lab = expert.acceleration_label(labeler, task, ks, obs[k0:k1])
            labels.append(lab.action.astype(np.float32))
            clipped += int(np.count_nonzero(lab.clipped))
    return np.concatenate(labels), clipped, replanned
