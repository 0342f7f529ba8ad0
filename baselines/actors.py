"""The actors of saved policies: the deterministic action of an MLP as a numpy (or compiled) forward pass.

:class:`NumpyActor` reads the weights out of an SB3 model (PPO/A2C Gaussian mean, SAC's squashed mean)
or out of ``actor.npz``; :class:`StackedActors` runs an ensemble of one architecture as batched matmuls;
one observation goes through :mod:`baselines._mlp_nb` (numba, extra ``fast``) when available
(:func:`single_action`). :func:`mean_actor_action` is the one action rule of
:class:`~baselines.sb3_policy.SavedPolicy` and :class:`~baselines.numpy_policy.NumpyPolicy`.
"""

from __future__ import annotations

import numpy as np

from pkm_env.envs import compiled_backend_active

from .errors import CheckpointError, require
from .normalization import ObsNormalizer

try:  # the compiled pass for one observation (extra "fast")
    from . import _mlp_nb
except ImportError:
    _mlp_nb = None

__all__ = ["NumpyActor", "StackedActors", "single_action", "mean_actor_action", "compiled_single_call",
           "bound_single_action", "WEIGHT_FORMATS"]

#: the ``weight_format`` values of a policy folder's ``meta.json``: float32 weights (absent: the default) or
#: int16 steps per output row (``training.ship --int16``)
WEIGHT_FORMATS = ("float32", "int16-rows")


_ACTIVATIONS = {"Tanh": np.tanh, "ReLU": lambda x: np.maximum(x, 0.0), "Identity": lambda x: x,
                "ELU": lambda x: np.where(x > 0, x, np.expm1(np.minimum(x, 0.0))),
                "LeakyReLU": lambda x: np.where(x > 0, x, 0.01 * x)}


def _compiled_forward(layers, squash: bool, low, high):
    """``(forward_one, policy_one, args)`` of :mod:`baselines._mlp_nb` for stacked ``layers``, or None.

    ``layers``: ``[(W (K, in, out), b (K, 1, out), activation), ...]``. None without numba (extra
    ``fast``), with ``PKM_ENV_BACKEND=numpy``, for squashed (SAC) actors and for other than three layers.
    """
    if _mlp_nb is None or not compiled_backend_active():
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
        nn = require("torch.nn", "train")       # only an SB3 model (which needs torch) is passed here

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


def _rule_actor(actors: list, stacked):
    """The one actor :func:`mean_actor_action` runs: the stacked ensemble, the single actor, or None (a mean)."""
    return stacked if stacked is not None else (actors[0] if len(actors) == 1 else None)


def compiled_single_call(actors: list, stacked, normalizer: ObsNormalizer, weight_format: str = "float32",
                         where: str = "the policy"):
    """``(policy_one, args)``: the compiled pass :func:`mean_actor_action` takes for one raw observation, or None.

    ``policy_one(obs, *args)`` for ``obs`` (D,) float32 is then what :func:`mean_actor_action` returns for it
    (the same arithmetic on the same weights, bound once and packed into three arrays by
    :func:`baselines._mlp_nb.pack_policy`: a policy's ``predict`` skips the lookups and most of numba's
    argument checks per step). ``weight_format`` (a policy folder's ``meta.json`` key, :data:`WEIGHT_FORMATS`):
    ``"int16-rows"`` for a network shipped with int16 weights, which then takes
    :func:`baselines._mlp_nb.policy_packed_int16` (half the bytes; equal to the float32 pass to round-off);
    ``where`` names the folder in the errors (CheckpointError: an unknown format, weights off the int16 grid).
    None where that rule takes numpy (no numba, members of other architectures, a SAC actor, ...).
    """
    if weight_format not in WEIGHT_FORMATS:
        raise CheckpointError(f"{where}: weight_format must be one of {', '.join(WEIGHT_FORMATS)}, "
                              f"got {weight_format!r}")
    if any(a is None for a in actors):
        return None
    one = getattr(_rule_actor(actors, stacked), "_one", None)
    if one is None:
        return None
    _, _, args = one
    packed = _mlp_nb.pack_policy(*normalizer.float64_stats, *args)
    if weight_format == "int16-rows":
        try:
            return _mlp_nb.policy_packed_int16, _mlp_nb.pack_policy_int16(*packed)
        except ValueError as exc:
            raise CheckpointError(f"{where}: meta.json says weight_format 'int16-rows', but {exc}") from None
    return _mlp_nb.policy_packed, packed


def bound_single_action(single, obs_shape: tuple, obs):
    """``(obs as float32, action)`` by the bound pass ``single`` of :func:`compiled_single_call`, or None.

    None when ``single`` is None or ``obs`` is not one observation of shape ``obs_shape``: the caller then
    checks ``obs`` and takes :func:`mean_actor_action`, whose result for one observation this equals.
    """
    if single is None:
        return None
    x = np.asarray(obs, dtype=np.float32)
    if x.shape != obs_shape:
        return None
    policy_one, args = single
    return x, policy_one(x, *args)


def mean_actor_action(actors: list, stacked, normalizer: ObsNormalizer, obs: np.ndarray) -> np.ndarray:
    """Mean deterministic action of numpy ``actors`` (their ``stacked`` form, or None) for raw ``obs`` (..., D).

    One observation through one actor or a stacked ensemble takes the compiled pass (:func:`single_action`);
    otherwise numpy: the stacked ensemble, the single actor, or the mean over actors of other architectures.
    Used by :class:`~baselines.sb3_policy.SavedPolicy` and :class:`baselines.numpy_policy.NumpyPolicy` alike.
    """
    actor = _rule_actor(actors, stacked)
    if actor is not None:
        action = single_action(actor, normalizer, obs)
        return actor(normalizer.normalize(obs)) if action is None else action
    z = normalizer.normalize(obs)
    return np.mean([a(z) for a in actors], axis=0).astype(np.float32)
