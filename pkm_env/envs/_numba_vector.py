"""The vector env's bookkeeping around the step, compiled with numba (optional ``fast`` extra).

At 1024 envs a few envs end in every step; their bookkeeping in numpy costs a call per quantity and
a Python ``Task`` per reset. Here, one call each:

- :func:`draw_nb`: the task draws (bank rows) of the envs to reset, from the uniform draws of each
  env's generator drawn ahead (``vector.UniformStreams``);
- :func:`reset_rows_nb`: those envs at the start of their next task straight from the rows of the task
  bank (:data:`pkm_env.task_bank.COLUMNS`): the reset of ``Core`` (path arrays, the rest state at t = 0
  by the evaluator's :func:`sample`, the running scores' first sample);
- :func:`scores_nb`: the running episode scores of the envs that end, with their Gymnasium masks.

They give bit for bit what the Python reset of ``Core`` (with :func:`._numba_step.rest_nb`) and its
numpy scores give (tested against single envs: ``tests/pkm_env/test_vector_env.py``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .. import limits as _limits
from ..evaluator import cache
from ..evaluator.numba_backend import FM, sample, unpack_robot
from ..limits import LIMIT_FACTOR
from ..task_bank import COL_DURATION, COL_START_ZETA, COL_X_END, COL_X_START

__all__ = ["draw_nb", "reset_rows_nb", "scores_nb"]


@njit(cache=True, fastmath=FM, error_model="numpy")
def reset_rows_nb(kv, rows, ridx, idx, ztol, X0, dX, T, zeta, zd, step_idx, ratio, clipped_total, L0, kappa, det,
                  margin, s_peak, s_kmin, s_ksum, s_count, s_stroke, s_speed, s_cross, s_reach):
    """Reset the envs ``idx`` (m,) int64 to the tasks of the bank rows ``rows[ridx]`` ((N, 14) float64, (m,)).

    ``kv``: ``np.array(kc)`` of the :class:`pkm_env.evaluator.RobotConstants`; ``ztol`` [m]: the stroke
    with its tolerance, ``zeta_max * LIMIT_FACTOR`` (:mod:`pkm_env.limits`). The other arguments are
    ``Core``'s state arrays, written at ``idx``: the path (X0, dX, T), the rest state (zeta at the task's
    start, zetadot 0, step 0), the
    efforts per unit zetaddot at t = 0 (L0), kappa, det, the reach margins and the running scores. The
    loop body is ``_numba_step.rest_nb``'s, written out (the same code compiles to the same round-off).
    """
    kc = unpack_robot(kv)
    for j in range(idx.shape[0]):
        i, r = idx[j], ridx[j]
        T[i] = rows[r, COL_DURATION]
        for m in range(3):
            X0[i, m] = rows[r, COL_X_START + m]
            dX[i, m] = rows[r, COL_X_END + m] - rows[r, COL_X_START + m]
            zeta[i, m] = rows[r, COL_START_ZETA + m]
            zd[i, m] = 0.0
        for m in range(6):
            ratio[i, m] = 0.0
        step_idx[i], clipped_total[i] = 0, 0
        ex, ey = math.cos(X0[i, 2]), math.sin(X0[i, 2])
        for m in range(3):
            ok, kap, dr, singular, e0, e1, e2, e3, e4, e5, _t0, _t1, _t2, q0, q1, q2 = sample(
                kc, X0[i, 0], X0[i, 1], ex, ey, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, zeta[i, 0], zeta[i, 1], zeta[i, 2],
                0.0, 0.0, 0.0, 1.0 if m == 0 else 0.0, 1.0 if m == 1 else 0.0, 1.0 if m == 2 else 0.0)
            bad = np.nan if not ok else (np.inf if singular else 0.0)
            L0[i, 0, m], L0[i, 1, m], L0[i, 2, m] = (bad, bad, bad) if bad != 0.0 else (e0, e1, e2)
            L0[i, 3, m], L0[i, 4, m], L0[i, 5, m] = (bad, bad, bad) if bad != 0.0 else (e3, e4, e5)
        kappa[i] = kap if ok else 0.0
        det[i] = dr if ok else np.nan
        d0, d1, d2 = np.sqrt(q0), np.sqrt(q1), np.sqrt(q2)
        margin[i, 0] = min(d0 - kc.reach_min, kc.reach_max - d0)
        margin[i, 1] = min(d1 - kc.reach_min, kc.reach_max - d1)
        margin[i, 2] = min(d2 - kc.reach_min, kc.reach_max - d2)
        s_peak[i], s_kmin[i], s_ksum[i], s_count[i] = 0.0, kappa[i], kappa[i], 1
        s_stroke[i] = abs(zeta[i, 0]) <= ztol and abs(zeta[i, 1]) <= ztol and abs(zeta[i, 2]) <= ztol
        s_speed[i], s_cross[i], s_reach[i] = True, det[i] == 0.0, ok


@njit(cache=True, error_model="numpy")
def draw_nb(values, nxt, idx, scale, limit, out):
    """Bank rows of the next task draws of the envs ``idx`` (m,) int64 into ``out`` (m,) int64.

    ``values`` (n, B) float64: each env's uniform draws in [0, 1) drawn ahead, ``nxt`` (n,) int64 the
    position of its next one (advanced here); ``out[j] = int(u * scale)`` as ``TaskCache.draw`` does.
    Returns -1 (nothing drawn, nothing advanced) if some env of ``idx`` has no draw left (the caller
    refills it and calls again), else the number of rows ``>= limit`` (outside the bank).
    """
    B = values.shape[1]
    for j in range(idx.shape[0]):
        if nxt[idx[j]] >= B:
            return -1
    beyond = 0
    for j in range(idx.shape[0]):
        i = idx[j]
        out[j] = np.int64(values[i, nxt[i]] * scale)
        nxt[i] += 1
        beyond += out[j] >= limit
    return beyond


@njit(cache=True, error_model="numpy")
def scores_nb(idx, terminated, s_peak, s_kmin, s_ksum, s_count, s_stroke, s_speed, s_cross, s_reach, F, Bo):
    """The running SPEC section 6 scores of the envs ``idx`` (m,) and their masks, every entry of the blocks.

    ``F`` (7, n) float64: peak effort ratio, min and mean kappa_inv (0 outside ``idx``), then the 4
    ``disturbed_*`` entries (NaN for the envs of ``idx`` that did not terminate, else 0). ``Bo`` (15, n)
    bool: feasible (False after a termination: ``terminated`` (n,) bool), stroke ok, speed ok,
    singularity crossing (False outside ``idx``), 7 rows of the mask of ``idx`` and 4 rows of the mask of
    the envs of ``idx`` that did not terminate. Returns that number of envs. No fast-math: the mean is
    the division of the numpy code.
    """
    F[:] = 0.0
    Bo[:] = False
    alive = 0
    for j in range(idx.shape[0]):
        i = idx[j]
        peak, stroke, speed, cross, reach = s_peak[i], s_stroke[i], s_speed[i], s_cross[i], s_reach[i]
        F[0, i], F[1, i], F[2, i] = peak, s_kmin[i], s_ksum[i] / s_count[i]
        Bo[0, i] = peak <= LIMIT_FACTOR and stroke and speed and not cross and reach and not terminated[i]
        Bo[1, i], Bo[2, i], Bo[3, i] = stroke, speed, cross
        for r in range(4, 11):
            Bo[r, i] = True
        if not terminated[i]:
            alive += 1
            for r in range(4):
                F[3 + r, i] = np.nan
                Bo[11 + r, i] = True
    return alive


cache.guard(__name__.rsplit(".", 1)[-1], [draw_nb, reset_rows_nb, scores_nb], depends=[_limits.__file__])
