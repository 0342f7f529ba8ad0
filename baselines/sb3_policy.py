"""The SB3 policy of a policy folder: :class:`SavedPolicy` and :func:`load_sb3_policy` (extra ``train``).

``SavedPolicy.predict(obs, deterministic=True) -> (action, None)`` follows SB3's signature on raw env
observations; deterministic actions of plain MLPs go through the numpy (or compiled) actors of
:mod:`baselines.actors`, the rest through ``model.predict``. Most callers use
:func:`baselines.policies.load_policy`, which also reads shield folders and the torch-free copy.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .actors import NumpyActor, StackedActors, bound_single_action, compiled_single_call, mean_actor_action
from .errors import CheckpointError, require
from .normalization import ObsNormalizer
from .policy_folder import check_spaces, checked_observation, stroke_guard_from_meta

__all__ = ["SavedPolicy", "load_sb3_policy"]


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
        self._single = compiled_single_call([self.fast] + self.members_fast, self.stacked, normalizer,
                                            meta.get("weight_format", "float32"),
                                            where=f"policy folder {str(self.path)!r}")
        self._obs_shape = tuple(self.observation_space.shape)

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        """Action for raw observation(s), SB3-style.

        obs : (D,) or (n, D) array_like, the env's raw observations.
        Returns ``(action, None)``: action (A,) or (n, A) float32 in the action space. Deterministic
        actions of plain MLP policies use the numpy forward pass :class:`NumpyActor` (equal to SB3's to
        float32 round-off); the rest goes through ``model.predict``.
        """
        bound = bound_single_action(self._single, self._obs_shape, obs) if deterministic else None
        if bound is not None:                                        # one observation, compiled
            obs, action = bound
        else:
            obs = checked_observation(self, obs)
            actors = [self.fast] + self.members_fast
            if deterministic and all(a is not None for a in actors):   # the numpy (or compiled) forward pass
                action = mean_actor_action(actors, self.stacked, self.normalizer, obs)
            else:
                z = self.normalizer.normalize(obs)
                action, _ = self.model.predict(z, deterministic=deterministic)
                if self.members:
                    action = np.mean([action] + [m.predict(z, deterministic=deterministic)[0]
                                                 for m in self.members], axis=0)
        if self.guard is not None:
            action = self.guard(obs, action)
        return np.asarray(action, dtype=np.float32), None

    def reset(self, task=None) -> None:
        """Nothing to do (a learned policy is memoryless); present for the planner-policy interface."""

    def __repr__(self) -> str:
        return f"SavedPolicy({self.name!r}, algo={self.meta.get('algo')!r}, path={str(self.path)!r})"


def _sb3_class(sb3, cls_name: str):
    """The SB3 algorithm class ``cls_name``: from ``stable_baselines3``, else from ``sb3_contrib`` (TQC)."""
    cls = getattr(sb3, cls_name, None)
    if cls is None:
        cls = getattr(require("sb3_contrib", "zoo"), cls_name)
    return cls


def load_sb3_policy(p: Path, meta: dict, sb3, *, env=None, device: str = "cpu") -> SavedPolicy:
    """The :class:`SavedPolicy` of the policy folder ``p`` whose checked ``meta.json`` is ``meta``.

    Parameters
    ----------
    p : Path
        The policy folder (see :func:`baselines.policy_folder.read_policy_meta`).
    meta : dict
        Its ``meta.json``, as :func:`~baselines.policy_folder.read_policy_meta` returns it.
    sb3 : module
        ``stable_baselines3`` (extra ``train``).
    env : gymnasium.Env, optional
        If given, its observation and action spaces must equal those the policy was trained for.
    device : str
        Torch device for the model.

    Raises
    ------
    CheckpointError
        If a model file is missing or corrupt, the files disagree with ``meta.json`` or the spaces do not match.

    """
    cls_name = meta["sb3_class"]
    cls = _sb3_class(sb3, cls_name)
    try:
        model = cls.load(p / "policy.zip", device=device)
    except Exception as exc:  # BadZipFile, KeyError, RuntimeError, pickle errors ...
        raise CheckpointError(f"{str(p / 'policy.zip')!r} could not be loaded as an SB3 {cls_name} model: "
                              f"{type(exc).__name__}: {exc}") from exc
    members = []
    for i in range(1, int(meta.get("ensemble_size", 1))):
        f = p / f"policy_{i}.zip"
        if not f.is_file():
            raise CheckpointError(f"policy folder {str(p)!r} lacks {f.name} (ensemble_size {meta['ensemble_size']})")
        try:
            members.append(cls.load(f, device=device))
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
