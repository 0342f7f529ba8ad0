"""Saved policies: :func:`load_policy` reads any policy folder and returns something with ``predict``.

A folder is one of three kinds:

- a policy folder (:mod:`baselines.policy_folder`: ``policy.zip``, ``obs_norm.npz``, ``meta.json``) ->
  :class:`~baselines.sb3_policy.SavedPolicy` (extra ``train``), or its torch-free copy
  :class:`~baselines.numpy_policy.NumpyPolicy` when stable-baselines3 is missing and ``actor.npz`` is there;
- a shield folder (``meta.json`` naming a base policy folder) -> :class:`~baselines.shield.LookaheadShield`.

The module also re-exports the public names of the folder format, the actors and the SB3 policy, so
``from baselines.policies import save_policy, SavedPolicy, NumpyActor`` keeps working.
"""

from __future__ import annotations

from pathlib import Path

from .actors import NumpyActor, StackedActors, mean_actor_action, single_action
from .errors import CheckpointError, MissingExtraError, require
from .numpy_policy import load_numpy_policy
from .policy_folder import (
    FORMAT,
    SB3_CLASSES,
    check_spaces,
    checked_observation,
    is_policy_dir,
    prepare_output_dir,
    read_policy_meta,
    save_policy,
    stroke_guard_from_meta,
)
from .sb3_policy import SavedPolicy, load_sb3_policy
from .shield import load_shielded_policy

__all__ = ["FORMAT", "SB3_CLASSES", "SavedPolicy", "NumpyActor", "StackedActors", "mean_actor_action",
           "single_action", "load_policy", "save_policy", "prepare_output_dir", "is_policy_dir", "check_spaces",
           "checked_observation", "stroke_guard_from_meta"]


def load_policy(path, *, env=None, device: str = "cpu") -> SavedPolicy:
    """Load a saved policy folder (or its ``policy.zip``) and check it.

    Parameters
    ----------
    path : str or Path
        The folder written by ``pkm train`` (or the ``policy.zip`` inside it), or a shield folder.
    env : gymnasium.Env, optional
        If given, its observation and action spaces must equal those the policy was trained for.
    device : str
        Torch device for the model.

    Raises
    ------
    CheckpointError
        If the folder or one of its files is missing or corrupt, or the spaces do not match.
    MissingExtraError
        If stable-baselines3 is not installed and the folder has no ``actor.npz``.

    """
    p = Path(path)
    if p.is_file() and p.name.endswith(".zip"):
        p = p.parent
    if not p.exists():
        raise CheckpointError(f"policy folder {str(p)!r} does not exist")
    if not p.is_dir():
        raise CheckpointError(f"policy path {str(p)!r} is neither a policy folder nor its policy.zip")
    if (p / "meta.json").is_file() and not (p / "policy.zip").is_file():
        return load_shielded_policy(p, env=env, device=device)     # a shield folder: meta.json naming its base
    meta = read_policy_meta(p)
    try:
        sb3 = require("stable_baselines3", "train")
    except MissingExtraError:
        if not (p / "actor.npz").is_file():
            raise
        return load_numpy_policy(p, env=env)                      # the shipped numpy copy: no torch needed
    return load_sb3_policy(p, meta, sb3, env=env, device=device)
