"""int16 weights per output row: a network whose weights take half the bytes (``training.ship --int16``).

Each output row of a dense layer gets one float32 scale ``s`` (its largest weight in magnitude over
:data:`INT16_STEPS`) and each weight becomes the nearest of the 65535 steps ``Q * s``, ``Q`` an int16: it moves by
at most ``s / 2`` (1.5e-5 of the row's largest weight). :func:`round_actor_weights` writes those values into the
actor of an SB3 model, so the shipped network *is* the rounded one, in ``policy.zip``, ``actor.npz`` and ONNX
alike, and is evaluated as such; the compiled pass for one observation
(:func:`baselines._mlp_nb.policy_packed_int16`) then reads the int16 steps and the scales instead of float32
weights. numpy only (no numba, no torch at import).
"""

from __future__ import annotations

import numpy as np

__all__ = ["INT16_STEPS", "quantize_rows", "round_actor_weights"]

#: the int16 step of a row's largest weight in magnitude
INT16_STEPS = 32767


def quantize_rows(W) -> tuple:
    """``(Q, s)``: weights ``W`` (..., n_out, n_in) as int16 steps ``Q`` and float32 row scales ``s`` (..., n_out).

    ``W ~ Q * s[..., None]``, ``Q`` of ``W``'s shape, one scale per output row: ``s`` is the row's largest
    magnitude over :data:`INT16_STEPS` (1 for a row of zeros), so each weight moves by at most half a step, ``s / 2``
    (the float32 value of ``Q * s`` a shipped network stores adds half an ulp of the weight). Weights already on
    such a grid (``float32(Q * s)``, as a network shipped with ``--int16`` stores them) give back the same ``Q``.
    Raises ValueError for non-finite weights.
    """
    W = np.asarray(W, np.float32)
    if W.ndim < 2 or not np.all(np.isfinite(W)):
        raise ValueError(f"quantize_rows: W must be a finite (..., n_out, n_in) array, got shape {W.shape}")
    m = np.abs(W).max(axis=-1)
    s = (np.where(m > 0, m, np.float32(1.0)) / np.float32(INT16_STEPS)).astype(np.float32)
    return np.rint(W.astype(np.float64) / s[..., None]).astype(np.int16), s      # the nearest step, exactly


def _actor_linears(model) -> list:
    """The ``torch.nn.Linear`` layers of an SB3 model's deterministic action, input to output.

    PPO/A2C: ``mlp_extractor.policy_net`` then ``action_net``; SAC/TQC: ``actor.latent_pi`` then ``actor.mu``.
    """
    import torch.nn as nn

    policy = model.policy
    actor = getattr(policy, "actor", None)
    hidden, head = (actor.latent_pi, actor.mu) if actor is not None else (policy.mlp_extractor.policy_net,
                                                                          policy.action_net)
    return [m for m in hidden if isinstance(m, nn.Linear)] + [head]


def round_actor_weights(model) -> int:
    """Replace every weight of ``model``'s actor (an SB3 model) by its int16 step value, in place.

    The biases stay float32. Returns the number of weights rounded. The largest change of a weight is half its
    row's step (:func:`quantize_rows`); the value network and the optimiser state are not touched.
    """
    import torch

    n = 0
    with torch.no_grad():
        for lin in _actor_linears(model):
            Q, s = quantize_rows(lin.weight.detach().cpu().numpy())
            rounded = Q.astype(np.float32) * s[:, None]           # float32(Q * s): one rounding
            lin.weight.copy_(torch.from_numpy(rounded).to(lin.weight.dtype))
            n += Q.size
    return n
