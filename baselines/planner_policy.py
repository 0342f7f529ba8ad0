"""Each planner as a policy of the env: plan the episode's task on ``reset(task)``, replay its actions.

The env (``pkm_env/Redundant3PRRR-v0``) takes at each control step ``k`` (``dt``, default 10 ms) the
command ``a_k`` in [-1, 1]^3 and reaches ``zetadot = a_k v_max`` linearly over the step. A plan
(:class:`planners.PlanResult`) is a sequence of such actions at the env's ``dt``, and its motion is the
one the env executes with them (:mod:`pkm_env.execution`): the plain replay (the default) sends
``plan.actions[k]`` at step ``k`` and the env performs, bit for bit, the motion the plan was scored on. A
plan that starts at its own configuration (``truncated``) gives it as :attr:`PlannerPolicy.start_zeta`,
where :func:`baselines.rollout.run_episode` starts the env. ``"mpc"`` runs in closed loop instead: it
re-plans from the measured state every few steps (:class:`planners.mpc.RecedingHorizon`; in the nominal env
the same actions as ``plan("mpc")``). An optional first-order tracking term brings
the env's zeta back onto the plan with the time constant ``tracking_time_s`` (for noisy rollouts, where the
env leaves the plan):

``a_k = [zetadot_p(t_{k+1}) + (zeta_p(t_{k+1}) - zeta_pred) / tracking_time_s] / v_max``, with
``zeta_pred = zeta_k + dt (zetadot_k + zetadot_p(t_{k+1})) / 2`` the zeta the plain replay would reach,

where ``zeta_k`` and ``zetadot_k`` (the previous command) are read from the observation. A time constant
well above ``dt`` keeps the correction smooth: a velocity command that jumps between steps costs, through
the 430 kg drive mass per axis, hundreds of newtons. With noise added
to the executed actions (``pkm demos --noise``) the clean action of this policy is the behaviour-cloning
label: it steers back onto the plan (DART-style demonstrations).

With ``action_mode="acceleration"`` (the env's limit-aware mode) the same target speed ``v`` (the plan's
``zetadot_p(t_{k+1})``, plus the tracking term) is reached by the acceleration ``(v - zetadot_k) / dt``
over the step, i.e. the very motion of the velocity-mode replay, and the action is the inverse of the
env's action map at the observed state (:mod:`baselines.acceleration_labels`): clipped to [-1, 1] where
the plan's acceleration lies outside the admissible interval. ``clipped_history`` holds, per step of the
current episode, how many of the three axes were clipped (``label_clip_share`` their share).
"""

from __future__ import annotations

import json
import time

import numpy as np

import pkm_env
from pkm_env.envs.action_modes import check_action_mode, check_force_margin
from pkm_env.execution import State, step_ends
from planners import CLOSED_LOOP, PLANNERS, closed_loop, get_planner, plan

from .acceleration_labels import AccelerationLabeler

__all__ = ["PlannerPolicy", "planner_spec"]

#: observation indices of zeta / zeta_max and zetadot / v_max (the env's table)
OBS_ZETA = slice(0, 3)
OBS_ZETADOT = slice(3, 6)


def planner_spec(spec) -> tuple[str, dict] | None:
    """``(planner, options)`` of a planner spec ``NAME`` or ``NAME:KEY=VALUE,KEY=VALUE`` (None if not a planner).

    E.g. ``optimal:rho_effort=0.89`` (a planner with its efforts kept below 0.89 of the limits); the values
    are read as JSON (numbers, true/false), else kept as strings.
    """
    name, _, text = str(spec).partition(":")
    if name not in PLANNERS:
        return None
    options = {}
    for item in filter(None, text.split(",")):
        key, eq, value = item.partition("=")
        if not eq or not key.isidentifier():
            raise pkm_env.InvalidInputError(f"planner spec {spec!r}: expected NAME:KEY=VALUE[,KEY=VALUE...], "
                                            f"got {item!r}")
        try:
            options[key] = json.loads(value)
        except json.JSONDecodeError:
            options[key] = value
    return name, options


class PlannerPolicy:
    """A planner (``truncated``, ``ikr``, ``ddp``, ``ddp-effort``) as a policy.

    Parameters
    ----------
    planner : str
        A name of :data:`planners.PLANNERS`.
    robot : pkm_env.Robot, optional
        Default: the prototype.
    dt : float
        [s] control period of the env (default 0.01).
    tracking_time_s : float or None
        [s] time constant of the tracking term (None: pure replay). Must exceed ``dt``.
    action_mode : {"velocity", "acceleration"}
        The env's action mode the commands are meant for (see the module docstring).
    force_margin : float, optional
        The env's ``force_margin`` (acceleration mode; None: the env's default), for the labels.
    **options
        Planner options, passed to :func:`planners.plan`.

    Attributes
    ----------
    plan_result : PlanResult or None
        The plan of the current episode.
    planning_time_s : float
        Its planning time (0 before the first reset). The plan of the last task is kept: a reset onto the
        same task replays it without planning again (``planning_time_s`` still reports its planning time).
    clipped_history : list of int
        ``action_mode="acceleration"``: per step of the episode, the number of axes (0-3) whose planned
        acceleration lay outside the admissible interval (always 0 in velocity mode: the speed clip there
        is the plan exceeding the speed limit, not counted).

    """

    def __init__(self, planner: str, *, robot=None, dt: float = 0.01, tracking_time_s: float | None = None,
                 action_mode: str = "velocity", force_margin: float | None = None, **options):
        get_planner(planner)                       # unknown names raise here, listing the valid ones
        if tracking_time_s is not None and not (np.isfinite(tracking_time_s) and tracking_time_s > dt):
            raise pkm_env.InvalidInputError(f"tracking_time_s must be None or a number > dt = {dt} s, "
                                            f"got {tracking_time_s!r}")
        self.planner = planner
        self.name = planner
        self.robot = robot or pkm_env.Robot()
        self.dt = float(dt)
        self.tracking_time_s = tracking_time_s
        self.options = options
        self.action_mode = check_action_mode(action_mode)
        self.force_margin = check_force_margin(force_margin, self.action_mode)
        self._labeler = AccelerationLabeler(self.robot.params, self.dt, self.force_margin) \
            if action_mode == "acceleration" else None
        self._task = None
        self.clipped_history: list = []
        self.vmax = self.robot.params.zeta_speed_limit
        self.zmax = self.robot.params.zeta_max
        self.plan_result = None
        self.planning_time_s = 0.0
        self._k = 0
        self._cache_key = None
        self.controller = None              # "mpc": its closed-loop controller (planners.mpc.RecedingHorizon)
        self._state = None

    def reset(self, task) -> None:
        """Plan ``task`` (a :class:`pkm_env.tasks.Task`) and rewind to its first step.

        ``"mpc"`` (:data:`planners.CLOSED_LOOP`) does not plan here: its controller
        (:class:`planners.mpc.RecedingHorizon`) plans at the first step and re-plans from the measured state in
        closed loop (:meth:`predict`).
        """
        self._task, self._k, self.clipped_history = task, 0, []
        if self.planner in CLOSED_LOOP:
            self.controller = closed_loop(self.planner, self.robot, task, self.dt, **self.options)
            self._state = State(0.0, np.array(task.start_zeta, float), np.zeros(3))
            self.planning_time_s = 0.0
            return
        key = (task.task_id, task.seed, task.duration, tuple(task.X_start), tuple(task.X_end))
        if self._cache_key != key:       # the same task again (e.g. noisy copies of a demonstration): no replan
            self.plan_result = plan(self.planner, self.robot, task, dt=self.dt, **self.options)
            self._cache_key = key
        self.planning_time_s = self.plan_result.planning_time_s

    @property
    def start_zeta(self):
        """(3,) [m] where the current plan starts (the env's start unless the planner picks its own), or None."""
        return None if self.plan_result is None or self.controller is not None else self.plan_result.start.zeta

    def _closed_loop(self, obs) -> np.ndarray:
        """``"mpc"``: the controller's action from the measured state (the observation's zeta and zetadot).

        The observation holds them in float32; where it agrees with the state the policy's own commands
        predict (to float32 resolution), the prediction is used (the nominal env: the same numbers as
        ``plan("mpc")``); where it does not (noise, another robot), the observation.
        """
        obs = np.asarray(obs, dtype=float)
        if self.action_mode != "velocity":
            raise pkm_env.InvalidInputError("the mpc policy commands the env's velocity mode")
        measured_z, measured_v = obs[OBS_ZETA] * self.zmax, obs[OBS_ZETADOT] * self.vmax
        st = self._state
        if not (np.allclose(measured_z, st.zeta, rtol=0, atol=2e-7 * self.zmax)
                and np.allclose(measured_v, st.zetadot, rtol=0, atol=2e-7 * self.vmax)):
            st = State(st.t, measured_z, measured_v)
        t0 = time.perf_counter()
        a = self.controller.action(self._k, st)
        self.planning_time_s += time.perf_counter() - t0
        z, zd = step_ends(st.zeta, st.zetadot, np.clip(a.astype(np.float64), -1.0, 1.0)[None] * self.vmax, self.dt)
        self._k += 1
        self._state = State(self._k * self.dt, z[-1], zd[-1])
        self.clipped_history.append(0)
        return a

    @property
    def label_clip_share(self) -> float:
        """Share of the axis-steps of the current episode whose label was clipped (0 before any step)."""
        n = len(self.clipped_history)
        return float(sum(self.clipped_history)) / (3 * n) if n else 0.0

    def _at(self, t: float):
        p = self.plan_result
        zeta = np.array([np.interp(t, p.t, p.zeta[:, i]) for i in range(3)])
        zd = np.array([np.interp(t, p.t, p.zetadot[:, i]) for i in range(3)])
        return zeta, zd

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        """The command for the current step (SB3 signature); ``obs`` (32,) the env's observation.

        Returns ``(action (3,) float32 in [-1, 1], None)``. Advances the internal step counter.
        """
        if self.controller is not None:
            return self._closed_loop(obs), None
        if self.plan_result is None:
            raise RuntimeError("PlannerPolicy.predict before reset(task): the policy has no plan")
        if self._labeler is None and self.tracking_time_s is None:     # the plain replay: the plan's own actions
            k = min(self._k, len(self.plan_result.actions) - 1)
            self.clipped_history.append(0)
            self._k += 1
            return np.array(self.plan_result.actions[k], dtype=np.float32), None
        obs = np.asarray(obs, dtype=float)
        t1 = (self._k + 1) * self.dt
        zeta_p, zd_p = self._at(t1)
        zeta_k = obs[OBS_ZETA] * self.zmax
        zd_k = obs[OBS_ZETADOT] * self.vmax
        v = zd_p
        if self.tracking_time_s is not None:
            pred = zeta_k + 0.5 * self.dt * (zd_k + zd_p)
            v = zd_p + (zeta_p - pred) / self.tracking_time_s
        if self._labeler is not None:
            label = self._labeler.label((v - zd_k) / self.dt, self._task, self._k, zeta_k, zd_k)
            self.clipped_history.append(int(np.count_nonzero(label.clipped)))
            self._k += 1
            return label.action.astype(np.float32), None
        self.clipped_history.append(0)
        self._k += 1
        return np.clip(v / self.vmax, -1.0, 1.0).astype(np.float32), None

    def __repr__(self) -> str:
        return (f"PlannerPolicy({self.planner!r}, tracking_time_s={self.tracking_time_s}, "
                f"action_mode={self.action_mode!r})")
