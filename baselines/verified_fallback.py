"""A verified-fallback policy: the network proposes a plan, the model verifies it, a verified plan always runs.

After Hose, Koehler, Zeilinger and Trimpe (2025, approximate MPC with safety augmentation). A plan is a
sequence of env actions (in the env's ``action_mode``) from a step ``k0`` to the end of the path, together
with what the env will do with it: :class:`VerifiedFallback` keeps a copy of the env
(:class:`pkm_env.envs.Redundant3PRRR`, built from the policy's ``env_kwargs``) as its model and

- **proposes** by rolling the wrapped network out in the model from the current state to the end of the
  path (episodes are 100-300 steps; a model step costs ~0.1 ms), recording its actions;
- **verifies** the rollout with the env's own checks, the SPEC section 6 limits at the 1 ms sub-samples:
  no termination (stroke, reach), peak effort ratio of the six actuators <= ``effort_margin``, zeta and
  theta speeds, no sign change of ``det(A_hat)``, on the running scores of the rollout's steps (the
  scores the env reports, reset at the rollout's start so they judge the remainder only). A plan runs to
  the path's end, so no terminal set is needed: the shifted remainder of a verified plan is verified too
  and can always be continued;
- **executes** the current plan's action of the step. The env is deterministic (no disturbance in its
  steps), so the executed motion is the verified one, bit for bit; every observation the env returns is
  compared with the plan's prediction (an :class:`EnvMismatchError` if they differ: the policy must run in
  the env its ``env_kwargs`` describe).

**The first plan** (``reset(task)``): the network's rollout from the start, accepted without planning if it
verifies and its minimum rigidity is at least ``accept_fraction`` times the task's ``branch_bound`` (the
grid bound of SPEC section 5). Otherwise each planner of ``planners`` in turn (:data:`planners.PLANNERS`,
from the task's start) until one verifies, its plan replayed as env actions: ``velocity`` mode sends the
plan's own actions (:attr:`planners.PlanResult.actions`, as :class:`baselines.planner_policy.PlannerPolicy`),
``acceleration`` mode the action that selects the planned step acceleration inside the admissible
interval (:func:`action_for_acceleration`). The first plan is the more rigid of the verified network
rollout and the verified planner plan. If nothing verifies, the least violating complete candidate runs
(its steps are counted as ``unverified_steps``) and proposals go on: the guarantee starts with the first
verified plan.

**Later proposals.** While the current plan is the network's own rollout, the network's proposal from the
next state is that plan's remainder (a deterministic policy of the observation, and the same model), so it
is not recomputed. On any other plan the network proposes every ``propose_every`` steps, and a proposal
replaces the current plan only if it verifies and its minimum rigidity over the remaining steps is not
below the current plan's remainder's; so the episode's minimum rigidity is at least the first verified
plan's. When a proposal fails, the shifted previous plan continues: a *fallback step*. ``fallback_share``
(steps whose command came from a plan other than the network's own proposal, over the episode's steps)
is the override rate SPEC section 8 asks for.

Compute (planning, rollouts, verification) is spent in ``reset`` and ``predict``, so the evaluation's
``compute_s`` counts it. :meth:`VerifiedFallback.episode_report` gives the episode's counters; a folder
with ``meta.json`` ``"kind": "verified_fallback"`` (:func:`save_fallback_policy`) is loaded by
:func:`baselines.policies.load_policy`, and ``fallback:FOLDER`` names the wrapper around a policy folder in
``training.evaluate`` and ``pkm evaluate --planner``.
"""

from __future__ import annotations

import math
import time

import numpy as np

from pkm_env.envs import Redundant3PRRR
from pkm_env.envs.action_modes import AccelerationMode
from pkm_env.errors import InvalidInputError
from pkm_env.evaluator import quintic_path
from planners import plan

from .fallback_plan import (
    FALLBACK_KIND,
    FALLBACK_PREFIX,
    EnvMismatchError,
    FallbackConfig,
    Plan,
    action_for_acceleration,
    save_fallback_policy,
)
from .shield import LookaheadShield

__all__ = ["FallbackConfig", "Plan", "VerifiedFallback", "EnvMismatchError", "action_for_acceleration",
           "save_fallback_policy", "FALLBACK_KIND", "FALLBACK_PREFIX"]

#: env keyword arguments the model takes from the policy's ``env_kwargs`` (the rest only score or render)
_MODEL_KWARGS = ("robot_params", "dt", "rigidity_threshold", "reward_weights", "action_mode", "observation",
                 "force_margin")
#: the running scores of the env state, at their neutral values (a rollout judges its own steps only)
_NEUTRAL = {"s_peak": 0.0, "s_kmin": math.inf, "s_ksum": 0.0, "s_count": 0, "s_stroke": True, "s_speed": True,
            "s_cross": False, "s_reach": True}


class VerifiedFallback:
    """``policy``'s commands, executed only as steps of a plan the model verified (see the module docstring).

    Parameters
    ----------
    policy : object with ``predict(obs, deterministic=True) -> (action, state)``
        The proposal network: a deterministic function of the observation (a saved policy folder's
        policy); attributes the wrapper lacks (``meta``, spaces) are read through to it.
    config : FallbackConfig or dict, optional
    env_kwargs : dict, optional
        The env settings the policy runs in (default: ``policy.meta["env_kwargs"]``); the model uses
        ``robot_params``, ``dt``, ``rigidity_threshold``, ``reward_weights``, ``action_mode``, ``observation``
        and ``force_margin``.

    Attributes
    ----------
    strict : bool
        True (default): an env observation other than the model's raises :class:`EnvMismatchError` (a
        misconfigured env). False: the wrapper runs open loop on its model where they differ (an env with a
        model error, ``training.evaluate --suite robust``): it keeps its verified plan, and its network's
        proposals start from the model's observation.
    plans : list of Plan
        The plans that ran in the current episode, in order (the first plan and each accepted proposal).
    executed : list of (int, bool)
        Per executed step: the index in ``plans`` of its plan (-1: the network live, no plan) and whether
        that plan was verified.
    steps, fallback_steps, unverified_steps : int
        Totals since construction (``fallback_steps / steps`` is the suite's fallback share).

    """

    def __init__(self, policy, config: FallbackConfig | dict | None = None, env_kwargs: dict | None = None):
        if isinstance(policy, (LookaheadShield, VerifiedFallback)):
            raise InvalidInputError(f"VerifiedFallback: the proposal policy must be a function of the observation; "
                                    f"{type(policy).__name__} keeps a per-episode state (wrap its base policy)")
        self.policy = policy
        self.config = config if isinstance(config, FallbackConfig) else FallbackConfig(**(config or {}))
        if env_kwargs is None:
            env_kwargs = (getattr(policy, "meta", None) or {}).get("env_kwargs") or {}
        kw = {k: v for k, v in dict(env_kwargs).items() if k in _MODEL_KWARGS}
        self._model = Redundant3PRRR(task="rotate-singular", episode_scores="fast", task_bank=0, **kw)
        self.action_mode = self._model.action_mode
        self.dt = float(self._model.dt)
        self.robot = self._model.robot
        self._accel = AccelerationMode(self.robot.params, self.dt, self._model.force_margin) \
            if self.action_mode == "acceleration" else None
        K = int(round(self.dt / 1e-3))
        self._s = np.concatenate([[0.0], np.arange(1, K + 1) * 1e-3])
        self._s[-1] = self.dt
        self.name = f"fallback:{getattr(policy, 'name', type(policy).__name__)}"
        self.task = None
        self.strict = True
        self.steps = self.fallback_steps = self.unverified_steps = 0
        self._reset_episode()

    def __getattr__(self, name):
        if name == "policy":
            raise AttributeError(name)
        return getattr(self.policy, name)

    # ------------------------------------------------------------------ episode
    def _reset_episode(self):
        self.plans, self.executed = [], []
        self._current, self._k, self._last_proposal = None, 0, 0
        self._stats = {"verifications": 0, "proposals": 0, "proposals_accepted": 0, "planner_calls": 0,
                       "planner_failures": 0, "planner_time_s": 0.0, "rollout_steps": 0, "first_plan": "none",
                       "fallback_steps": 0, "unverified_steps": 0}
        self._time = 0.0

    def reset(self, task) -> None:
        """Start an episode of ``task`` (a :class:`pkm_env.tasks.Task`): choose the first plan."""
        t0 = time.perf_counter()
        self._reset_episode()
        self.task = task
        obs, _ = self._model.reset(seed=0, options={"task": task})
        self._n_steps = int(math.ceil(task.duration / self.dt - 1e-9))
        self._state, self._obs, self._state_k, self._pending = self._model.get_state(), obs, 0, []
        if hasattr(self.policy, "reset"):
            self.policy.reset(task)
        net = self._rollout("network", self._network_action)
        if net.verified and net.scores["min_rigidity"] >= self.config.accept_fraction * task.branch_bound:
            best = net
        else:
            cands = [net]
            for name in self.config.planners:
                p = self._planner_plan(name, task)
                if p is not None:
                    cands.append(p)
                    if p.verified:
                        break
            verified = [c for c in cands if c.verified]
            if verified:
                best = max(verified, key=lambda c: c.scores["min_rigidity"])
            else:
                complete = [c for c in cands if c.complete]
                best = min(complete, key=lambda c: c.violation) if complete else None
        if best is not None:
            self._stats["first_plan"] = best.source if best.verified else f"unverified {best.source}"
            self._adopt(best)
        self._time += time.perf_counter() - t0

    def _adopt(self, plan_: Plan) -> None:
        self.plans.append(plan_)
        self._current = plan_

    # --------------------------------------------------------------- rollouts
    def _network_action(self, obs, k):
        a, _ = self.policy.predict(obs, deterministic=True)
        return np.asarray(a, dtype=np.float32).reshape(3)

    def _rollout(self, source: str, action_fn, *, need_rigidity: float = -math.inf, early_exit: bool = True,
                 state=None, obs=None, k0: int = 0) -> Plan:
        """Roll ``action_fn(obs, k) -> action`` out in the model from ``state`` (default: the episode start).

        Stops early (an incomplete, unverified plan) once the rollout terminates, exceeds the effort
        margin, crosses a singularity or, with ``need_rigidity``, falls below it (``early_exit``).
        """
        m = self._model
        st = dict(self._state if state is None else state)
        if k0 > 0:
            st.update({k: np.array(v, dtype=np.asarray(st[k]).dtype) for k, v in _NEUTRAL.items()})
        m.set_state(st)
        obs = self._obs if obs is None else obs
        acts, obs_l, kmin = [], [obs], []
        margin = self.config.effort_margin
        complete = terminated = False
        scores = {}
        for k in range(k0, self._n_steps):
            a = np.asarray(action_fn(obs, k), dtype=np.float32).reshape(3)
            obs, _, terminated, truncated, info = m.step(a)
            acts.append(a)
            obs_l.append(obs)
            kmin.append(info["min_rigidity"])
            if terminated:
                break
            if truncated:
                complete, scores = True, dict(info["episode_scores"])
                break
            if early_exit and (info["peak_effort_ratio"] > margin or info["singularity_crossed"]
                               or info["min_rigidity"] < need_rigidity):
                break
        self._stats["rollout_steps"] += len(acts)
        self._stats["verifications"] += 1
        verified = bool(complete and not terminated and scores.get("feasible", False)
                        and scores["peak_effort_ratio"] <= margin)
        return Plan(source, k0, np.asarray(acts, np.float32).reshape(-1, 3), np.asarray(obs_l, np.float32),
                    np.asarray(kmin, float), complete, verified, scores)

    def _planner_plan(self, name: str, task) -> Plan | None:
        """The planner's plan of ``task`` replayed in the model from the start (None if the planner failed)."""
        self._stats["planner_calls"] += 1
        t0 = time.perf_counter()
        try:
            res = plan(name, self.robot, task, dt=self.dt, **self.config.planner_options.get(name, {}))
        except (ValueError, ArithmeticError, RuntimeError, ImportError):   # a NaN iterate, casadi missing, ...
            self._stats["planner_failures"] += 1
            return None
        finally:
            self._stats["planner_time_s"] += time.perf_counter() - t0
        t_end = (np.arange(self._n_steps) + 1) * self.dt
        zd_end = np.stack([np.interp(t_end, res.t, res.zetadot[:, i]) for i in range(3)], axis=-1)   # (N, 3)
        if not np.isfinite(zd_end).all():
            self._stats["planner_failures"] += 1
            return None
        if self._accel is None:                     # velocity: the plan's own env actions
            actions = res.actions
            return self._rollout(f"planner:{name}", lambda obs, k: actions[min(k, len(actions) - 1)],
                                 early_exit=False)
        return self._rollout(f"planner:{name}", lambda obs, k: self._accel_action(zd_end[k], k), early_exit=False)

    def _accel_action(self, zd_target, k):
        """``acceleration`` mode: the action reaching ``zd_target`` [m/s] at the end of step ``k`` (model state)."""
        st = self._model.get_state()
        zeta, zd = np.asarray(st["zeta"], float), np.asarray(st["zd"], float)
        task = self.task
        X, Xd, Xdd = quintic_path(np.asarray(task.X_start, float), np.asarray(task.X_end - task.X_start, float),
                                  np.asarray(task.duration, float), k * self.dt + self._s)
        (lo, hi), _ = self._accel.interval(zeta, zd, X, Xd, Xdd, self._s)
        return action_for_acceleration((zd_target - zd) / self.dt, lo, hi).astype(np.float32)

    # ------------------------------------------------------------------- step
    def _sync_state(self):
        """The model state and observation at the current step (replaying the steps executed since)."""
        if self._state_k != self._k:
            m = self._model
            m.set_state(self._state)
            for a in self._pending:
                obs, *_ = m.step(a)
            self._state, self._obs, self._state_k, self._pending = m.get_state(), obs, self._k, []
        return self._state, self._obs

    def _propose(self, obs) -> None:
        """The network's proposal from the current step; adopted if it verifies and is not less rigid."""
        cur, k = self._current, self._k
        state, model_obs = self._sync_state()
        obs = self._observed(obs, model_obs)
        need = cur.remainder_min_rigidity(k) if (cur is not None and cur.verified) else -math.inf
        p = self._rollout("network", self._network_action, need_rigidity=need, state=state, obs=obs, k0=k)
        self._stats["proposals"] += 1
        if p.verified and (cur is None or not cur.verified or p.remainder_min_rigidity(k) >= need):
            self._stats["proposals_accepted"] += 1
            self._adopt(p)

    def _observed(self, obs, expected):
        """``obs`` where it equals the model's ``expected`` one; else an error, or ``expected`` if not ``strict``."""
        if np.array_equal(expected, obs):
            return obs
        if self.strict:
            raise EnvMismatchError(self._mismatch(obs, expected))
        return expected

    def _mismatch(self, obs, expected) -> str:
        d = np.abs(np.asarray(obs, float) - np.asarray(expected, float))
        return (f"VerifiedFallback: the env's observation at step {self._k} differs from the model's (largest "
                f"difference {d.max():.3g} at entry {int(d.argmax())}); the env must be made with the policy's "
                "env_kwargs, run without action noise, and each episode start with reset(task)")

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        """SB3-style ``(action (3,) float32, None)``: the current verified plan's action of this step."""
        if self.task is None:
            raise RuntimeError("VerifiedFallback.predict before reset(task): the policy needs the episode's task")
        t0 = time.perf_counter()
        obs = np.asarray(obs, dtype=np.float32)
        k, cur = self._k, self._current
        if k >= self._n_steps:                      # past the path's end (the env truncates before this)
            return np.zeros(3, np.float32), None
        if cur is not None:
            obs = self._observed(obs, cur.observations[k - cur.k0])
        own = cur is not None and cur.source == "network" and cur.verified
        if not own and k - self._last_proposal >= self.config.propose_every:     # reset's rollout: step 0
            self._last_proposal = k
            self._propose(obs)
        cur = self._current
        if cur is None:                             # nothing complete to run: the network acts live, unverified
            action, index, verified = self._network_action(obs, k), -1, False
        else:
            action, index, verified = cur.actions[k - cur.k0], len(self.plans) - 1, cur.verified
        fallback = cur is None or cur.source != "network"
        self.executed.append((index, verified))
        self._stats["fallback_steps"] += int(fallback and cur is not None)
        self._stats["unverified_steps"] += int(not verified)
        self.steps += 1
        self.fallback_steps += int(fallback and cur is not None)
        self.unverified_steps += int(not verified)
        self._pending.append(action)
        self._k += 1
        self._time += time.perf_counter() - t0
        return action.copy(), None

    def episode_report(self) -> dict:
        """The current episode's counters (merged into each task's entry by ``training.evaluate``).

        ``fallback_share``: steps whose command came from a plan other than the network's own (a planner's,
        or an older one after a failed proposal) over the steps; ``unverified_steps``: steps run before
        any plan verified; ``verifications``: rollouts verified (network and planner); ``proposals``,
        ``proposals_accepted``: the network's proposals after the first plan; ``planner_calls``,
        ``planner_time_s``; ``first_plan``; ``rollout_steps``: model steps simulated; ``fallback_compute_s``:
        the wrapper's wall time in ``reset`` and ``predict``.
        """
        n = len(self.executed)
        s = self._stats
        return {"fallback_share": s["fallback_steps"] / n if n else 0.0, "fallback_steps": s["fallback_steps"],
                "unverified_steps": s["unverified_steps"], "verifications": s["verifications"],
                "proposals": s["proposals"],
                "proposals_accepted": s["proposals_accepted"], "planner_calls": s["planner_calls"],
                "planner_failures": s["planner_failures"], "planner_time_s": s["planner_time_s"],
                "first_plan": s["first_plan"], "rollout_steps": s["rollout_steps"], "fallback_compute_s": self._time}

    def __repr__(self) -> str:
        return f"VerifiedFallback({self.policy!r}, {self.config})"
