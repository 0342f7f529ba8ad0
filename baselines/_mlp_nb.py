"""One observation through a (stacked) MLP actor, compiled with numba (optional ``fast`` extra).

``baselines.policies`` runs a single observation through this instead of numpy: numpy's per-call
overhead on 128-wide layers is ~25 us for a 5-member ensemble, this takes a few us. ``tanh`` is
Eigen's rational approximation for float32 (``generic_fast_tanh_float``: |error| < 3e-7 on the real
line, tested against ``numpy.tanh``), so actions equal the numpy forward pass to float32 round-off.
Import fails cleanly without numba.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["ACTIVATION_CODES", "forward_one", "fast_tanh"]

#: activation name -> code understood by :func:`forward_one`
ACTIVATION_CODES = {"Identity": 0, "Tanh": 1, "ReLU": 2}


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _tanh(x):
    c = 7.90531110763549805
    x = np.fmin(np.fmax(x, -c), c)
    x2 = x * x
    p = x2 * -2.76076847742355e-16 + 2.00018790482477e-13
    p = p * x2 - 8.60467152213735e-11
    p = p * x2 + 5.12229709037114e-08
    p = p * x2 + 1.48572235717979e-05
    p = p * x2 + 6.37261928875436e-04
    p = p * x2 + 4.89352455891786e-03
    q = x2 * 1.19825839466702e-06 + 1.18534705686654e-04
    q = q * x2 + 2.26843463243900e-03
    q = q * x2 + 4.89352518554385e-03
    return x * p / q


@njit(cache=True, fastmath=True, error_model="numpy")
def fast_tanh(x):
    """Elementwise :func:`_tanh` of a float64 array (for tests)."""
    out = np.empty_like(x)
    for i in range(x.size):
        out.flat[i] = _tanh(x.flat[i])
    return out


@njit(cache=True, fastmath=True, error_model="numpy")
def _layer(h, W, b, act):
    """(K, n_in) -> (K, n_out) float32 for stacked weights W (K, n_out, n_in), b (K, 1, n_out).

    The dot products first, then the activation in its own loop: without a branch in it (no zero-division
    check: ``error_model="numpy"``; ``fmin``/``fmax``) that loop is vectorised too, with the same float64
    arithmetic per element as a scalar loop, so the results are the same bits.
    """
    K, n_out, n_in = W.shape
    out = np.empty((K, n_out), np.float32)
    for k in range(K):
        for j in range(n_out):
            acc = np.float32(0.0)
            for i in range(n_in):          # a dot product with a scalar accumulator: vectorised
                acc += W[k, j, i] * h[k, i]
            out[k, j] = acc + b[k, 0, j]
        if act == 1:
            for j in range(n_out):
                out[k, j] = np.float32(_tanh(np.float64(out[k, j])))
        elif act == 2:
            for j in range(n_out):
                out[k, j] = np.fmax(out[k, j], np.float32(0.0))
    return out


@njit(cache=True)
def forward_one(x, W1, b1, a1, W2, b2, a2, W3, b3, a3, low, high):
    """Mean over the K members of ``clip(MLP_k(x), low, high)``; x (D,) float32, three dense layers."""
    K = W1.shape[0]
    h = np.empty((K, x.shape[0]), np.float32)
    for k in range(K):
        h[k] = x
    h = _layer(_layer(_layer(h, W1, b1, a1), W2, b2, a2), W3, b3, a3)
    out = np.zeros(h.shape[1], np.float32)
    for k in range(K):
        for j in range(h.shape[1]):
            out[j] += min(max(h[k, j], low[j]), high[j])
    return out / np.float32(K)


@njit(cache=True)
def policy_one(obs, mean, std, clip, W1, b1, a1, W2, b2, a2, W3, b3, a3, low, high):
    """:func:`forward_one` of the normalised raw observation ``obs`` (D,): ``clip((obs - mean) / std)``.

    The normalisation is float64 and cast to float32, as :meth:`baselines.normalization.ObsNormalizer.normalize`.
    """
    x = np.empty(obs.shape[0], np.float32)
    for i in range(obs.shape[0]):
        x[i] = np.float32(min(max((np.float64(obs[i]) - mean[i]) / std[i], -clip), clip))
    return forward_one(x, W1, b1, a1, W2, b2, a2, W3, b3, a3, low, high)
