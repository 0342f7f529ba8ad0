"""Grid searches over the stroke for the max-min rigidity problem: the path-wise bound and a global start.

* :func:`path_bound`: at ``n_samples`` poses along the path, the best kappa_inv reachable on the task's
  branch within the stroke (a grid, then a compass search from its best points), minimised over the path. No
  motion on that branch can keep a larger minimum, except by the search's own error (a missed maximum or
  an unconverged local search), which :func:`path_bound` estimates.
* :func:`dp_start`: a dynamic programme over a grid of zeta at a few path samples (Viterbi with a box
  neighbourhood that the zeta speed limit allows between samples): the grid motion from ``start_zeta``
  that maximises the minimum kappa_inv, then, among those within ``slack`` of it, the largest sum. A
  global warm start for :mod:`planners.optimal` (it ignores the effort limits).
"""

from __future__ import annotations

import numpy as np

from pkm_env.tasks import rigidity_grid

__all__ = ["path_bound", "dp_start", "BoundResult"]


def _zeta_grid(zeta_max, n):
    ax = np.linspace(-zeta_max, zeta_max, int(n))
    return ax, np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), axis=-1).reshape(-1, 3)


def _branch_kappa(params, X, Z, sign, chunk=16):
    """kappa_inv (P, G) on the branch ``sign`` (0 off it, unreachable or outside the stroke)."""
    out = np.empty((len(X), len(Z)))
    for i in range(0, len(X), chunk):
        k, s = rigidity_grid(params, X[i:i + chunk], Z)
        out[i:i + chunk] = np.where(s == sign, k, 0.0)
    return out


class BoundResult(dict):
    """Outcome of :func:`path_bound` as a plain dict.

    Keys: ``bound`` (float), ``search_error`` (float), ``s`` (S,) path parameter, ``X`` (S, 3) poses,
    ``best`` (S,) best kappa_inv per pose, ``zeta`` (S, 3) its argmax, ``grid_best`` (S,) the grid's value.
    """


def _pair_kappa(robot, X, Z, sign):
    """kappa_inv of each pair (row of X (M, 3), row of Z (M, 3)) on the branch ``sign``, 0 elsewhere."""
    p = robot.params
    out = np.zeros(len(Z))
    ok = np.all(robot.reachability_margin(X, Z) >= 0.0, axis=-1) & np.all(np.abs(Z) <= p.zeta_max, axis=-1)
    if np.any(ok):
        k = robot.rigidity(X[ok], Z[ok])
        out[ok] = np.where(np.sign(robot.det_A_hat(X[ok], Z[ok])) == sign, k, 0.0)
    return out


def path_bound(robot, task, *, n_samples: int = 100, grid_points: int = 21, starts: int = 3,
               rounds: int = 40) -> BoundResult:
    """The path-wise bound of ``task`` on its branch (see the module docstring).

    The poses are uniform in the path parameter ``s`` in [0, 1] (``X = X_start + s (X_end - X_start)``).
    Local maximisation: a compass search (the 26 neighbours at step ``h``, move to the best, halve ``h``
    when none is better) from the ``starts`` best grid points at least two cells apart, for ``rounds``
    rounds, vectorised over samples and starts. ``search_error`` is the largest gain, over the samples,
    of a fine local grid (+-2 mm, 1 mm apart) around each maximum found: 0 when every search converged.
    """
    p = robot.params
    s = np.linspace(0.0, 1.0, int(n_samples))
    X = task.X_start + s[:, None] * (task.X_end - task.X_start)
    _, Z = _zeta_grid(p.zeta_max, grid_points)
    K = _branch_kappa(p, X, Z, task.branch_sign)
    cell = 2.0 * p.zeta_max / (grid_points - 1)
    S = len(s)
    cur = np.repeat(Z[np.argmax(K, axis=1)][:, None], starts, axis=1)      # (S, starts, 3)
    val = np.repeat(np.max(K, axis=1)[:, None], starts, axis=1)
    for i in range(S):
        order = np.argsort(K[i])[::-1]
        picks = [order[0]]
        for j in order[1:]:
            if len(picks) >= starts or K[i, j] <= 0:
                break
            if np.min(np.max(np.abs(Z[picks] - Z[j]), axis=1)) > 2.5 * cell:
                picks.append(j)
        cur[i, :len(picks)] = Z[picks]
        val[i, :len(picks)] = K[i, picks]
    off = np.stack(np.meshgrid(*[np.array([-1.0, 0.0, 1.0])] * 3, indexing="ij"), -1).reshape(-1, 3)
    off = off[np.any(off != 0, axis=1)]                                     # (26, 3)
    h = np.full((S, starts), 0.5 * cell)
    Xr = np.repeat(X[:, None, None], starts, axis=1)
    for _ in range(int(rounds)):
        cand = np.clip(cur[:, :, None] + h[:, :, None, None] * off, -p.zeta_max, p.zeta_max)   # (S, st, 26, 3)
        kc = _pair_kappa(robot, np.broadcast_to(Xr, cand.shape).reshape(-1, 3), cand.reshape(-1, 3),
                         task.branch_sign).reshape(S, starts, -1)
        j = np.argmax(kc, axis=-1)
        kb = np.take_along_axis(kc, j[..., None], -1)[..., 0]
        up = kb > val
        cur = np.where(up[..., None], np.take_along_axis(cand, j[..., None, None], 2)[:, :, 0], cur)
        val = np.where(up, kb, val)
        h = np.where(up, h, 0.5 * h)
    k = np.argmax(val, axis=1)
    best = val[np.arange(S), k]
    arg = cur[np.arange(S), k]
    fine = np.stack(np.meshgrid(*[np.linspace(-2e-3, 2e-3, 5)] * 3, indexing="ij"), -1).reshape(-1, 3)
    zl = np.clip(arg[:, None] + fine, -p.zeta_max, p.zeta_max)
    kl = _pair_kappa(robot, np.repeat(X, len(fine), axis=0), zl.reshape(-1, 3), task.branch_sign).reshape(S, -1)
    gain = np.maximum(np.max(kl, axis=1) - best, 0.0)
    return BoundResult(bound=float(np.min(best)), search_error=float(np.max(gain)), s=s, X=X, best=best, zeta=arg,
                       grid_best=np.max(K, axis=1))


def dp_start(robot, task, times, *, grid_points: int = 25, slack: float = 0.02, zeta0=None):
    """Grid motion (len(times), 3) [m] from ``zeta0`` maximising min kappa_inv (module docstring).

    times : (S,) [s] increasing sample times (from 0, or from the time of a mid-episode ``zeta0``); between
    consecutive samples each zeta moves at most ``floor(v_max dt / spacing)`` grid cells (at least one).
    ``zeta0`` (3,) [m]: the zeta at ``times[0]`` (default ``task.start_zeta``). Returns ``(zeta (S, 3),
    kappa_min)``.
    """
    zeta0 = np.asarray(task.start_zeta if zeta0 is None else zeta0, float)
    from scipy.ndimage import maximum_filter

    p = robot.params
    n = int(grid_points)
    ax, Z = _zeta_grid(p.zeta_max, n)
    spacing = ax[1] - ax[0]
    times = np.asarray(times, float)
    X = task.pose(times)[0]
    start = tuple(int(np.argmin(np.abs(ax - z))) for z in zeta0)
    radius = [max(1, int(np.floor(p.zeta_speed_limit * dt / spacing))) for dt in np.diff(times)]
    # kappa only in the box of cells reachable from the start by sample j (elsewhere 0: no motion gets there,
    # so both passes give the same result as with kappa everywhere, at a fraction of the evaluations)
    K = np.zeros((len(times), n, n, n))
    idx3 = np.stack(np.meshgrid(*[np.arange(n)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    reach = np.concatenate([[0], np.cumsum(radius)])
    for j in range(len(times)):
        box = np.all(np.abs(idx3 - np.array(start)) <= reach[j], axis=1)
        K[j].reshape(-1)[box] = _branch_kappa(p, X[j:j + 1], Z[box], task.branch_sign)[0]
    # pass 1: the max-min value
    V = np.full((n, n, n), -1.0)
    V[start] = K[0][start]
    for j in range(1, len(times)):
        V = np.minimum(K[j], maximum_filter(V, size=2 * radius[j - 1] + 1, mode="constant", cval=-1.0))
    kmin = float(np.max(V))
    # pass 2: the largest sum of kappa among the motions within `slack` of it (pointers kept)
    ok = K >= kmin - slack
    S = np.full((n, n, n), -np.inf)
    S[start] = K[0][start] if ok[0][start] else -np.inf
    ptrs = []
    idx = np.arange(n ** 3).reshape(n, n, n)
    for j in range(1, len(times)):
        r = radius[j - 1]
        best = np.full((n, n, n), -np.inf)
        bptr = np.zeros((n, n, n), dtype=int)
        pad = np.pad(S, r, constant_values=-np.inf)
        ipad = np.pad(idx, r, constant_values=0)
        for a in range(2 * r + 1):
            for b in range(2 * r + 1):
                for c in range(2 * r + 1):
                    cand = pad[a:a + n, b:b + n, c:c + n]
                    # ties: the smaller move wins (visited first when it is the centre)
                    better = cand > best + 1e-12 * (abs(a - r) + abs(b - r) + abs(c - r) > 0)
                    best = np.where(better, cand, best)
                    bptr = np.where(better, ipad[a:a + n, b:b + n, c:c + n], bptr)
        S = np.where(ok[j], best + K[j], -np.inf)
        ptrs.append(bptr)
    cur = int(np.argmax(S))
    if not np.isfinite(S.ravel()[cur]):
        return np.tile(zeta0, (len(times), 1)), kmin
    path = [cur]
    for bptr in reversed(ptrs):
        cur = int(bptr.ravel()[cur])
        path.append(cur)
    path = path[::-1]
    zeta = Z[np.array(path)]
    zeta[0] = zeta0
    return zeta, kmin
