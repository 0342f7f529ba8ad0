"""Run a policy (learned or planner) for one episode of the env and keep everything it did.

A policy here is any object with ``predict(obs, deterministic=True) -> (action, state)`` (SB3's signature);
if it also has ``reset(task)``, that is called after each ``env.reset`` with the episode's task, so that a
planner policy can plan it; a plan that starts at its own configuration (the ``truncated`` planner's) says so
in ``policy.start_zeta`` and the env is reset there (its ``start_zeta`` option). The env's own final ``info``
supplies the episode's SPEC scores.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Episode", "run_episode", "reset_to_task", "episode_task"]


@dataclass
class Episode:
    """What one episode did.

    Attributes
    ----------
    observations : (N+1, D) float32 ndarray
    actions : (N, A) float32 ndarray
        The actions sent to the env (after exploration noise, if any).
    labels : (N, A) float32 ndarray
        The policy's own deterministic actions (the expert labels; equal to ``actions`` without noise).
    rewards : (N,) ndarray
    terminations, truncations : (N,) bool ndarray
    infos : list of dict
        The reset info and the N step infos (N+1 dicts).
    inference_time_s : float
        Wall time spent in ``predict`` over the episode (and in ``reset`` for planners: see ``reset_time_s``).
    reset_time_s : float
        Wall time of the policy's ``reset(task)`` (planning, for a planner policy).
    task_id : str
    seed : int or None
    motion : dict or None
        The env's 1 ms record of the motion performed, ``{"t", "zeta", "zetadot", "zetaddot"}`` (from
        ``env.unwrapped.motion()``; None if the env does not record, i.e. ``episode_scores != "exact"``).
        After a termination the record past the last step is the env's extrapolation.

    """

    observations: np.ndarray
    actions: np.ndarray
    labels: np.ndarray
    rewards: np.ndarray
    terminations: np.ndarray
    truncations: np.ndarray
    infos: list = field(default_factory=list)
    inference_time_s: float = 0.0
    reset_time_s: float = 0.0
    task_id: str = ""
    seed: int | None = None
    motion: dict | None = None

    @property
    def final_info(self) -> dict:
        """The info of the last step (holds the episode's scores)."""
        return self.infos[-1]

    def __len__(self) -> int:
        return int(self.actions.shape[0])


def reset_to_task(env, task_id: str, seed: int | None, *, env_seed: int | None = None, start_zeta=None,
                  robot_seed: int | None = None):
    """Reset ``env`` onto the task ``(task_id, seed)`` (at rest at ``start_zeta`` if given); ``(obs, info)``.

    ``robot_seed``: the true robot of an env made with ``model_error`` (:mod:`pkm_env.envs.realism`).
    """
    options = {"task": task_id}
    if robot_seed is not None:
        options["robot_seed"] = int(robot_seed)
    if seed is not None:
        options["task_seed"] = int(seed)
    if start_zeta is not None:
        options["start_zeta"] = np.asarray(start_zeta, float)
    return env.reset(seed=env_seed if env_seed is not None else (seed if seed is not None else 0), options=options)


def episode_task(env):
    """The :class:`pkm_env.tasks.Task` of the env's current episode."""
    return env.unwrapped.task


def run_episode(env, policy, task_id: str, seed: int | None = None, *, noise_std: float = 0.0,
                rng: np.random.Generator | None = None, deterministic: bool = True,
                robot_seed: int | None = None) -> Episode:
    """Roll ``policy`` out on ``env`` for the task ``(task_id, seed)`` until termination or truncation.

    Parameters
    ----------
    env : gymnasium.Env
        A (possibly wrapped) ``pkm_env/Redundant3PRRR-v0``.
    policy : object with ``predict``; optionally ``reset(task)``
    task_id, seed : the task (``seed`` only for ``random``).
    noise_std : float
        Std of Gaussian noise added to the executed actions (DART-style data collection); the clean
        deterministic action is kept in ``Episode.labels``. Needs ``rng``.
    rng : numpy Generator, optional
    deterministic : bool
        Passed to ``predict``.
    robot_seed : int, optional
        The true robot of an env made with ``model_error`` (reset option ``robot_seed``).

    """
    if noise_std > 0 and rng is None:
        raise ValueError("noise_std > 0 needs rng= a numpy Generator")
    obs, info = reset_to_task(env, task_id, seed, robot_seed=robot_seed)
    reset_time = 0.0
    if hasattr(policy, "reset"):
        t0 = time.perf_counter()
        task = episode_task(env)
        policy.reset(task)
        reset_time = time.perf_counter() - t0
        start_zeta = getattr(policy, "start_zeta", None)
        if start_zeta is not None and not np.array_equal(start_zeta, task.start_zeta):   # the plan's own start
            obs, info = reset_to_task(env, task_id, seed, start_zeta=start_zeta, robot_seed=robot_seed)
    low, high = env.action_space.low, env.action_space.high
    obs_l, act_l, lab_l, rew_l, term_l, trunc_l, infos = [obs], [], [], [], [], [], [info]
    infer = 0.0
    while True:
        t0 = time.perf_counter()
        label, _ = policy.predict(obs, deterministic=deterministic)
        infer += time.perf_counter() - t0
        label = np.asarray(label, dtype=np.float32)
        action = label
        if noise_std > 0:
            action = np.clip(label + rng.normal(0.0, noise_std, size=label.shape), low, high).astype(np.float32)
        obs, reward, terminated, truncated, info = env.step(action)
        obs_l.append(obs)
        act_l.append(action)
        lab_l.append(label)
        rew_l.append(float(reward))
        term_l.append(bool(terminated))
        trunc_l.append(bool(truncated))
        infos.append(info)
        if terminated or truncated:
            break
    motion = None
    base = env.unwrapped
    if getattr(getattr(base, "_core", None), "record", False) and callable(getattr(base, "motion", None)):
        motion = dict(zip(("t", "zeta", "zetadot", "zetaddot"), base.motion()))
    return Episode(np.asarray(obs_l, np.float32), np.asarray(act_l, np.float32), np.asarray(lab_l, np.float32),
                   np.asarray(rew_l), np.asarray(term_l), np.asarray(trunc_l), infos, infer, reset_time,
                   task_id, seed, motion)
