"""The SPEC section 5 start search of ``random`` tasks, factorised by chain (numba, numpy fallback).

Same rule and same result as the reference :func:`pkm_env.tasks.branch_start` (a 13^3 zeta grid over
the stroke at 31 path samples, the branch with the larger path-wise bound, the most rigid grid zeta at
``X(0)`` on it, then 4 shrinking 7^3 local grids), in well under a millisecond instead of ~70 ms:

- chain ``i`` closes at ``(X, zeta)`` through ``zeta_i`` alone (eqs. 3-5), so per path sample each
  chain's row ``[u(beta_i), -c_i]`` of ``A_hat / l3`` (SPEC section 2) is computed for the 13 values of
  its own zeta: 3 x 13 inverse kinematics instead of 3 x 2197;
- the 2197 combinations then only need ``S = R R^T`` (the diagonal per row, each off-diagonal entry per
  pair of rows: 13 x 13 tables), ``det R`` (a row dotted with a 13 x 13 table of cross products) and the
  closed-form ``kappa_inv`` of :mod:`pkm_env.evaluator`, in a branch-free loop that vectorises;
- a ``random`` draw is rejected (the next draw of the seed's generator is tried) as soon as both
  branches' running bounds fall below the acceptance threshold, as the reference's answer would be.

The chain rows and ``kappa_inv`` come from the shared evaluator (one formula per backend); only the
grid bookkeeping is here. ``tests/pkm_env/test_start_search.py`` checks both backends against the
reference on 200+ seeds (branch, start within the grid's resolution, bounds within 1e-3) and against
each other. ``PKM_ENV_BACKEND=numpy`` (or no numba) selects the numpy code.
"""

from __future__ import annotations

import os

import numpy as np

from . import tasks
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


def _linspace(start, stop, n):
    """``np.linspace(start, stop, n)`` element for element (the reference's grid arithmetic)."""
    return np.linspace(start, stop, n)


# ---------------------------------------------------------------------------------------------- numpy
def _np_chain_rows(k, X, Z):
    """Rows ``u(beta_i), c_i`` of every chain at poses X (P, 3) for the zeta values Z (G, 3) of its own axis.

    Returns ``ubx, uby, c, ok`` (P, G, 3); the chains are independent, so one evaluation at ``Z[g]`` gives
    chain i's row for ``zeta_i = Z[g, i]``.
    """
    from .envs import _kernel

    P, G = len(X), len(Z)
    Xb = np.broadcast_to(X[:, None, :], (P, G, 3))
    zero = np.zeros((P, G, 3))
    ev = _kernel.evaluate(k, Xb, zero, zero, np.broadcast_to(Z, (P, G, 3)), zero, zero)
    uag = np.exp(1j * Xb[..., 2:3]) * k.ug
    ub = ev.u_beta
    return ub.real, ub.imag, (ub * np.conj(uag)).real, np.isfinite(ub.real)


def _np_kappa(dg, off, det):
    from .envs._kernel import _kappa

    return _kappa(dg, off, det)


def _search_numpy(k, zmax, X_start, X_end, min_bound):
    """One draw with the numpy backend; returns ``(status, zeta (3,), sign, bound, other)`` (status 0: ok)."""
    G, P = tasks._GRID_POINTS, tasks._PATH_SAMPLES
    axis = _linspace(-zmax, zmax, G)
    X = X_start + np.linspace(0.0, 1.0, P)[:, None] * (X_end - X_start)             # (P, 3)
    ubx, uby, c, ok = _np_chain_rows(k, X, np.broadcast_to(axis[:, None], (G, 3)))   # (P, G, 3) each
    kap, det, okc = _combine_np(_np_kappa, ubx, uby, c, ok)                          # (P, G, G, G)
    kap = np.where(okc, kap, 0.0)
    sign = np.where(okc, np.sign(det), 0.0)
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
    L = _LOCAL_POINTS
    for _ in range(_REFINE):
        axes = np.stack([np.clip(_linspace(zc - half, zc + half, L), -zmax, zmax) for zc in z], axis=-1)  # (L, 3)
        ubx, uby, c, ok = _np_chain_rows(k, X[:1], axes)
        kl, dl, okl = _combine_np(_np_kappa, ubx, uby, c, ok)
        kl = np.where(okl & (np.sign(dl) == best), kl, -1.0)[0].reshape(-1)
        i = int(np.argmax(kl))
        if kl[i] > k_best:
            z, k_best = axes[np.unravel_index(i, (L, L, L)), [0, 1, 2]], float(kl[i])
        half /= 3.0
    return 0, np.array(z, dtype=float), best, bounds[best], bounds[-best]


def _combine_np(kappa_fn, ubx, uby, c, ok):
    """kappa_inv, det R and reach of every combination of the chains' rows (..., G, 3) -> (..., G, G, G)."""
    r = np.stack([ubx, uby, -c], axis=-1)                                          # (..., G, chain, 3)
    r0, r1, r2 = r[..., :, None, None, 0, :], r[..., None, :, None, 1, :], r[..., None, None, :, 2, :]
    det = np.sum(r0 * np.cross(r1, r2), axis=-1)
    dg = np.stack(np.broadcast_arrays(*(1.0 + x[..., 2] ** 2 for x in (r0, r1, r2))), axis=-1)
    off = np.stack(np.broadcast_arrays(np.sum(r0 * r1, -1), np.sum(r1 * r2, -1), np.sum(r2 * r0, -1)), axis=-1)
    okc = ok[..., :, None, None, 0] & ok[..., None, :, None, 1] & ok[..., None, None, :, 2]
    with np.errstate(all="ignore"):
        return kappa_fn(dg, off, det), det, okc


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
        _nb.search_nb(_nb.constants(params), params.zeta_max, tasks._GRID_POINTS, tasks._PATH_SAMPLES, _REFINE,
                      _LOCAL_POINTS, float(min_bound), X_start, X_end, status, zeta, sign, bound, other)
        return status, zeta, sign, bound, other
    from .envs._kernel import KernelConstants

    k = KernelConstants(params)
    for i in range(n):
        st, z, s, b, o = _search_numpy(k, params.zeta_max, X_start[i], X_end[i], min_bound)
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
    for _ in range(tasks._RANDOM_MAX_DRAWS):
        for i in pending:
            xs, xe, dur = tasks.draw_random_candidate(rngs[i])
            cand[i, :3], cand[i, 3:6], cand[i, 6] = xs, xe, dur
        st, z, s, b, o = search_batch(params, cand[pending, :3], cand[pending, 3:6], tasks._RANDOM_MIN_BOUND)
        done = st == 0
        idx = pending[done]
        rows[idx, 0], rows[idx, 1] = seeds[idx], cand[idx, 6]
        rows[idx, 2:8], rows[idx, 8:11] = cand[idx, :6], z[done]
        rows[idx, 11], rows[idx, 12], rows[idx, 13] = s[done], b[done], o[done]
        pending = pending[~done]
        if not len(pending):
            return rows
    raise UnreachableError(f"no reachable random task found for seeds {seeds[pending].tolist()} "  # pragma: no cover
                           f"in {tasks._RANDOM_MAX_DRAWS} draws")


def random_task(params: RobotParams, seed: int) -> tasks.Task:
    """The ``random`` task of ``seed`` (what :func:`pkm_env.tasks.make_task` returns), by this search."""
    r = random_task_rows(params, [seed])[0]
    return tasks._frozen_task("random", int(seed), r[1], r[2:5], r[5:8], r[8:11], int(r[11]), r[12], r[13])
