"""The ``"lookahead"`` and ``"horizon"`` observation entries compiled with numba (optional ``fast`` extra).

The numpy code of :func:`pkm_env.envs.observations.lookahead_features` and ``horizon_features``, in one
loop over envs on the evaluator's per-sample function (kinematics only: zero rates).
"""

from __future__ import annotations

import math

from numba import njit

from ..evaluator import cache
from ..evaluator.numba_backend import FM, quintic_nb, sample, unpack_robot

__all__ = ["lookahead_nb", "horizon_nb"]


@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def _point(kc, X0, dX, T, t, z0, z1, z2, sign_now):
    """``(signed kappa_inv, min reach margin [m])`` at time ``t`` of the path with zeta ``z*``."""
    tau = min(max(t / T, 0.0), 1.0)
    s = quintic_nb(tau)[0]
    px, py, al = X0[0] + s * dX[0], X0[1] + s * dX[1], X0[2] + s * dX[2]
    ok, kap, det, _sg, _e0, _e1, _e2, _e3, _e4, _e5, _t0, _t1, _t2, q0, q1, q2 = sample(
        kc, px, py, math.cos(al), math.sin(al), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, z0, z1, z2,
        0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    lo, hi = kc.reach_min, kc.reach_max
    m = min(min(min(math.sqrt(q0) - lo, hi - math.sqrt(q0)), min(math.sqrt(q1) - lo, hi - math.sqrt(q1))),
            min(math.sqrt(q2) - lo, hi - math.sqrt(q2)))
    if not ok:
        return 0.0, m
    sg = (1.0 if det > 0 else (-1.0 if det < 0 else 0.0)) * sign_now
    return kap * (sg if sg != 0.0 else 1.0), m


@njit(cache=True, fastmath=FM, error_model="numpy")
def lookahead_nb(kv, zeta, zd, X0, dX, T, t, det_now, preview, zmax, h, gscale, mscale, out):
    """Fill ``out`` (n, 3 + 2 P) float64 with the lookahead entries (unclipped; see the numpy reference)."""
    kc = unpack_robot(kv)
    P = preview.shape[0]
    for i in range(zeta.shape[0]):
        sign_now = 1.0 if det_now[i] > 0 else (-1.0 if det_now[i] < 0 else 0.0)
        for k in range(P):
            tau = preview[k]
            z0 = min(max(zeta[i, 0] + zd[i, 0] * tau, -zmax), zmax)
            z1 = min(max(zeta[i, 1] + zd[i, 1] * tau, -zmax), zmax)
            z2 = min(max(zeta[i, 2] + zd[i, 2] * tau, -zmax), zmax)
            kap, m = _point(kc, X0[i], dX[i], T[i], t[i] + tau, z0, z1, z2, sign_now)
            out[i, k] = kap
            out[i, P + k] = m / mscale
        k0, _m = _point(kc, X0[i], dX[i], T[i], t[i], zeta[i, 0], zeta[i, 1], zeta[i, 2], sign_now)
        for j in range(3):
            z0 = zeta[i, 0] + (h if j == 0 else 0.0)
            z1 = zeta[i, 1] + (h if j == 1 else 0.0)
            z2 = zeta[i, 2] + (h if j == 2 else 0.0)
            kj, _m = _point(kc, X0[i], dX[i], T[i], t[i], z0, z1, z2, sign_now)
            out[i, 2 * P + j] = (kj - k0) * (gscale / h)


@njit(cache=True, fastmath=FM, error_model="numpy")
def horizon_nb(kv, zeta, X0, dX, T, t, det_now, M, h, gscale, mscale, out):
    """Fill ``out`` (n, 6) float64 with the horizon entries (unclipped; see the numpy reference)."""
    kc = unpack_robot(kv)
    for i in range(zeta.shape[0]):
        sign_now = 1.0 if det_now[i] > 0 else (-1.0 if det_now[i] < 0 else 0.0)
        z0, z1, z2 = zeta[i, 0], zeta[i, 1], zeta[i, 2]
        span = max(T[i] - t[i], 0.0)
        kw, mw, tw = math.inf, 0.0, t[i]
        for k in range(1, M + 1):
            tk = t[i] + span * (k / M)
            kap, m = _point(kc, X0[i], dX[i], T[i], tk, z0, z1, z2, sign_now)
            if kap < kw:                        # the first of the minima, as numpy's argmin
                kw, mw, tw = kap, m, tk
        out[i, 0] = kw
        out[i, 1] = tw - t[i]
        out[i, 2] = mw / mscale
        for j in range(3):
            kj, _m = _point(kc, X0[i], dX[i], T[i], tw, z0 + (h if j == 0 else 0.0), z1 + (h if j == 1 else 0.0),
                            z2 + (h if j == 2 else 0.0), sign_now)
            out[i, 3 + j] = (kj - kw) * (gscale / h)


cache.guard(__name__.rsplit(".", 1)[-1], [lookahead_nb, horizon_nb])
