"""Roll a learned policy out in the environment and recover the motion it performed (1 ms samples).

The environment (interfaces point 7) records the episode's zeta motion at 1 ms sub-samples; this module
reads that record, so that the report scores a policy with the same :func:`pkm_env.scores.score_motion`
as the planners. The episode runs through :func:`baselines.rollout.run_episode` (deterministic actions).
"""

from __future__ import annotations

import numpy as np

from baselines.rollout import run_episode
from training.evaluate import make_eval_env

__all__ = ["rollout_policy"]


def _motion_arrays(source):
    """``(t, zeta, zetadot, zetaddot)`` from a mapping or object holding them, else None."""
    if source is None:
        return None
    get = source.get if isinstance(source, dict) else (lambda k: getattr(source, k, None))
    arrs = [get(k) for k in ("t", "zeta", "zetadot", "zetaddot")]
    if any(a is None for a in arrs):
        return None
    return tuple(np.asarray(a, dtype=float) for a in arrs)


def rollout_policy(policy, robot, task, meta: dict):
    """Run ``policy`` on ``task`` in ``pkm_env/Redundant3PRRR-v0`` (with ``meta['env_kwargs']``).

    Returns ``t (N,), zeta, zetadot, zetaddot (N, 3), inference_time_per_step_s, steps, env_scores``
    (the scores the env itself reported in its final ``info["episode_scores"]``, or None).
    Raises RuntimeError if the environment did not expose the recorded motion.
    """
    env_kwargs = {k: v for k, v in (meta.get("env_kwargs") or {}).items() if k != "task"}
    env_kwargs["episode_scores"] = "exact"           # the env then records the motion at 1 ms
    env = make_eval_env(env_kwargs)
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
    return (*arrs, float(ep.inference_time_s) / max(steps, 1), steps, dict(env_scores) if env_scores else None)
