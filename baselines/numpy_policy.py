"""Torch-free copies of saved policies: ``actor.npz`` beside ``policy.zip``, run by numpy alone.

A shipped policy is an SB3 model, which needs torch and stable-baselines3 (the ``train`` extra) to load.
Its deterministic action is a small MLP, so :func:`export_actor` writes the weights of every ensemble
member (as :class:`~baselines.actors.NumpyActor` layers) into ``actor.npz``; :func:`load_numpy_policy`
reads them back into a :class:`NumpyPolicy` with the same ``predict(obs, deterministic=True)`` as
:class:`~baselines.sb3_policy.SavedPolicy`. :func:`~baselines.policies.load_policy` falls back to it when the
``train`` extra is not installed, so ``pkm report`` and ``pkm evaluate`` run the shipped policies with the
core install. ``actor.npz`` holds:

================  ===========================================================================
``n_members``     ensemble size K; ``n_layers`` L; ``acts`` (L,) activation names
``m{k}_W{i}``     (out, in) float32 weights of layer i of member k; ``m{k}_b{i}`` (out,) biases
``squash``        SAC's tanh squashing (bool); ``low``, ``high`` (A,) action bounds
================  ===========================================================================

Run ``python -m baselines.write_actor_npz FOLDER [FOLDER ...]`` (needs the ``train`` extra) to (re)write it.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from gymnasium import spaces

from .actors import NumpyActor, StackedActors, bound_single_action, compiled_single_call, mean_actor_action
from .errors import CheckpointError, require
from .normalization import ObsNormalizer
from .policy_folder import FORMAT, check_spaces, checked_observation, read_policy_meta, stroke_guard_from_meta
from .sb3_policy import load_sb3_policy

__all__ = ["ACTOR_FILE", "export_actor", "load_numpy_policy", "NumpyPolicy"]

ACTOR_FILE = "actor.npz"


def export_actor(policy, path=None) -> Path:
    """Write ``actor.npz`` for a loaded :class:`~baselines.sb3_policy.SavedPolicy` (into its folder by default).

    Raises :class:`CheckpointError` if a member is not a plain MLP (no numpy forward pass exists).
    """
    actors = [policy.fast] + list(policy.members_fast)
    if any(a is None for a in actors):
        raise CheckpointError(f"policy {policy.name!r}: not every member is a plain MLP; no {ACTOR_FILE} written")
    first = actors[0]
    arrays = {"n_members": np.array(len(actors)), "n_layers": np.array(len(first.layers)),
              "acts": np.array([act for _, _, act in first.layers]), "squash": np.array(bool(first.squash)),
              "low": first.low, "high": first.high}
    for k, actor in enumerate(actors):
        if [act for _, _, act in actor.layers] != list(arrays["acts"]):
            raise CheckpointError(f"policy {policy.name!r}: ensemble members differ in architecture")
        for i, (W, b, _) in enumerate(actor.layers):
            arrays[f"m{k}_W{i}"], arrays[f"m{k}_b{i}"] = W.astype(np.float32), b.astype(np.float32)
    out = Path(path) if path is not None else policy.path / ACTOR_FILE
    np.savez(out, **arrays)
    return out


class NumpyPolicy:
    """A saved policy run by numpy alone (deterministic actions only); same interface as ``SavedPolicy``."""

    def __init__(self, actors: list, normalizer: ObsNormalizer, meta: dict, path: Path):
        self.meta, self.path, self.normalizer = meta, Path(path), normalizer
        self.name = meta.get("name", self.path.name)
        self.observation_space = _box(spaces, meta["observation_space"])
        self.action_space = _box(spaces, meta["action_space"])
        self.actors = actors
        self.stacked = StackedActors.build(actors) if len(actors) > 1 else None
        self.guard = stroke_guard_from_meta(meta)
        self._single = compiled_single_call(actors, self.stacked, normalizer, meta.get("weight_format", "float32"),
                                            where=f"policy folder {str(self.path)!r}")
        self._obs_shape = tuple(self.observation_space.shape)

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        """Action (A,) or (n, A) float32 for raw observation(s) (D,) or (n, D); returns ``(action, None)``."""
        if not deterministic:
            raise CheckpointError(f"policy {self.name!r} is loaded without stable-baselines3 (numpy copy): only "
                                  "deterministic actions; pip install 'pkm-env[train]' for stochastic ones")
        bound = bound_single_action(self._single, self._obs_shape, obs)
        if bound is not None:                                        # one observation, compiled
            obs, action = bound
        else:
            obs = checked_observation(self, obs)
            action = mean_actor_action(self.actors, self.stacked, self.normalizer, obs)
        if self.guard is not None:
            action = self.guard(obs, action)
        return np.asarray(action, dtype=np.float32), None

    def reset(self, task=None) -> None:
        """Nothing to do (a learned policy is memoryless)."""

    def __repr__(self) -> str:
        return f"NumpyPolicy({self.name!r}, algo={self.meta.get('algo')!r}, path={str(self.path)!r})"


def _box(spaces, d: dict):
    return spaces.Box(np.asarray(d["low"], np.float32), np.asarray(d["high"], np.float32),
                      shape=tuple(d["shape"]), dtype=np.float32)


def load_numpy_policy(path, *, env=None) -> NumpyPolicy:
    """Load the numpy copy (``actor.npz``, ``obs_norm.npz``, ``meta.json``) of a policy folder.

    Raises :class:`CheckpointError` if a file is missing or corrupt, or the spaces do not match ``env``'s.
    """
    p = Path(path)
    if p.is_file():
        p = p.parent
    missing = [f for f in (ACTOR_FILE, "obs_norm.npz", "meta.json") if not (p / f).is_file()]
    if missing:
        raise CheckpointError(f"policy folder {str(p)!r} lacks {', '.join(missing)} for a torch-free load")
    try:
        meta = json.loads((p / "meta.json").read_text())
    except (OSError, ValueError) as exc:
        raise CheckpointError(f"{str(p / 'meta.json')!r} is not valid JSON: {exc}") from exc
    if not isinstance(meta, dict) or meta.get("format") != FORMAT or "observation_space" not in meta:
        raise CheckpointError(f"{str(p / 'meta.json')!r} is not a {FORMAT} policy description with spaces")
    try:
        with np.load(p / ACTOR_FILE, allow_pickle=False) as d:
            n_members, n_layers = int(d["n_members"]), int(d["n_layers"])
            acts = [str(a) for a in d["acts"]]
            actors = [NumpyActor([(d[f"m{k}_W{i}"], d[f"m{k}_b{i}"], acts[i]) for i in range(n_layers)],
                                 bool(d["squash"]), d["low"], d["high"]) for k in range(n_members)]
    except (OSError, KeyError, ValueError) as exc:
        raise CheckpointError(f"{str(p / ACTOR_FILE)!r} is missing arrays or corrupt: {exc}") from exc
    if n_members != int(meta.get("ensemble_size", 1)):
        raise CheckpointError(f"{str(p / ACTOR_FILE)!r} has {n_members} members, meta.json says "
                              f"{meta.get('ensemble_size', 1)}")
    normalizer = ObsNormalizer.load(p / "obs_norm.npz")
    policy = NumpyPolicy(actors, normalizer, meta, p)
    if actors[0].layers[0][0].shape[1] != policy.observation_space.shape[0]:
        raise CheckpointError(f"{str(p / ACTOR_FILE)!r}: input size {actors[0].layers[0][0].shape[1]} differs "
                              f"from the observation shape {policy.observation_space.shape}")
    if env is not None:
        check_spaces(policy, env)
    return policy


def main(argv=None) -> int:
    """Write ``actor.npz`` into each policy folder given on the command line (needs the ``train`` extra)."""
    folders = sys.argv[1:] if argv is None else argv
    sb3 = require("stable_baselines3", "train")
    for folder in folders:
        p = Path(folder)
        out = export_actor(load_sb3_policy(p, read_policy_meta(p), sb3))
        print(f"wrote {out}")
    return 0

