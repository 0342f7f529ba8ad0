"""One observation through a (stacked) MLP actor, compiled with numba (optional ``fast`` extra).

``baselines.policies`` runs a single observation through this instead of numpy: numpy's per-call
overhead on 128-wide layers is ~25 us for a 5-member ensemble, this takes a few us. ``tanh`` is
Eigen's rational approximation for float32 (``generic_fast_tanh_float``: |error| < 3e-7 on the real
line, tested against ``numpy.tanh``), so actions equal the numpy forward pass to float32 round-off.
The members of an ensemble go through their layers one at a time, into three buffers allocated once per call
(no stacked intermediates): the same arithmetic as the stacked pass it replaced, to the bit (tested). The
second layer of a 256x256 network reads 256 kB of weights per call, which bounds its time (~1.7 us).
A network shipped with int16 weights (``training.ship --int16``: every weight on a grid of 65535 steps per
output row, :func:`baselines.int16_weights.quantize_rows`) goes through :func:`policy_packed_int16`, which reads
the int16 steps and one float32 scale per row instead of float32 weights: half the bytes, the same network to
float32 round-off.
Import fails cleanly without numba.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .int16_weights import quantize_rows

__all__ = ["ACTIVATION_CODES", "forward_one", "fast_tanh", "pack_policy", "pack_policy_int16", "policy_packed",
           "policy_packed_int16"]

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


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _activate(out, act):
    """``out`` (n,) float32 <- act(out) in place, for an activation code of :data:`ACTIVATION_CODES` (0: none).

    One branch-free loop per code (``fmin``/``fmax``, no zero-division check), vectorised, with the same float64
    arithmetic per element as a scalar loop: the same bits.
    """
    if act == 1:
        for j in range(out.shape[0]):
            out[j] = np.float32(_tanh(np.float64(out[j])))
    elif act == 2:
        for j in range(out.shape[0]):
            out[j] = np.fmax(out[j], np.float32(0.0))


@njit(cache=True, fastmath=True, error_model="numpy")
def _dense(h, W, b, act, out):
    """``out`` (n_out,) float32 <- act(W @ h + b) for one member: W (n_out, n_in), h (n_in,), b (n_out,) float32.

    The dot products first (a scalar accumulator per output: vectorised over the inputs), then the activation
    in its own loop (:func:`_activate`: vectorised too, the same bits as a scalar loop). Writes into ``out`` (no
    allocation).
    """
    n_out, n_in = W.shape
    for j in range(n_out):
        acc = np.float32(0.0)
        for i in range(n_in):
            acc += W[j, i] * h[i]
        out[j] = acc + b[j]
    _activate(out, act)


@njit(cache=True)
def _layer(h, W, b, act):
    """(K, n_in) -> (K, n_out) float32 for stacked weights W (K, n_out, n_in), b (K, 1, n_out).

    :func:`_dense` member by member.
    """
    K, n_out, _ = W.shape
    out = np.empty((K, n_out), np.float32)
    for k in range(K):
        _dense(h[k], W[k], b[k, 0], act, out[k])
    return out


@njit(cache=True)
def _mean_of_members(x, W1, b1, a1, W2, b2, a2, W3, b3, a3, low, high):
    """Mean over the K members of ``clip(MLP_k(x), low, high)`` for one x (D,) float32 -> (A,) float32.

    Each member's three :func:`_dense` layers into three buffers allocated once; W (K, n_out, n_in) as
    :func:`_layer` takes them, b (K, n_out). The clipped actions are summed over the members in order and
    divided by K in float32.
    """
    K, H1 = W1.shape[0], W1.shape[1]
    H2, A = W2.shape[1], W3.shape[1]
    h1 = np.empty(H1, np.float32)
    h2 = np.empty(H2, np.float32)
    y = np.empty(A, np.float32)
    out = np.zeros(A, np.float32)
    for k in range(K):
        _dense(x, W1[k], b1[k], a1, h1)
        _dense(h1, W2[k], b2[k], a2, h2)
        _dense(h2, W3[k], b3[k], a3, y)
        for j in range(A):
            out[j] += min(max(y[j], low[j]), high[j])
    for j in range(A):
        out[j] = out[j] / np.float32(K)
    return out


@njit(cache=True)
def forward_one(x, W1, b1, a1, W2, b2, a2, W3, b3, a3, low, high):
    """Mean over the K members of ``clip(MLP_k(x), low, high)``; x (D,) float32, three dense layers.

    W1 (K, H1, D), W2 (K, H2, H1), W3 (K, A, H2) as :func:`_layer` takes them; b1..b3 (K, 1, width);
    a1..a3 activation codes.
    """
    return _mean_of_members(x, W1, b1[:, 0], a1, W2, b2[:, 0], a2, W3, b3[:, 0], a3, low, high)


@njit(cache=True, inline="always")
def _normalised(obs, mean, std, clip):
    """``clip((obs - mean) / std)`` of a raw observation (D,) float32 -> (D,) float32.

    The arithmetic is float64, cast to float32, as :meth:`baselines.normalization.ObsNormalizer.normalize`.
    """
    x = np.empty(obs.shape[0], np.float32)
    for i in range(obs.shape[0]):
        x[i] = np.float32(min(max((np.float64(obs[i]) - mean[i]) / std[i], -clip), clip))
    return x


@njit(cache=True)
def policy_one(obs, mean, std, clip, W1, b1, a1, W2, b2, a2, W3, b3, a3, low, high):
    """:func:`forward_one` of the normalised raw observation ``obs`` (D,): ``clip((obs - mean) / std)``."""
    return forward_one(_normalised(obs, mean, std, clip), W1, b1, a1, W2, b2, a2, W3, b3, a3, low, high)


def pack_policy(mean, std, clip, W1, b1, a1, W2, b2, a2, W3, b3, a3, low, high):
    """The arguments of :func:`policy_one` (after ``obs``) as the three arrays of :func:`policy_packed`.

    Returns ``(weights, stats, layout)``: ``weights`` float32, W1, b1, W2, b2, W3, b3, low, high raveled
    one after the other; ``stats`` float64, mean (D,), std (D,), clip; ``layout`` int64, ``(K, D, H1, H2,
    A, a1, a2, a3)``: members, input, hidden and action widths, activation codes. One call then checks and
    unboxes 4 arguments instead of 15 (numba's dispatch: ~0.5 us against ~1 us a step).
    """
    K, H1, D = W1.shape
    H2, A = W2.shape[1], W3.shape[1]
    if W2.shape != (K, H2, H1) or W3.shape != (K, A, H2) or np.shape(mean) != (D,) or np.shape(std) != (D,):
        raise ValueError(f"pack_policy: inconsistent layer shapes {W1.shape}, {W2.shape}, {W3.shape} for "
                         f"observations of {np.shape(mean)}")
    weights = np.concatenate([np.asarray(a, np.float32).ravel() for a in (W1, b1, W2, b2, W3, b3, low, high)])
    stats = np.concatenate([np.asarray(mean, np.float64), np.asarray(std, np.float64), [float(clip)]])
    return weights, stats, np.array([K, D, H1, H2, A, a1, a2, a3], np.int64)


@njit(cache=True, inline="always")
def _unpacked(weights, layout):
    """The layers of :func:`pack_policy`'s ``weights`` as views: W1, b1, W2, b2, W3, b3, low, high.

    W (K, n_out, n_in) as :func:`_layer` takes them, b (K, n_out), low and high (A,).
    """
    K, D, H1, H2, A = layout[0], layout[1], layout[2], layout[3], layout[4]
    o = 0
    W1 = weights[o:o + K * H1 * D].reshape((K, H1, D))
    o += K * H1 * D
    b1 = weights[o:o + K * H1].reshape((K, H1))
    o += K * H1
    W2 = weights[o:o + K * H2 * H1].reshape((K, H2, H1))
    o += K * H2 * H1
    b2 = weights[o:o + K * H2].reshape((K, H2))
    o += K * H2
    W3 = weights[o:o + K * A * H2].reshape((K, A, H2))
    o += K * A * H2
    b3 = weights[o:o + K * A].reshape((K, A))
    o += K * A
    return W1, b1, W2, b2, W3, b3, weights[o:o + A], weights[o + A:o + 2 * A]


@njit(cache=True)
def policy_packed(obs, weights, stats, layout):
    """:func:`policy_one` with its arguments packed by :func:`pack_policy`: the same arithmetic, the same bits."""
    D = layout[1]
    W1, b1, W2, b2, W3, b3, low, high = _unpacked(weights, layout)
    x = _normalised(obs, stats[:D], stats[D:2 * D], stats[2 * D])
    return _mean_of_members(x, W1, b1, layout[5], W2, b2, layout[6], W3, b3, layout[7], low, high)


@njit(cache=True, fastmath=True, error_model="numpy")
def _dense_int16(h, Q, s, b, act, out):
    """:func:`_dense` with int16 steps ``Q`` (n_out, n_in) and row scales ``s`` (n_out,): ``act((Q @ h) * s + b)``.

    Each step is widened to float32 in the dot product's vectorised loop (exact: |Q| <= 32767), then the sum is
    scaled once per output; then :func:`_activate`.
    """
    n_out, n_in = Q.shape
    for j in range(n_out):
        acc = np.float32(0.0)
        for i in range(n_in):
            acc += np.float32(Q[j, i]) * h[i]
        out[j] = acc * s[j] + b[j]
    _activate(out, act)


def pack_policy_int16(weights, stats, layout):
    """The four arrays of :func:`policy_packed_int16` from :func:`pack_policy`'s three.

    Returns ``(steps, scales, stats, layout)``: ``steps`` int16, Q1, Q2, Q3 of
    :func:`~baselines.int16_weights.quantize_rows` raveled one after the other; ``scales`` float32, s1, b1, s2, b2,
    s3, b3, low, high. Raises ValueError if a weight is not on its row's int16 grid (within 1e-6 of the row's
    largest magnitude): such a network was not shipped with ``--int16``, and rounding it here would change it.
    """
    W1, b1, W2, b2, W3, b3, low, high = _unpacked(weights, layout)           # views of weights, as policy_packed
    steps, scales = [], []
    for i, (W, b) in enumerate(((W1, b1), (W2, b2), (W3, b3)), start=1):
        Q, s = quantize_rows(W)
        off = np.abs(Q.astype(np.float64) * s[..., None] - W).max(axis=-1)
        if np.any(off > 1e-6 * np.abs(W).max(axis=-1)):
            raise ValueError(f"layer {i}'s weights are not on an int16 grid per row (up to {float(off.max()):.3g} "
                             "off); ship the network with --int16 first")
        steps.append(Q.ravel())
        scales += [s.ravel(), b.ravel()]
    scales += [low, high]
    return np.concatenate(steps), np.concatenate(scales).astype(np.float32), stats, layout


@njit(cache=True)
def policy_packed_int16(obs, steps, scales, stats, layout):
    """:func:`policy_packed` for a network with int16 weights (:func:`pack_policy_int16`'s arrays).

    The same normalisation, activations, clipping and mean over the members as :func:`policy_packed`; each layer
    by :func:`_dense_int16`. Equal to the float32 pass on the grid weights to float32 round-off (tested).
    """
    K, D, H1, H2, A = layout[0], layout[1], layout[2], layout[3], layout[4]
    Q1 = steps[:K * H1 * D].reshape((K, H1, D))
    o = K * H1 * D
    Q2 = steps[o:o + K * H2 * H1].reshape((K, H2, H1))
    o += K * H2 * H1
    Q3 = steps[o:o + K * A * H2].reshape((K, A, H2))
    s1 = scales[:K * H1].reshape((K, H1))
    o = K * H1
    b1 = scales[o:o + K * H1].reshape((K, H1))
    o += K * H1
    s2 = scales[o:o + K * H2].reshape((K, H2))
    o += K * H2
    b2 = scales[o:o + K * H2].reshape((K, H2))
    o += K * H2
    s3 = scales[o:o + K * A].reshape((K, A))
    o += K * A
    b3 = scales[o:o + K * A].reshape((K, A))
    o += K * A
    low, high = scales[o:o + A], scales[o + A:o + 2 * A]
    x = _normalised(obs, stats[:D], stats[D:2 * D], stats[2 * D])
    h1 = np.empty(H1, np.float32)
    h2 = np.empty(H2, np.float32)
    y = np.empty(A, np.float32)
    out = np.zeros(A, np.float32)
    for k in range(K):
        _dense_int16(x, Q1[k], s1[k], b1[k], layout[5], h1)
        _dense_int16(h1, Q2[k], s2[k], b2[k], layout[6], h2)
        _dense_int16(h2, Q3[k], s3[k], b3[k], layout[7], y)
        for j in range(A):
            out[j] += min(max(y[j], low[j]), high[j])
    for j in range(A):
        out[j] = out[j] / np.float32(K)
    return out
