"""Learning baselines: planners as expert policies, Minari demonstrations, behaviour cloning, saved policies.

- :mod:`baselines.planner_policy`: :class:`PlannerPolicy`, a planner replayed through the env;
- :mod:`baselines.rollout`: :func:`run_episode` of any policy with ``predict(obs, deterministic=True)``;
- :mod:`baselines.demonstrations`: Minari (HDF5) datasets of expert rollouts, written and read back;
- :mod:`baselines.behaviour_cloning`: supervised learning of an SB3 policy from demonstrations;
- :mod:`baselines.policies`: policy folders, :func:`load_policy`.

Policy folders are split by job: :mod:`baselines.policy_folder` (the format: save, ``meta.json``, checks),
:mod:`baselines.actors` (the numpy / compiled forward pass), :mod:`baselines.sb3_policy` (the SB3 policy),
:mod:`baselines.numpy_policy` (the torch-free copy) and :mod:`baselines.policies` (loading).

Heavy dependencies (torch, stable-baselines3, minari) are imported only where needed (extras ``train``
and ``data``).
"""

from __future__ import annotations

from .planner_policy import PlannerPolicy
from .policies import load_policy
from .rollout import run_episode

__all__ = ["load_policy", "PlannerPolicy", "run_episode"]
