"""Saved policies: :func:`load_policy` reads any policy folder and returns something with ``predict``.

A folder is one of four kinds:

- a policy folder (:mod:`baselines.policy_folder`: ``policy.zip``, ``obs_norm.npz``, ``meta.json``) ->
  :class:`~baselines.sb3_policy.SavedPolicy` (extra ``train``), or its torch-free copy
  :class:`~baselines.numpy_policy.NumpyPolicy` when stable-baselines3 is missing and ``actor.npz`` is there;
- a shield folder (``meta.json`` naming a base policy folder, or ``"builtin:hold"`` for the shield alone
  around :class:`~baselines.shield.HoldPolicy`) -> :class:`~baselines.shield.LookaheadShield`
  (:func:`load_shielded_policy`);
- a verified-fallback folder (``meta.json`` with ``"kind": "verified_fallback"`` naming a base policy
  folder) -> :class:`~baselines.verified_fallback.VerifiedFallback` (:func:`load_fallback_policy`).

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
    read_meta_json,
    read_policy_meta,
    save_policy,
    stroke_guard_from_meta,
)
from .sb3_policy import SavedPolicy, load_sb3_policy
from .shield import SHIELD_FORMAT, HoldPolicy, LookaheadShield, ShieldConfig
from .verified_fallback import FALLBACK_KIND, FallbackConfig, VerifiedFallback

__all__ = ["FORMAT", "SB3_CLASSES", "SavedPolicy", "NumpyActor", "StackedActors", "mean_actor_action",
           "single_action", "load_policy", "save_policy", "prepare_output_dir", "is_policy_dir", "check_spaces",
           "checked_observation", "stroke_guard_from_meta", "load_shielded_policy", "load_fallback_policy"]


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
        meta = read_meta_json(p)
        if isinstance(meta, dict) and meta.get("kind") == FALLBACK_KIND:
            return load_fallback_policy(p, env=env, device=device)
        return load_shielded_policy(p, env=env, device=device)     # a shield folder: meta.json naming its base
    meta = read_policy_meta(p)
    try:
        sb3 = require("stable_baselines3", "train")
    except MissingExtraError:
        if not (p / "actor.npz").is_file():
            raise
        return load_numpy_policy(p, env=env)                      # the shipped numpy copy: no torch needed
    return load_sb3_policy(p, meta, sb3, env=env, device=device)


def load_shielded_policy(path, *, env=None, device: str = "cpu") -> LookaheadShield:
    """Load a shield folder written by :func:`baselines.shield.save_shielded_policy` (via :func:`load_policy`).

    Raises :class:`baselines.errors.CheckpointError` if ``meta.json`` is corrupt, is not a shield folder,
    its settings are invalid or its base policy cannot be loaded.
    """
    p = Path(path)
    meta = read_meta_json(p)
    if not isinstance(meta, dict) or meta.get("format") != SHIELD_FORMAT or "base_policy" not in meta:
        raise CheckpointError(f"policy folder {str(p)!r} lacks policy.zip and is not a shield folder "
                              "(meta.json with format, base_policy and shield)")
    try:
        config = ShieldConfig(**(meta.get("shield") or {}))
    except (TypeError, ValueError) as exc:
        raise CheckpointError(f"{str(p / 'meta.json')!r}: invalid shield settings: {exc}") from exc
    if str(meta["base_policy"]).startswith("builtin:"):        # a model-free base: the shield alone
        if meta["base_policy"] != "builtin:hold":
            raise CheckpointError(f"{str(p / 'meta.json')!r}: base_policy {meta['base_policy']!r} is not a "
                                  "built-in policy; valid: builtin:hold, or a policy folder's relative path")
        base = HoldPolicy()
    else:
        base_path = (p / meta["base_policy"]).resolve()
        if base_path == p.resolve():
            raise CheckpointError(f"{str(p / 'meta.json')!r}: base_policy names the shield folder itself")
        base = load_policy(base_path, env=env, device=device)
    dt = float((meta.get("env_kwargs") or {}).get("dt", 0.01))
    shield = LookaheadShield(base, config, dt=dt)
    shield.meta, shield.path, shield.name = meta, p, meta.get("name", p.name)
    return shield


def load_fallback_policy(path, *, env=None, device: str = "cpu") -> VerifiedFallback:
    """Load a verified-fallback folder (:func:`baselines.verified_fallback.save_fallback_policy`).

    Raises :class:`baselines.errors.CheckpointError` if ``meta.json`` is corrupt, its settings are invalid
    or its base policy cannot be loaded.
    """
    p = Path(path)
    meta = read_meta_json(p)
    if not isinstance(meta, dict) or meta.get("kind") != FALLBACK_KIND or "base_policy" not in meta:
        raise CheckpointError(f"policy folder {str(p)!r} is not a verified-fallback folder (meta.json with "
                              f"kind {FALLBACK_KIND!r}, base_policy and fallback)")
    try:
        config = FallbackConfig(**(meta.get("fallback") or {}))
    except (TypeError, ValueError) as exc:
        raise CheckpointError(f"{str(p / 'meta.json')!r}: invalid fallback settings: {exc}") from exc
    base_path = (p / meta["base_policy"]).resolve()
    if base_path == p.resolve():
        raise CheckpointError(f"{str(p / 'meta.json')!r}: base_policy names the fallback folder itself")
    base = load_policy(base_path, env=env, device=device)
    policy = VerifiedFallback(base, config, env_kwargs=meta.get("env_kwargs") or {})
    policy.meta, policy.path, policy.name = meta, p, meta.get("name", p.name)
    return policy
