"""The observation of :class:`pkm_env.envs._core.Core` compiled with numba (optional ``fast`` extra).

The table of the env's docstring, as ``_core.Core.observation``'s numpy code, in one loop over envs.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..evaluator import cache
from ..evaluator.numba_backend import FM, quintic_nb, unpack_robot
from . import _reward
from ._numba_step import unpack_step

__all__ = ["observation_nb"]


@njit(cache=True, fastmath=FM, error_model="numpy")
def observation_nb(kv, sv, preview, pose_scale, preview_scale, margin_scale, lo, hi,
                   zeta, zd, step_idx, X0, dX, T, kappa_s, margin, ratio_s, obs):
    """The observation table of the env's docstring into ``obs`` (n, 32) float32.

    ``kv, sv``: ``np.array`` of the env's :class:`pkm_env.evaluator.RobotConstants` and
    :class:`pkm_env.envs._reward.StepConstants`.
    """
    n, P, Q = zeta.shape[0], preview.shape[0], obs.shape[1]
    Xp = np.empty((P, 3))
    v = np.empty(Q)
    kc, sc = unpack_robot(kv), unpack_step(sv)
    dt = sc.dt
    # the per-env constants out of the loop, as reciprocals (the loop then has one division per env)
    izmax, ivmax, imargin = 1.0 / kc.zeta_max, 1.0 / sc.vmax, 1.0 / margin_scale
    ipose, iprev = 1.0 / pose_scale, 1.0 / preview_scale
    for i in range(n):
        t = step_idx[i] * dt
        iT = 1.0 / T[i]
        for k in range(P):
            tau = min(max((t + preview[k]) * iT, 0.0), 1.0)
            sq = quintic_nb(tau)[0]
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


cache.guard(__name__.rsplit(".", 1)[-1], [observation_nb], depends=[_reward.__file__])
