"""The SPEC section 5 start search of ``random`` tasks, factorised by chain (numba, numpy fallback).

Same rule and same result as the reference :func:`pkm_env.tasks.branch_start` (a 13^3 zeta grid over
the stroke at 31 path samples, the branch with the larger path-wise bound, the most rigid grid zeta at
``X(0)`` on it, then 4 shrinking 7^3 local grids), in well under a millisecond instead of ~70 ms:

- chain ``i`` closes at ``(X, zeta)`` through ``zeta_i`` alone (eqs. 3-5), so per path sample each
  chain's closure (its row ``[u(beta_i), -c_i]`` of ``A_hat / l3``, SPEC section 2) is computed for the
  13 values of its own zeta: 3 x 13 inverse kinematics instead of 3 x 2197;
- numba (:mod:`pkm_env._start_search_nb`): ``kappa_inv`` of a combination is evaluated (the evaluator's
  per-sample function) only where an upper bound from the rows' 2 x 2 Gram submatrices (Cauchy's
  interlacing) does not rule it out; pose 0 is scanned exhaustively, the other poses get a lower bound
  by hill-climbing from the previous pose's best, and only the poses whose lower bound is below the
  branch's running bound are scanned; numpy: ``kappa_inv`` and the sign of every combination from the
  per-chain angles (the evaluator's numpy building blocks), then the reference's reductions;
- a draw is rejected (the seed's generator draws again) exactly when the reference rejects it: a pose
  unreachable for every grid zeta, or both bounds below the acceptance threshold.

The physics comes from the shared evaluator (one formula per backend); only the grid bookkeeping and
the pruning bounds are here. ``tests/pkm_env/test_start_search.py`` checks both backends against the
reference on 210 seeds (branch, start within the grid's resolution, bounds within 1e-3) and against
each other. ``PKM_ENV_BACKEND=numpy`` (or no numba) selects the numpy code.
"""

from __future__ import annotations

import os

import numpy as np

from . import kinematics as _kin
from . import task_rule
from .errors import UnreachableError
from .params import RobotParams

__all__ = ["random_task", "random_task_rows", "search_batch", "BACKEND", "RULE_VERSION"]

#: version of this implementation of the rule (part of the task bank's key)
RULE_VERSION = 1
_REFINE = 4
_LOCAL_POINTS = 7

try:  # the compiled search (extra "fast"); PKM_ENV_BACKEND=numpy forces the numpy code
    if os.environ.get("PKM_ENV_BACKEND", "").lower() == "numpy":
        raise ImportError
    from . import _start_search_nb as _nb
except ImportError:
    _nb = None

#: "numba" or "numpy"
BACKEND = "numpy" if _nb is None else "numba"


# ---------------------------------------------------------------------------------------------- numpy
def _combos_np(params, X, Z):
    """kappa_inv and sign of det(A_hat) of every combination of the chains' zeta values, (P, G, G, G).

    ``Z`` (G, 3) the values of each chain's zeta, X (P, 3) the poses; index ``[p, a, b, c]``; 0 where a
    chain cannot close.

    Chain i closes through ``zeta_i`` alone, so its passive angle is computed once per value of its own
    zeta (the evaluator's chain geometry, :func:`pkm_env.kinematics._chain_geometry`) and only
    ``kappa_inv`` and the sign (:func:`pkm_env.kinematics._kappa_det`) per combination.
    """
    P, G = len(X), len(Z)
    with np.errstate(all="ignore"):
        _, beta, _, disc = _kin._chain_geometry(params, np.broadcast_to(X[:, None, :], (P, G, 3)),
                                                 np.broadcast_to(Z, (P, G, 3)))               # (P, G, 3)
        B = np.stack(np.broadcast_arrays(beta[:, :, None, None, 0], beta[:, None, :, None, 1],
                                         beta[:, None, None, :, 2]), axis=-1)               # (P, G, G, G, 3)
        kappa, det = _kin._kappa_det(params, X[:, None, None, None, :], B)
    ok = disc >= 0.0
    ok = ok[:, :, None, None, 0] & ok[:, None, :, None, 1] & ok[:, None, None, :, 2]
    return np.where(ok, kappa, 0.0), np.where(ok, np.sign(det), 0.0)


def _search_numpy(params, X_start, X_end, min_bound):
    """One draw with the numpy backend; returns ``(status, zeta (3,), sign, bound, other)`` (status 0: ok)."""
    G, P, L, zmax = task_rule._GRID_POINTS, task_rule._PATH_SAMPLES, _LOCAL_POINTS, params.zeta_max
    axis = np.linspace(-zmax, zmax, G)
    X = X_start + np.linspace(0.0, 1.0, P)[:, None] * (X_end - X_start)             # (P, 3)
    kap, sign = _combos_np(params, X, np.broadcast_to(axis[:, None], (G, 3)))
    best_any = kap.reshape(P, -1).max(-1)
    bounds = {s: float(np.min(np.where(sign == s, kap, 0.0).reshape(P, -1).max(-1))) for s in (1, -1)}
    if np.any(best_any <= 0.0) or max(bounds.values()) < min_bound:
        return 1, None, 0, 0.0, 0.0
    best = 1 if bounds[1] >= bounds[-1] else -1
    k0 = np.where(sign[0] == best, kap[0], -1.0).reshape(-1)
    i = int(np.argmax(k0))
    z = axis[np.array(np.unravel_index(i, (G, G, G)))]
    k_best = float(k0[i])
    half = 2.0 * zmax / (G - 1)
    for _ in range(_REFINE):
        axes = np.stack([np.clip(np.linspace(zc - half, zc + half, L), -zmax, zmax) for zc in z], axis=-1)
        kl, sl = _combos_np(params, X[:1], axes)
        kl = np.where(sl[0] == best, kl[0], -1.0).reshape(-1)
        i = int(np.argmax(kl))
        if kl[i] > k_best:
            z, k_best = axes[np.unravel_index(i, (L, L, L)), [0, 1, 2]], float(kl[i])
        half /= 3.0
    return 0, np.array(z, dtype=float), best, bounds[best], bounds[-best]


# -------------------------------------------------------------------------------------------- public
def search_batch(params: RobotParams, X_start, X_end, min_bound: float):
    """The start search of many draws at once (the compiled batch when numba is there).

    X_start, X_end : (N, 3) [m, m, rad]. Returns ``status (N,) int`` (0: accepted, 1: rejected: a pose is
    unreachable or both bounds < ``min_bound``), ``zeta (N, 3)`` [m], ``sign (N,)``, ``bound, other (N,)``.
    """
    X_start, X_end = np.array(X_start, float, order="C"), np.array(X_end, float, order="C")   # writable copies:
    # numba compiles a separate specialisation for read-only arrays
    n = len(X_start)
    status, zeta = np.zeros(n, np.int64), np.zeros((n, 3))
    sign, bound, other = np.zeros(n, np.int64), np.zeros(n), np.zeros(n)
    if _nb is not None:
        _nb.search_nb(_nb.constants(params), task_rule._GRID_POINTS, task_rule._PATH_SAMPLES, _REFINE, _LOCAL_POINTS,
                      float(min_bound), X_start, X_end, status, zeta, sign, bound, other)
        return status, zeta, sign, bound, other
    for i in range(n):
        st, z, s, b, o = _search_numpy(params, X_start[i], X_end[i], min_bound)
        status[i] = st
        if st == 0:
            zeta[i], sign[i], bound[i], other[i] = z, s, b, o
    return status, zeta, sign, bound, other


def random_task_rows(params: RobotParams, seeds) -> np.ndarray:
    """The ``random`` tasks of ``seeds`` as rows of :data:`pkm_env.task_bank.COLUMNS` (N, 14).

    Draws as :func:`pkm_env.tasks.reference_random_task` (each seed's own generator, up to 200 draws),
    all seeds' current draws in one compiled batch per round.
    """
    seeds = np.asarray(seeds, dtype=np.int64).reshape(-1)
    n = len(seeds)
    rows = np.zeros((n, 14))
    rngs = [np.random.default_rng(int(s)) for s in seeds]
    pending = np.arange(n)
    cand = np.zeros((n, 7))
    for _ in range(task_rule._RANDOM_MAX_DRAWS):
        for i in pending:
            xs, xe, dur = task_rule.draw_random_candidate(rngs[i])
            cand[i, :3], cand[i, 3:6], cand[i, 6] = xs, xe, dur
        st, z, s, b, o = search_batch(params, cand[pending, :3], cand[pending, 3:6], task_rule._RANDOM_MIN_BOUND)
        done = st == 0
        idx = pending[done]
        rows[idx, 0], rows[idx, 1] = seeds[idx], cand[idx, 6]
        rows[idx, 2:8], rows[idx, 8:11] = cand[idx, :6], z[done]
        rows[idx, 11], rows[idx, 12], rows[idx, 13] = s[done], b[done], o[done]
        pending = pending[~done]
        if not len(pending):
            return rows
    raise UnreachableError(f"no reachable random task found for seeds {seeds[pending].tolist()} "  # pragma: no cover
                           f"in {task_rule._RANDOM_MAX_DRAWS} draws")


def random_task(params: RobotParams, seed: int) -> task_rule.Task:
    """The ``random`` task of ``seed`` (what :func:`pkm_env.tasks.make_task` returns), by this search."""
    r = random_task_rows(params, [seed])[0]
    return task_rule._frozen_task("random", int(seed), r[1], r[2:5], r[5:8], r[8:11], int(r[11]), r[12], r[13])
