"""The observation of :class:`pkm_env.envs._core.Core` compiled with numba (optional ``fast`` extra).

The table of the env's docstring, as ``_core.Core.observation``'s numpy code, in one loop over envs.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._numba_step import DT, FM, VMAX, ZMAX

__all__ = ["observation_nb"]


@njit(cache=True, fastmath=FM, error_model="numpy")
def observation_nb(c, preview, pose_scale, preview_scale, margin_scale, lo, hi,
                   zeta, zd, step_idx, X0, dX, T, kappa_s, margin, ratio_s, obs):
    """The observation table of the env's docstring into ``obs`` (n, 32) float32."""
    n, P, Q = zeta.shape[0], preview.shape[0], obs.shape[1]
    Xp = np.empty((P, 3))
    v = np.empty(Q)
    dt = c[DT]
    # the per-env constants out of the loop, as reciprocals (the loop then has one division per env)
    izmax, ivmax, imargin = 1.0 / c[ZMAX], 1.0 / c[VMAX], 1.0 / margin_scale
    ipose, iprev = 1.0 / pose_scale, 1.0 / preview_scale
    for i in range(n):
        t = step_idx[i] * dt
        iT = 1.0 / T[i]
        for k in range(P):
            tau = min(max((t + preview[k]) * iT, 0.0), 1.0)
            sq = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * (tau * tau))
            for m in range(3):
                Xp[k, m] = X0[i, m] + sq * dX[i, m]
        for m in range(3):
            v[m] = zeta[i, m] * izmax
            v[3 + m] = zd[i, m] * ivmax
            v[6 + m] = Xp[0, m] * ipose[m]
        j = 9
        for k in range(1, P):
            for m in range(3):
                v[j] = (Xp[k, m] - Xp[0, m]) * iprev[m]
                j += 1
        v[j] = min(t * iT, 1.0)
        v[j + 1] = kappa_s[i]
        for m in range(3):
            v[j + 2 + m] = margin[i, m] * imargin
        for m in range(6):
            v[j + 5 + m] = ratio_s[i, m]
        for q in range(Q):
            x = v[q]
            if x != x:
                x = 0.0
            obs[i, q] = np.float32(min(max(x, lo[q]), hi[q]))
