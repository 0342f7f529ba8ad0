"""The prediction of :class:`baselines.shield.LookaheadShield` compiled with numba (optional ``fast`` extra).

The same arithmetic as ``LookaheadShield.predict_outcome`` (numpy, through ``pkm_env.envs._kernel``),
evaluated sample by sample with the env's compiled robot sample ``pkm_env.envs._numba_step.sample``, and
the whole filter (check the policy's command, else score the candidates) in one call, so that a step
costs microseconds. ``tests/baselines/test_shield.py`` checks both backends against each other and
against the public ``Robot`` API. Import fails cleanly without numba; the shield then uses numpy.

numba's on-disk cache (``cache=True``) is keyed on this file only: after editing ``sample`` in
``pkm_env/envs/_numba_step.py`` in a development checkout, touch this file (or delete ``__pycache__``)
so that the shield is recompiled (an install or upgrade rewrites both files).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pkm_env.envs._numba_step import FM, sample, sgn

__all__ = ["constants", "outcome_nb", "filter_nb"]

#: layout of the constants vector: 16 chain constants, u(gamma) (6), origins (6), branch signs (3),
#: Coulomb (6), viscous (6), 1 / effort limits (6), zeta_max, friction flag
NC = 16 + 6 + 6 + 3 + 6 + 6 + 6 + 2


def constants(k) -> np.ndarray:
    """The (NC,) float vector of a :class:`pkm_env.envs._kernel.KernelConstants` ``k``."""
    p = k.params
    cc = [p.l2, p.l3, p.h, k.k_e3, k.four_l2sq, k.k2, k.k3, k.k4, k.m_zz, k.m_tt, k.m_bb, p.mN, p.IN,
          1.0 / p.l2, 1.0 / p.l3, 1.0 / (2.0 * p.l2)]
    g = [v for u in k.ug for v in (u.real, u.imag)]
    o = [v for u in k.origin for v in (u.real, u.imag)]
    out = np.array(cc + g + o + list(k.sigma_i.imag) + list(k.coulomb) + list(k.viscous)
                   + list(k.inv_effort_limits) + [k.zeta_max, 1.0 if k.friction else 0.0], dtype=float)
    assert out.shape == (NC,)
    return out


@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def _at(kc, X0, dX, T, t, z0, z1, z2, zd0, zd1, zd2, a0, a1, a2):
    """The robot at time ``t`` of the path with the given zeta state: ``reach, kappa, det, peak ratio``."""
    cc = (kc[0], kc[1], kc[2], kc[3], kc[4], kc[5], kc[6], kc[7], kc[8], kc[9], kc[10], kc[11], kc[12], kc[13],
          kc[14], kc[15])
    g = (kc[16], kc[17], kc[18], kc[19], kc[20], kc[21])
    o = (kc[22], kc[23], kc[24], kc[25], kc[26], kc[27])
    sg = (kc[28], kc[29], kc[30])
    tau = min(max(t / T, 0.0), 1.0)
    tau2, omt = tau * tau, 1.0 - tau
    sq = tau2 * tau * (10.0 - 15.0 * tau + 6.0 * tau2)
    ds = 30.0 * tau2 * (omt * omt) / T
    dds = 60.0 * tau * omt * (1.0 - 2.0 * tau) / (T * T)
    px, py, al = X0[0] + sq * dX[0], X0[1] + sq * dX[1], X0[2] + sq * dX[2]
    reach, kap, det, singular, e0, e1, e2, e3, e4, e5, td0, td1, td2, _q0, _q1, _q2 = sample(
        cc, g, o, sg, px, py, math.cos(al), math.sin(al), ds * dX[0], ds * dX[1], ds * dX[2],
        dds * dX[0], dds * dX[1], dds * dX[2], z0, z1, z2, zd0, zd1, zd2, a0, a1, a2)
    if not reach:
        return False, 0.0, np.nan, np.inf
    if kc[NC - 1] != 0.0:
        e0 = (e0 + kc[31] * sgn(td0)) + kc[37] * td0
        e1 = (e1 + kc[32] * sgn(td1)) + kc[38] * td1
        e2 = (e2 + kc[33] * sgn(td2)) + kc[39] * td2
        e3 = (e3 + kc[34] * sgn(zd0)) + kc[40] * zd0
        e4 = (e4 + kc[35] * sgn(zd1)) + kc[41] * zd1
        e5 = (e5 + kc[36] * sgn(zd2)) + kc[42] * zd2
    if singular:
        return True, kap, det, np.inf
    peak = max(max(max(abs(e0) * kc[43], abs(e1) * kc[44]), max(abs(e2) * kc[45], abs(e3) * kc[46])),
               max(abs(e4) * kc[47], abs(e5) * kc[48]))
    if peak != peak:
        peak = np.inf
    return True, kap, det, peak


@njit(cache=True, fastmath=FM, error_model="numpy")
def outcome_nb(kc, X0, dX, T, t0, z, v0, V1, S, dt, unsafe, peak, kmin):
    """Prediction for the candidate commands ``V1`` (C, 3) [m/s] from zeta ``z``, zetadot ``v0`` at ``t0``.

    ``S`` (P,) [s] the instants after now (> 0, ascending). Writes ``unsafe, peak, kmin`` (C,).
    """
    zmax = kc[NC - 2]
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
def filter_nb(kc, X0, dX, T, t0, obs, action, S, dt, zmax, vmax, dirs, cfg, out):
    """The whole filter of ``LookaheadShield.filter`` for the policy's ``action`` (3,) at ``obs`` (D,).

    ``obs[0:3] * zmax`` is zeta [m] and ``obs[3:6] * vmax`` zetadot [m/s]; ``cfg`` = (rigidity_floor,
    effort_margin, accel_step, effort_weight, dead_weight, closeness_weight). Writes the chosen command
    (3,) [1] into ``out`` (float32); returns True if it replaced the (clipped) action.
    """
    floor, margin, step, w_eff, w_dead, w_close = cfg[0], cfg[1], cfg[2], cfg[3], cfg[4], cfg[5]
    z, v0 = np.empty(3), np.empty(3)
    C = 1 + dirs.shape[0]
    cands = np.empty((C, 3))
    for m in range(3):
        z[m] = np.float64(obs[m]) * zmax
        v0[m] = np.float64(obs[3 + m]) * vmax
        cands[0, m] = min(max(np.float64(action[m]), -1.0), 1.0)
    unsafe, peak, kmin = np.empty(C, np.bool_), np.empty(C), np.empty(C)
    outcome_nb(kc, X0, dX, T, t0, z, v0, cands[:1] * vmax, S, dt, unsafe, peak, kmin)
    if not (unsafe[0] or peak[0] > margin or kmin[0] < floor):
        for m in range(3):
            out[m] = cands[0, m]
        return False
    for c in range(1, C):
        for m in range(3):
            cands[c, m] = min(max(np.float64(obs[3 + m]) + step * dirs[c - 1, m], -1.0), 1.0)
    outcome_nb(kc, X0, dX, T, t0, z, v0, cands * vmax, S, dt, unsafe, peak, kmin)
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
