"""Saved policies: one folder per policy, and :func:`load_policy` to run it.

A policy folder (what ``pkm train`` writes and ``training/zoo/<name>/`` ships) holds

==================  ===========================================================================
``policy.zip``      the SB3 model (``model.save``): PPO for ``bc``/``bc+ppo``/``ppo``, SAC for ``sac``
``policy_<i>.zip``  further members of an ensemble (``meta.json`` ``ensemble_size`` > 1): mean action
``obs_norm.npz``    observation normalisation (:class:`~baselines.normalization.ObsNormalizer`)
``meta.json``       ``format``, ``algo``, ``sb3_class``, ``env_id``, ``env_kwargs``, ``observation_shape``,
                    ``action_shape``, ``seed``, ``command``, ``training_time_s`` (and more)
``eval.json``       the evaluation written by ``training/evaluate.py`` (optional for loading)
==================  ===========================================================================

:func:`load_policy` checks all of this and returns a :class:`SavedPolicy` whose
``predict(obs, deterministic=True) -> (action, None)`` follows SB3's signature on raw env observations.
"""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

import numpy as np

from .errors import CheckpointError, MissingExtraError, OutputExistsError, require
from .normalization import ObsNormalizer

__all__ = ["FORMAT", "SB3_CLASSES", "SavedPolicy", "NumpyActor", "StackedActors", "mean_actor_action",
           "load_policy", "save_policy", "prepare_output_dir", "is_policy_dir"]

#: the format tag written into ``meta.json``
FORMAT = "pkm-policy-1"
#: algorithm name -> SB3 class name of the saved model
SB3_CLASSES = {"bc": "PPO", "bc+ppo": "PPO", "bc+dagger": "PPO", "bc+dagger+ppo": "PPO", "ppo": "PPO",
               "sac": "SAC"}
_REQUIRED = ("policy.zip", "obs_norm.npz", "meta.json")


def is_policy_dir(path) -> bool:
    """True if ``path`` is a folder with a ``meta.json`` (a saved policy, possibly a broken one)."""
    p = Path(path)
    return p.is_dir() and (p / "meta.json").is_file()


def prepare_output_dir(path, *, force: bool = False) -> Path:
    """Create the output folder ``path``; an existing non-empty one is an error unless ``force``.

    With ``force`` the old folder is removed first (never a file or the current directory).
    """
    p = Path(path)
    if p.exists():
        if p.is_file():
            raise OutputExistsError(f"output {str(p)!r} is a file; choose a folder path")
        if any(p.iterdir()):
            if not force:
                raise OutputExistsError(f"output folder {str(p)!r} exists and is not empty; "
                                        "pass --force to overwrite it")
            if p.resolve() in (Path.cwd().resolve(), Path.home().resolve(), Path("/")):
                raise OutputExistsError(f"refusing to remove {str(p)!r}")
            shutil.rmtree(p)
    p.mkdir(parents=True, exist_ok=True)
    return p


def _space_dict(space) -> dict:
    return {"shape": list(space.shape), "low": np.asarray(space.low, float).tolist(),
            "high": np.asarray(space.high, float).tolist(), "dtype": str(space.dtype)}


def save_policy(model, normalizer: ObsNormalizer, path, *, meta: dict, members: list | None = None) -> Path:
    """Write ``model`` (SB3), ``normalizer`` and ``meta`` (merged with the spaces) into the folder ``path``.

    ``members``: further SB3 models of an ensemble (saved as ``policy_1.zip``, ...; the policy acts with the
    mean of all members' deterministic actions). The folder must exist (see :func:`prepare_output_dir`);
    files in it are replaced.
    """
    p = Path(path)
    model.save(p / "policy.zip")
    members = list(members or [])
    for i, m in enumerate(members, start=1):
        m.save(p / f"policy_{i}.zip")
    normalizer.save(p / "obs_norm.npz")
    full = {"format": FORMAT, "sb3_class": type(model).__name__,
            "observation_shape": list(model.observation_space.shape),
            "action_shape": list(model.action_space.shape),
            "observation_space": _space_dict(model.observation_space),
            "action_space": _space_dict(model.action_space), "ensemble_size": 1 + len(members),
            "saved_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    full.update(meta)
    (p / "meta.json").write_text(json.dumps(full, indent=2, default=_json_default) + "\n")
    return p


def _json_default(x):
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    return str(x)


_ACTIVATIONS = {"Tanh": np.tanh, "ReLU": lambda x: np.maximum(x, 0.0), "Identity": lambda x: x,
                "ELU": lambda x: np.where(x > 0, x, np.expm1(np.minimum(x, 0.0))),
                "LeakyReLU": lambda x: np.where(x > 0, x, 0.01 * x)}


def _compiled_forward(layers, squash: bool, low, high):
    """``(forward_one, policy_one, args)`` of :mod:`baselines._mlp_nb` for stacked ``layers``, or None.

    ``layers``: ``[(W (K, in, out), b (K, 1, out), activation), ...]``. None without numba (extra
    ``fast``), with ``PKM_ENV_BACKEND=numpy``, for squashed (SAC) actors and for other than three layers.
    """
    try:
        from pkm_env.envs import _core

        if _core._nb is None:
            return None
        from . import _mlp_nb
    except ImportError:
        return None
    codes = [_mlp_nb.ACTIVATION_CODES.get(act) for _, _, act in layers]
    if squash or len(layers) != 3 or None in codes:
        return None
    args = []
    for (W, b, _), code in zip(layers, codes):
        args += [np.ascontiguousarray(np.swapaxes(W, 1, 2), np.float32),       # (K, out, in)
                 np.ascontiguousarray(b, np.float32).reshape(W.shape[0], 1, -1), code]
    return _mlp_nb.forward_one, _mlp_nb.policy_one, tuple(args + [np.asarray(low, np.float32),
                                                                 np.asarray(high, np.float32)])


class NumpyActor:
    """The deterministic action of an SB3 MLP policy as a float32 numpy forward pass (faster than ``predict``).

    Supports PPO/A2C ``ActorCriticPolicy`` (Gaussian mean, clipped to the action bounds as SB3 does) and
    SAC's actor (tanh-squashed mean, unscaled to the bounds) with flat observations; :meth:`build` returns
    None for anything else, and the caller falls back to ``model.predict``.
    """

    def __init__(self, layers, squash: bool, low, high):
        self.layers = layers          # list of (W (out, in), b (out,), activation)
        self._layers_t = [(np.ascontiguousarray(W.T), b, act) for W, b, act in layers]
        self.squash = squash
        self.low, self.high = np.asarray(low, np.float32), np.asarray(high, np.float32)
        self._one = _compiled_forward([(Wt[None], b[None, None], act) for Wt, b, act in self._layers_t], squash,
                                      self.low, self.high)

    @classmethod
    def build(cls, model):
        """A :class:`NumpyActor` for ``model``, or None if its policy is not a plain MLP."""
        import torch.nn as nn

        policy = model.policy

        def seq_layers(seq):
            out, mods = [], list(seq)
            i = 0
            while i < len(mods):
                m = mods[i]
                if not isinstance(m, nn.Linear):
                    return None
                act = "Identity"
                if i + 1 < len(mods) and not isinstance(mods[i + 1], nn.Linear):
                    act = type(mods[i + 1]).__name__
                    i += 1
                if act not in _ACTIVATIONS:
                    return None
                out.append((m.weight.detach().cpu().numpy().astype(np.float32),
                            m.bias.detach().cpu().numpy().astype(np.float32), act))
                i += 1
            return out

        def linear(m):
            return (m.weight.detach().cpu().numpy().astype(np.float32), m.bias.detach().cpu().numpy()
                    .astype(np.float32), "Identity")

        try:
            space = model.action_space
            if hasattr(policy, "actor") and policy.actor is not None:        # SAC
                actor = policy.actor
                if getattr(actor, "use_sde", False) or type(actor.features_extractor).__name__ != "FlattenExtractor":
                    return None
                hidden = seq_layers(actor.latent_pi)
                return None if hidden is None else cls(hidden + [linear(actor.mu)], True, space.low, space.high)
            if (type(policy.action_dist).__name__ != "DiagGaussianDistribution"
                    or getattr(policy, "squash_output", False)
                    or type(policy.features_extractor).__name__ != "FlattenExtractor"):
                return None
            hidden = seq_layers(policy.mlp_extractor.policy_net)
            return None if hidden is None else cls(hidden + [linear(policy.action_net)], False, space.low,
                                                   space.high)
        except AttributeError:
            return None

    def __call__(self, obs) -> np.ndarray:
        """(..., D) normalised observations -> (..., A) float32 actions."""
        x = np.asarray(obs, dtype=np.float32)          # float32 as torch: ~2x faster than float64 here
        if x.ndim == 1 and self._one is not None:      # one observation: the compiled pass (extra "fast")
            forward_one, _, args = self._one
            return forward_one(x, *args)
        for Wt, b, act in self._layers_t:
            x = _ACTIVATIONS[act](x @ Wt + b)
        if self.squash:
            x = self.low + 0.5 * (np.tanh(x) + 1.0) * (self.high - self.low)
        return np.clip(x, self.low, self.high).astype(np.float32)


class StackedActors:
    """The mean action of several :class:`NumpyActor` of one architecture, as batched matmuls.

    Each layer's weights are stacked over the members, ``(K, in, out)``, so that an ensemble of K costs
    about one call of a K-times wider network instead of K calls. Built by :meth:`build`, which returns
    None if the members differ in architecture.
    """

    def __init__(self, layers, squash: bool, low, high):
        self.layers = layers           # list of (W (K, in, out), b (K, 1, out), activation)
        self.squash = squash
        self.low, self.high = low, high
        self._one = _compiled_forward(layers, squash, low, high)

    @classmethod
    def build(cls, actors):
        """From a list of NumpyActor (None if any is None or the architectures differ)."""
        if not actors or any(a is None for a in actors):
            return None
        first = actors[0]
        sig = [(Wt.shape, act) for Wt, _, act in first._layers_t]
        if any([(Wt.shape, act) for Wt, _, act in a._layers_t] != sig or a.squash != first.squash for a in actors):
            return None
        layers = [(np.stack([a._layers_t[i][0] for a in actors]), np.stack([a._layers_t[i][1] for a in actors])
                   [:, None, :], sig[i][1]) for i in range(len(sig))]
        return cls(layers, first.squash, first.low, first.high)

    def __call__(self, obs) -> np.ndarray:
        """(D,) or (n, D) normalised observations -> mean action (3,) or (n, 3) float32."""
        x = np.asarray(obs, dtype=np.float32)
        single = x.ndim == 1
        if single and self._one is not None:           # one observation: the compiled pass (extra "fast")
            forward_one, _, args = self._one
            return forward_one(x, *args)
        x = x.reshape(1, -1) if single else x.reshape(-1, x.shape[-1])
        h = np.broadcast_to(x, (self.layers[0][0].shape[0],) + x.shape)          # (K, n, D)
        for W, b, act in self.layers:
            h = _ACTIVATIONS[act](np.matmul(h, W) + b)
        if self.squash:
            h = self.low + 0.5 * (np.tanh(h) + 1.0) * (self.high - self.low)
        out = np.clip(h, self.low, self.high).mean(axis=0).astype(np.float32)   # each member clipped, as SB3
        return out[0] if single else out.reshape(np.shape(obs)[:-1] + (out.shape[-1],))


def single_action(actor, normalizer: ObsNormalizer, obs: np.ndarray):
    """The compiled normalise-and-forward pass of ``actor`` for one raw observation ``obs`` (D,), or None.

    None where it does not apply (no numba, several observations, an actor without a compiled pass);
    the caller then runs numpy. Equal to the numpy pass to float32 round-off (tested).
    """
    one = getattr(actor, "_one", None)
    if one is None or obs.ndim != 1:
        return None
    _, policy_one, args = one
    return policy_one(obs, *normalizer.float64_stats, *args)


def mean_actor_action(actors: list, stacked, normalizer: ObsNormalizer, obs: np.ndarray) -> np.ndarray:
    """Mean deterministic action of numpy ``actors`` (their ``stacked`` form, or None) for raw ``obs`` (..., D).

    One observation through one actor or a stacked ensemble takes the compiled pass (:func:`single_action`);
    otherwise numpy: the stacked ensemble, the single actor, or the mean over actors of other architectures.
    Used by :class:`SavedPolicy` and :class:`baselines.numpy_policy.NumpyPolicy` alike.
    """
    actor = stacked if stacked is not None else (actors[0] if len(actors) == 1 else None)
    if actor is not None:
        action = single_action(actor, normalizer, obs)
        return actor(normalizer.normalize(obs)) if action is None else action
    z = normalizer.normalize(obs)
    return np.mean([a(z) for a in actors], axis=0).astype(np.float32)


def stroke_guard_from_meta(meta: dict):
    """The :class:`~baselines.safety.StrokeGuard` that ``meta["stroke_guard"]`` describes, or None."""
    guard = meta.get("stroke_guard")
    if not guard:
        return None
    from .safety import StrokeGuard

    return StrokeGuard(**guard)


def checked_observation(policy, obs) -> np.ndarray:
    """``obs`` as float32, or :class:`CheckpointError` if its last axis does not fit ``policy``'s observations."""
    obs = np.asarray(obs, dtype=np.float32)
    if obs.shape[-1:] != policy.observation_space.shape:
        raise CheckpointError(f"policy {policy.name!r} expects observations of shape "
                              f"{policy.observation_space.shape}, got {obs.shape}")
    return obs


class SavedPolicy:
    """A loaded policy: normalises raw observations and calls the SB3 model.

    Attributes
    ----------
    model : stable_baselines3 BaseAlgorithm
    normalizer : ObsNormalizer
    meta : dict
        Contents of ``meta.json``.
    path : Path
    observation_space, action_space : gymnasium.spaces.Box

    """

    def __init__(self, model, normalizer: ObsNormalizer, meta: dict, path: Path, members: list | None = None):
        self.model = model
        self.members = list(members or [])
        self.normalizer = normalizer
        self.meta = meta
        self.path = Path(path)
        self.observation_space = model.observation_space
        self.action_space = model.action_space
        self.name = meta.get("name", self.path.name)
        self.fast = NumpyActor.build(model)
        self.members_fast = [NumpyActor.build(m) for m in self.members]
        self.stacked = StackedActors.build([self.fast] + self.members_fast) if self.members else None
        self.guard = stroke_guard_from_meta(meta)

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        """Action for raw observation(s), SB3-style.

        obs : (D,) or (n, D) array_like, the env's raw observations.
        Returns ``(action, None)``: action (A,) or (n, A) float32 in the action space. Deterministic
        actions of plain MLP policies use the numpy forward pass :class:`NumpyActor` (equal to SB3's to
        float32 round-off); the rest goes through ``model.predict``.
        """
        obs = checked_observation(self, obs)
        actors = [self.fast] + self.members_fast
        if deterministic and all(a is not None for a in actors):   # the numpy (or compiled) forward pass
            action = mean_actor_action(actors, self.stacked, self.normalizer, obs)
        else:
            z = self.normalizer.normalize(obs)
            action, _ = self.model.predict(z, deterministic=deterministic)
            if self.members:
                action = np.mean([action] + [m.predict(z, deterministic=deterministic)[0] for m in self.members],
                                 axis=0)
        if self.guard is not None:
            action = self.guard(obs, action)
        return np.asarray(action, dtype=np.float32), None

    def reset(self, task=None) -> None:
        """Nothing to do (a learned policy is memoryless); present for the planner-policy interface."""

    def __repr__(self) -> str:
        return f"SavedPolicy({self.name!r}, algo={self.meta.get('algo')!r}, path={str(self.path)!r})"


def load_policy(path, *, env=None, device: str = "cpu") -> SavedPolicy:
    """Load a saved policy folder (or its ``policy.zip``) and check it.

    Parameters
    ----------
    path : str or Path
        The folder written by ``pkm train`` (or the ``policy.zip`` inside it).
    env : gymnasium.Env, optional
        If given, its observation and action spaces must equal those the policy was trained for.
    device : str
        Torch device for the model.

    Raises
    ------
    CheckpointError
        If the folder or one of its files is missing or corrupt, or the spaces do not match.

    """
    p = Path(path)
    if p.is_file() and p.name.endswith(".zip"):
        p = p.parent
    if not p.exists():
        raise CheckpointError(f"policy folder {str(p)!r} does not exist")
    if not p.is_dir():
        raise CheckpointError(f"policy path {str(p)!r} is neither a policy folder nor its policy.zip")
    if (p / "meta.json").is_file() and not (p / "policy.zip").is_file():
        from .shield import load_shielded_policy  # a shield folder: meta.json naming its base policy

        return load_shielded_policy(p, env=env, device=device)
    missing = [f for f in _REQUIRED if not (p / f).is_file()]
    if missing:
        raise CheckpointError(f"policy folder {str(p)!r} lacks {', '.join(missing)} (expected {', '.join(_REQUIRED)})")
    try:
        meta = json.loads((p / "meta.json").read_text())
    except (OSError, ValueError) as exc:
        raise CheckpointError(f"{str(p / 'meta.json')!r} is not valid JSON: {exc}") from exc
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise CheckpointError(f"{str(p / 'meta.json')!r} is not a {FORMAT} policy description "
                              f"(format {meta.get('format') if isinstance(meta, dict) else None!r})")
    cls_name = meta.get("sb3_class")
    if cls_name not in ("PPO", "SAC", "A2C", "TD3"):
        raise CheckpointError(f"{str(p / 'meta.json')!r}: unknown sb3_class {cls_name!r}")
    try:
        sb3 = require("stable_baselines3", "train")
    except MissingExtraError:
        if not (p / "actor.npz").is_file():
            raise
        from .numpy_policy import load_numpy_policy  # the shipped numpy copy: no torch needed

        return load_numpy_policy(p, env=env)
    try:
        model = getattr(sb3, cls_name).load(p / "policy.zip", device=device)
    except Exception as exc:  # BadZipFile, KeyError, RuntimeError, pickle errors ...
        raise CheckpointError(f"{str(p / 'policy.zip')!r} could not be loaded as an SB3 {cls_name} model: "
                              f"{type(exc).__name__}: {exc}") from exc
    members = []
    for i in range(1, int(meta.get("ensemble_size", 1))):
        f = p / f"policy_{i}.zip"
        if not f.is_file():
            raise CheckpointError(f"policy folder {str(p)!r} lacks {f.name} (ensemble_size {meta['ensemble_size']})")
        try:
            members.append(getattr(sb3, cls_name).load(f, device=device))
        except Exception as exc:
            raise CheckpointError(f"{str(f)!r} could not be loaded as an SB3 {cls_name} model: "
                                  f"{type(exc).__name__}: {exc}") from exc
        if members[-1].observation_space.shape != model.observation_space.shape:
            raise CheckpointError(f"{str(f)!r}: ensemble member with other observation shape")
    normalizer = ObsNormalizer.load(p / "obs_norm.npz")
    obs_shape = tuple(model.observation_space.shape)
    if list(obs_shape) != list(meta.get("observation_shape", [])) or normalizer.mean.shape != obs_shape:
        raise CheckpointError(f"policy folder {str(p)!r} is inconsistent: model observations {obs_shape}, "
                              f"meta.json {meta.get('observation_shape')}, normaliser {normalizer.mean.shape}")
    if list(model.action_space.shape) != list(meta.get("action_shape", [])):
        raise CheckpointError(f"policy folder {str(p)!r} is inconsistent: model actions "
                              f"{model.action_space.shape}, meta.json {meta.get('action_shape')}")
    policy = SavedPolicy(model, normalizer, meta, p, members)
    if env is not None:
        check_spaces(policy, env)
    return policy


def check_spaces(policy: SavedPolicy, env) -> None:
    """Raise :class:`CheckpointError` unless ``env``'s spaces equal the policy's (shape and bounds)."""
    for what, mine, theirs in (("observation", policy.observation_space, env.observation_space),
                               ("action", policy.action_space, env.action_space)):
        same = (tuple(mine.shape) == tuple(theirs.shape)
                and np.allclose(np.asarray(mine.low, float), np.asarray(theirs.low, float))
                and np.allclose(np.asarray(mine.high, float), np.asarray(theirs.high, float)))
        if not same:
            raise CheckpointError(f"policy {policy.name!r} was trained for {what} space {mine}, "
                                  f"the env has {theirs}")
