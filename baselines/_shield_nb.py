"""The prediction of :class:`baselines.shield.LookaheadShield` compiled with numba (optional ``fast`` extra).

The same computation as ``LookaheadShield.predict_outcome`` (numpy, through :func:`pkm_env.evaluator.evaluate`),
evaluated sample by sample with the evaluator's compiled robot sample
:func:`pkm_env.evaluator.numba_backend.sample` (inlined), and the whole filter (check the policy's
command, else score the candidates) in one call, so that a step costs microseconds.
``tests/baselines/test_shield.py`` checks both backends against each other and against the public
``Robot`` API. Import fails cleanly without numba; the shield then uses numpy.

numba's cache of these kernels is kept fresh by :func:`pkm_env.evaluator.cache.guard` (called at the end
of this module): an edit of the evaluator recompiles them, nothing has to be touched by hand.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pkm_env.evaluator import cache
from pkm_env.evaluator.numba_backend import FM, effort_ratio_peak, quintic_nb, sample, sgn, unpack_robot

__all__ = ["outcome_nb", "filter_nb"]


@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def _at(kc, X0, dX, T, t, z0, z1, z2, zd0, zd1, zd2, a0, a1, a2):
    """The robot at time ``t`` of the path with the given zeta state: ``reach, kappa, det, peak ratio``."""
    sq, ds, dds = quintic_nb(min(max(t / T, 0.0), 1.0))
    ds = ds / T
    dds = dds / (T * T)
    px, py, al = X0[0] + sq * dX[0], X0[1] + sq * dX[1], X0[2] + sq * dX[2]
    reach, kap, det, singular, e0, e1, e2, e3, e4, e5, _td0, _td1, _td2, _q0, _q1, _q2 = sample(
        kc, px, py, math.cos(al), math.sin(al), ds * dX[0], ds * dX[1], ds * dX[2],
        dds * dX[0], dds * dX[1], dds * dX[2], z0, z1, z2, zd0, zd1, zd2, a0, a1, a2)
    if not reach:
        return False, 0.0, np.nan, np.inf
    if singular:
        return True, kap, det, np.inf
    peak = effort_ratio_peak(kc, e0, e1, e2, e3, e4, e5)
    if peak != peak:
        peak = np.inf
    return True, kap, det, peak


@njit(cache=True, fastmath=FM, error_model="numpy")
def outcome_nb(kv, X0, dX, T, t0, z, v0, V1, S, dt, unsafe, peak, kmin):
    """Prediction for the candidate commands ``V1`` (C, 3) [m/s] from zeta ``z``, zetadot ``v0`` at ``t0``.

    ``kv``: ``np.array`` of the robot's :class:`pkm_env.evaluator.RobotConstants`; ``S`` (P,) [s] the
    instants after now (> 0, ascending). Writes ``unsafe, peak, kmin`` (C,).
    """
    _outcome(unpack_robot(kv), X0, dX, T, t0, z, v0, V1, S, dt, unsafe, peak, kmin)


@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def _outcome(kc, X0, dX, T, t0, z, v0, V1, S, dt, unsafe, peak, kmin):
    """:func:`outcome_nb` with the constants unpacked."""
    zmax = kc.zeta_max
    _r, _k, det_now, _p = _at(kc, X0, dX, T, t0, z[0], z[1], z[2], v0[0], v0[1], v0[2], 0.0, 0.0, 0.0)
    s_now = sgn(det_now)
    for c in range(V1.shape[0]):
        a = ((V1[c, 0] - v0[0]) / dt, (V1[c, 1] - v0[1]) / dt, (V1[c, 2] - v0[2]) / dt)
        bad, pk, km = False, 0.0, np.inf
        for p in range(S.shape[0]):
            s = S[p]
            if s <= dt + 1e-12:         # on the ramp to the command (constant zetaddot)
                hs = 0.5 * s * s
                z0_, z1_, z2_ = z[0] + v0[0] * s + a[0] * hs, z[1] + v0[1] * s + a[1] * hs, z[2] + v0[2] * s + a[2] * hs
                v0_, v1_, v2_ = v0[0] + a[0] * s, v0[1] + a[1] * s, v0[2] + a[2] * s
                a0_, a1_, a2_ = a[0], a[1], a[2]
            else:                       # the command held
                hd, sd = 0.5 * dt, s - dt
                z0_ = z[0] + (v0[0] + V1[c, 0]) * hd + V1[c, 0] * sd
                z1_ = z[1] + (v0[1] + V1[c, 1]) * hd + V1[c, 1] * sd
                z2_ = z[2] + (v0[2] + V1[c, 2]) * hd + V1[c, 2] * sd
                v0_, v1_, v2_ = V1[c, 0], V1[c, 1], V1[c, 2]
                a0_, a1_, a2_ = 0.0, 0.0, 0.0
            if abs(z0_) > zmax or abs(z1_) > zmax or abs(z2_) > zmax:
                bad = True
            reach, kap, det, r = _at(kc, X0, dX, T, t0 + s, z0_, z1_, z2_, v0_, v1_, v2_, a0_, a1_, a2_)
            if not reach or sgn(det) != s_now:
                bad = True
            pk = max(pk, r)
            km = min(km, kap)
        unsafe[c], peak[c], kmin[c] = bad, pk, km


@njit(cache=True, fastmath=FM, error_model="numpy")
def filter_nb(kv, X0, dX, T, t0, obs, action, S, dt, zmax, vmax, dirs, cfg, out):
    """The whole filter of ``LookaheadShield.filter`` for the policy's ``action`` (3,) at ``obs`` (D,).

    ``obs[0:3] * zmax`` is zeta [m] and ``obs[3:6] * vmax`` zetadot [m/s]; ``cfg`` = (rigidity_floor,
    effort_margin, accel_step, effort_weight, dead_weight, closeness_weight). Writes the chosen command
    (3,) [1] into ``out`` (float32); returns True if it replaced the (clipped) action.
    """
    kc = unpack_robot(kv)
    floor, margin, step, w_eff, w_dead, w_close = cfg[0], cfg[1], cfg[2], cfg[3], cfg[4], cfg[5]
    z, v0 = np.empty(3), np.empty(3)
    C = 1 + dirs.shape[0]
    cands = np.empty((C, 3))
    for m in range(3):
        z[m] = np.float64(obs[m]) * zmax
        v0[m] = np.float64(obs[3 + m]) * vmax
        cands[0, m] = min(max(np.float64(action[m]), -1.0), 1.0)
    unsafe, peak, kmin = np.empty(C, np.bool_), np.empty(C), np.empty(C)
    _outcome(kc, X0, dX, T, t0, z, v0, cands[:1] * vmax, S, dt, unsafe, peak, kmin)
    if not (unsafe[0] or peak[0] > margin or kmin[0] < floor):
        for m in range(3):
            out[m] = cands[0, m]
        return False
    for c in range(1, C):
        for m in range(3):
            cands[c, m] = min(max(np.float64(obs[3 + m]) + step * dirs[c - 1, m], -1.0), 1.0)
    _outcome(kc, X0, dX, T, t0, z, v0, cands * vmax, S, dt, unsafe, peak, kmin)
    best, best_score = 0, -np.inf
    for c in range(C):
        close = abs(cands[c, 0] - cands[0, 0]) + abs(cands[c, 1] - cands[0, 1]) + abs(cands[c, 2] - cands[0, 2])
        score = (min(kmin[c], 1.0) - w_eff * max(peak[c] - margin, 0.0) - (w_dead if unsafe[c] else 0.0)
                 - w_close * close)
        if score > best_score:
            best, best_score = c, score
    for m in range(3):
        out[m] = cands[best, m]
    return True


cache.guard(__name__.rsplit(".", 1)[-1], [outcome_nb, filter_nb])
