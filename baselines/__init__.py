"""Learning baselines: planners as expert policies, Minari demonstrations, behaviour cloning, saved policies.

- :mod:`baselines.planner_policy`: :class:`PlannerPolicy`, a planner replayed through the env;
- :mod:`baselines.rollout`: :func:`run_episode` of any policy with ``predict(obs, deterministic=True)``;
- :mod:`baselines.demonstrations`: Minari (HDF5) datasets of expert rollouts, written and read back;
- :mod:`baselines.behaviour_cloning`: supervised learning of an SB3 policy from demonstrations;
- :mod:`baselines.policies`: policy folders, :func:`load_policy`.

Heavy dependencies (torch, stable-baselines3, minari) are imported only where needed (extras ``train``
and ``data``).
"""

from __future__ import annotations

__all__ = ["load_policy", "PlannerPolicy", "run_episode"]


def __getattr__(name):
    if name == "load_policy":
        from .policies import load_policy
        return load_policy
    if name == "PlannerPolicy":
        from .planner_policy import PlannerPolicy
        return PlannerPolicy
    if name == "run_episode":
        from .rollout import run_episode
        return run_episode
    raise AttributeError(name)
