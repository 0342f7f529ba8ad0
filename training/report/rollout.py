"""Roll a learned policy out in the environment and recover the motion it performed (1 ms samples).

The environment (interfaces point 7) records the episode's zeta motion at 1 ms sub-samples; this module
reads that record, so that the report scores a policy with the same :func:`pkm_env.scores.score_motion`
as the planners. The episode runs through :func:`baselines.rollout.run_episode` (deterministic actions).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from baselines.rollout import run_episode
from training.evaluate import filter_counts, make_eval_env, trained_env_kwargs

__all__ = ["rollout_policy", "PolicyRollout"]


def _motion_arrays(source):
    """``(t, zeta, zetadot, zetaddot)`` from a mapping or object holding them, else None."""
    if source is None:
        return None
    get = source.get if isinstance(source, dict) else (lambda k: getattr(source, k, None))
    arrs = [get(k) for k in ("t", "zeta", "zetadot", "zetaddot")]
    if any(a is None for a in arrs):
        return None
    return tuple(np.asarray(a, dtype=float) for a in arrs)


class PolicyRollout(NamedTuple):
    """What :func:`rollout_policy` returns.

    t : (N,) [s]; zeta, zetadot, zetaddot : (N, 3) [m, m/s, m/s^2], the env's 1 ms record.
    compute_time_s : [s] per task: all ``predict`` calls plus ``reset(task)`` (the unit of planning time).
    steps : control steps. env_scores : the env's own final ``info["episode_scores"]`` or None.
    filter_overrides : steps where a model-based filter's command differed from its base policy's
    (:func:`training.evaluate.filter_counts`), None for an unfiltered policy; override_rate : their share
    of ``steps`` (NaN for an unfiltered policy).
    """

    t: np.ndarray
    zeta: np.ndarray
    zetadot: np.ndarray
    zetaddot: np.ndarray
    compute_time_s: float
    steps: int
    env_scores: dict | None
    filter_overrides: int | None
    override_rate: float


def rollout_policy(policy, robot, task, meta: dict) -> PolicyRollout:
    """Run ``policy`` on ``task`` in ``pkm_env/Redundant3PRRR-v0`` (with ``meta['env_kwargs']``).

    Returns a :class:`PolicyRollout`. Raises RuntimeError if the environment did not expose the recorded
    motion.
    """
    env_kwargs = trained_env_kwargs(meta)
    env_kwargs["episode_scores"] = "exact"           # the env then records the motion at 1 ms
    env = make_eval_env(env_kwargs)
    before = filter_counts(policy)
    try:
        ep = run_episode(env, policy, task.task_id, task.seed)
        final = getattr(ep, "final_info", {}) or {}
        arrs = (_motion_arrays(getattr(ep, "motion", None)) or _motion_arrays(final.get("motion"))
                or _motion_arrays(getattr(env.unwrapped, "motion", None)))
    finally:
        env.close()
    if arrs is None:
        raise RuntimeError("the environment exposed no recorded motion (t, zeta, zetadot, zetaddot)")
    steps = len(ep)
    env_scores = final.get("episode_scores")
    after = filter_counts(policy)
    overrides, rate = None, math.nan
    if before is not None and after is not None:
        overrides = int(after[0] - before[0])
        rate = overrides / (after[1] - before[1]) if after[1] > before[1] else math.nan
    return PolicyRollout(*arrs, float(ep.inference_time_s) + float(ep.reset_time_s), steps,
                         dict(env_scores) if env_scores else None, overrides, rate)
