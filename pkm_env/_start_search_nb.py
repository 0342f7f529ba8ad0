"""The compiled start search of :mod:`pkm_env.start_search` (numba, optional ``fast`` extra).

One call of :func:`search_nb` runs the whole rule for a batch of draws (:func:`_one` per draw): the
rows of the three chains for the values of their own zeta at every path sample (:func:`_chain_rows`,
from the evaluator's per-chain closure), then per pose and branch the best combination, its
``kappa_inv`` and ``det(A_hat)`` from the evaluator's per-sample function
(:func:`pkm_env.evaluator.numba_backend.sample`) only where the interlacing bound of :func:`_bounds`
(a branch-free loop that LLVM vectorises) does not rule it out. The physics is the evaluator's; this
module holds the grid bookkeeping and the bounds. Import fails cleanly without numba.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit

from .evaluator import cache, robot_constants
from .evaluator.numba_backend import FM, _chain, sample, unpack_robot

__all__ = ["search_nb", "constants"]


@functools.lru_cache(maxsize=16)
def constants(params) -> np.ndarray:
    """The evaluator's :class:`RobotConstants` of ``params`` as the float64 array the kernels take (cached)."""
    c = np.array(robot_constants(params), dtype=float)
    c.setflags(write=False)
    return c


@njit(cache=True, fastmath=FM, error_model="numpy")
def _chain_rows(kc, px, py, alpha, Z, n, RX, RY, RC, OK):
    """Rows ``[u(beta_i), -c_i]`` of each chain i at pose ``(px, py, alpha)`` for its zeta values ``Z[:n, i]``.

    Fills ``RX, RY, RC`` (3, n) and ``OK`` (3, n) (the chain closes), from the evaluator's chain closure
    (:func:`~pkm_env.evaluator.numba_backend._chain` at rest).
    """
    h = kc.h
    ex, ey = math.cos(alpha), math.sin(alpha)
    for i in range(3):
        if i == 0:
            gx, gy, ox, oy, sig = kc.ug0x, kc.ug0y, kc.org0x, kc.org0y, kc.sigma0
        elif i == 1:
            gx, gy, ox, oy, sig = kc.ug1x, kc.ug1y, kc.org1x, kc.org1y, kc.sigma1
        else:
            gx, gy, ox, oy, sig = kc.ug2x, kc.ug2y, kc.org2x, kc.org2y, kc.sigma2
        uax, uay = ex * gx - ey * gy, ex * gy + ey * gx                       # u(alpha + gamma_i)
        bx, by = (px - ox) - h * uay, (py - oy) + h * uax                     # rho + zeta_i u(gamma_i)
        for a in range(n):
            z = Z[a, i]
            rx, ry = bx - z * gx, by - z * gy
            d2 = rx * rx + ry * ry
            _ut0, _ut1, ubx, uby, _td, _s, _rz, _rt, _nu, c, _c2, disc = _chain(
                kc, gx, gy, sig, uax, uay, rx, ry, d2, 1.0 / d2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
            RX[i, a], RY[i, a], RC[i, a] = ubx, uby, -c
            OK[i, a] = disc >= 0.0


@njit(cache=True, fastmath=FM, error_model="numpy")
def _pairs(n, RX, RY, RC, OK, PT):
    """Eigenvalues of the 2 x 2 principal submatrices of S, and cross products of rows, in ``PT`` (9, n^2).

    ``mu_1 <= mu_2`` for every pair of rows of chains (0, 1), (1, 2) and (0, 2), and ``R_1 x R_2``:
    rows 0-1 ``mu`` of (0, 1) at ``a n + b``, 2-3 of (1, 2) at ``b n + c``, 4-5 of (0, 2) at ``a n + c``
    (``mu_1 = -1`` where a chain cannot close), 6-8 ``R_1 x R_2`` at ``b n + c``.
    """
    for k in range(3):
        i0, i1 = (0, 1) if k == 0 else ((1, 2) if k == 1 else (0, 2))
        for i in range(n):
            xi, yi, zi, oki = RX[i0, i], RY[i0, i], RC[i0, i], OK[i0, i]
            gi = 1.0 + zi * zi
            for j in range(n):
                x, y, z = RX[i1, j], RY[i1, j], RC[i1, j]
                o = xi * x + yi * y + zi * z
                gj = 1.0 + z * z
                m, d = 0.5 * (gi + gj), 0.5 * (gi - gj)
                r = math.sqrt(d * d + o * o)
                PT[2 * k, i * n + j] = m - r if (oki and OK[i1, j]) else -1.0
                PT[2 * k + 1, i * n + j] = m + r
                if k == 1:
                    PT[6, i * n + j] = yi * z - zi * y
                    PT[7, i * n + j] = zi * x - xi * z
                    PT[8, i * n + j] = xi * y - yi * x


@njit(cache=True, fastmath=FM, error_model="numpy")
def _bounds(n, RX, RY, RC, PT, UB, DET):
    """An upper bound of ``kappa_inv^2`` (``UB``) and ``det R`` (``DET``) of every combination, without eigenvalues.

    Index ``a n^2 + b n + c``; ``UB = -1`` where a chain cannot close (pruning only).

    Cauchy's interlacing with the pairs' ``mu_1 <= mu_2``: ``e_min <= mu_1``, ``e_mid >= max mu_1``,
    ``e_max >= max mu_2``, and ``e_min = det^2 / (e_mid e_max)``, so
    ``kappa^2 = e_min / e_max <= min(min mu_1 / mu_2, det^2 / (max mu_1 (max mu_2)^2))``.
    """
    nn = n * n
    for a in range(n):
        x0, y0, z0 = RX[0, a], RY[0, a], RC[0, a]
        for b in range(n):
            l01, h01 = PT[0, a * n + b], PT[1, a * n + b]
            r01 = l01 / h01
            base = a * nn + b * n
            for cc in range(n):                                             # vectorised
                l12, h12 = PT[2, b * n + cc], PT[3, b * n + cc]
                l02, h02 = PT[4, a * n + cc], PT[5, a * n + cc]
                det = x0 * PT[6, b * n + cc] + y0 * PT[7, b * n + cc] + z0 * PT[8, b * n + cc]
                m1 = max(max(l01, max(l12, l02)), 1e-300)
                m2 = max(h01, max(h12, h02))
                u = min(min(r01, l12 / h12), min(l02 / h02, det * det / (m1 * m2 * m2)))
                ok = l01 > -0.5 and l12 > -0.5 and l02 > -0.5
                UB[base + cc] = u if ok else -1.0
                DET[base + cc] = det


@njit(cache=True, fastmath=FM, error_model="numpy")
def _exact(kc, X, Z, n, j, sgn):
    """kappa_inv of combination ``j`` at the pose ``X = (px, py, cos alpha, sin alpha)``, or -1.

    -1 where it is unreachable or ``sign(det A_hat) != sgn`` (the evaluator's sample at rest).
    """
    a, b, cc = j // (n * n), (j // n) % n, j % n
    reach, kap, det, _s, _e0, _e1, _e2, _e3, _e4, _e5, _t0, _t1, _t2, _q0, _q1, _q2 = sample(
        kc, X[0], X[1], X[2], X[3], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, Z[a, 0], Z[b, 1], Z[cc, 2],
        0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    return kap if (reach and det * sgn > 0.0) else -1.0


@njit(cache=True, fastmath=FM, error_model="numpy")
def _scan(kc, X, Z, n, sgn, kb, ib, UB, DET):
    """First argmax of kappa_inv over the combinations with ``sign(det R) == sgn`` whose kappa exceeds ``kb``.

    Returns ``(kb, ib)`` unchanged when none does. A combination is evaluated only where its bound
    (:func:`_bounds`) reaches ``kb^2`` less a relative 1e-6 for round-off, so the result is np.argmax's.
    """
    thr = kb * kb * (1.0 - 1e-6) if kb > 0.0 else -0.5
    for j in range(n * n * n):
        if UB[j] >= thr and DET[j] * sgn > 0.0:
            k = _exact(kc, X, Z, n, j, sgn)
            if k > kb:
                kb, ib = k, j
                thr = kb * kb * (1.0 - 1e-6)
    return kb, ib


@njit(cache=True, fastmath=FM, error_model="numpy")
def _climb(kc, X, Z, n, sgn, j, OK):
    """Hill-climb over the 6 axis neighbours on the grid from combination ``j``: a local max ``(kappa, index)``.

    On the branch ``sgn`` (``(-1, j)`` when no neighbourhood visited has a combination on it). A lower
    bound of the pose's best only (the exhaustive scans decide).
    """
    nn = n * n
    kb = -1.0
    a, b, cc = j // nn, (j // n) % n, j % n
    if OK[0, a] and OK[1, b] and OK[2, cc]:
        kb = _exact(kc, X, Z, n, j, sgn)
    while True:
        a, b, cc = j // nn, (j // n) % n, j % n
        bj = j
        for m in range(6):              # the 6 neighbours along the axes
            d = 1 if m % 2 == 0 else -1
            a1, b1, c1 = a + (d if m < 2 else 0), b + (d if 2 <= m < 4 else 0), cc + (d if m >= 4 else 0)
            if 0 <= a1 < n and 0 <= b1 < n and 0 <= c1 < n and OK[0, a1] and OK[1, b1] and OK[2, c1]:
                jj = a1 * nn + b1 * n + c1
                k = _exact(kc, X, Z, n, jj, sgn)
                if k > kb:
                    kb, bj = k, jj
        if bj == j:
            return kb, j
        j = bj


@njit(cache=True, fastmath=FM, error_model="numpy")
def _one(c, G, P, refine, L, min_bound, xs, xe, Z, XP, RX, RY, RC, OK, PR, UB, DET, LB, LI, out):
    """The rule for one draw; ``out`` = zeta (3), sign, bound, other. Returns 0 (accepted) or 1 (rejected).

    A branch's bound is the minimum over the path of its best kappa, so only the poses where that best
    can fall below the bound need an exhaustive (pruned) scan: pose 0 is scanned for both branches, every
    other pose gets a lower bound by hill-climbing from the previous pose's best, and then the poses whose
    lower bound is below the branch's current bound are scanned, lowest first. ``XP`` (P, 4) holds the
    poses ``(x, y, cos alpha, sin alpha)``, ``RX .. OK`` (P, 3, n) their rows; ``LB, LI`` (2, P) the lower
    bounds and their combinations (``LI = -1``: the value is exact).
    """
    kc = unpack_robot(c)
    zmax = kc.zeta_max
    step = 2.0 * zmax / (G - 1)
    for a in range(G):
        v = a * step - zmax if a < G - 1 else zmax                           # np.linspace(-zmax, zmax, G)
        Z[a, 0], Z[a, 1], Z[a, 2] = v, v, v
    ds = 1.0 / (P - 1)
    for p in range(P):
        s = p * ds if p < P - 1 else 1.0                                      # np.linspace(0, 1, P)
        px, py, al = xs[0] + s * (xe[0] - xs[0]), xs[1] + s * (xe[1] - xs[1]), xs[2] + s * (xe[2] - xs[2])
        XP[p, 0], XP[p, 1], XP[p, 2], XP[p, 3] = px, py, math.cos(al), math.sin(al)
        _chain_rows(kc, px, py, al, Z, G, RX[p], RY[p], RC[p], OK[p])
    bnd = np.empty(2)
    k00 = np.empty(2)
    i00 = np.empty(2, np.int64)
    _pairs(G, RX[0], RY[0], RC[0], OK[0], PR)
    _bounds(G, RX[0], RY[0], RC[0], PR, UB, DET)
    for q in range(2):
        sgn = 1.0 if q == 0 else -1.0
        kb, ib = _scan(kc, XP[0], Z, G, sgn, -1.0, -1, UB, DET)
        k00[q], i00[q] = kb, max(ib, 0)
        bnd[q] = max(kb, 0.0)
        j = max(ib, 0)
        for p in range(1, P):
            kb, j = _climb(kc, XP[p], Z, G, sgn, j, OK[p])
            LB[q, p], LI[q, p] = kb, j
    if max(bnd[0], bnd[1]) <= 0.0:
        return 1                        # pose 0 unreachable on the grid (the reference raises)
    for p in range(1, P):               # lower bounds both <= 0: scan to tell an unreachable pose
        if LB[0, p] <= 0.0 and LB[1, p] <= 0.0:
            _pairs(G, RX[p], RY[p], RC[p], OK[p], PR)
            _bounds(G, RX[p], RY[p], RC[p], PR, UB, DET)
            for q in range(2):
                kb, ib = _scan(kc, XP[p], Z, G, 1.0 if q == 0 else -1.0, -1.0, -1, UB, DET)
                LB[q, p], LI[q, p] = max(kb, 0.0), -1                         # exact now
            if LB[0, p] <= 0.0 and LB[1, p] <= 0.0:
                return 1                # a pose of the path is unreachable on the grid (the reference raises)
    for q in range(2):
        sgn = 1.0 if q == 0 else -1.0
        while bnd[q] > 0.0:             # the pose with the lowest open lower bound below the bound, if any
            pm, lm = -1, bnd[q]
            for p in range(1, P):
                if LI[q, p] >= 0 and LB[q, p] < lm:
                    pm, lm = p, LB[q, p]
            if pm < 0:
                break
            _pairs(G, RX[pm], RY[pm], RC[pm], OK[pm], PR)
            _bounds(G, RX[pm], RY[pm], RC[pm], PR, UB, DET)
            kb, _ = _scan(kc, XP[pm], Z, G, sgn, LB[q, pm], LI[q, pm], UB, DET)
            LB[q, pm], LI[q, pm] = max(kb, 0.0), -1                            # exact now
            bnd[q] = min(bnd[q], LB[q, pm])
        for p in range(1, P):           # exact values of scanned poses (unreachability scans) count too
            if LI[q, p] < 0:
                bnd[q] = min(bnd[q], LB[q, p])
    if bnd[0] < min_bound and bnd[1] < min_bound:
        return 1                        # neither branch reaches the acceptance threshold
    q = 0 if bnd[0] >= bnd[1] else 1
    best = 1.0 if q == 0 else -1.0
    i0, k_best = i00[q], k00[q]
    za, zb, zc = Z[i0 // (G * G), 0], Z[(i0 // G) % G, 1], Z[i0 % G, 2]
    half = 2.0 * zmax / (G - 1)
    for _ in range(refine):
        ctr = (za, zb, zc)
        for m in range(3):             # np.clip(np.linspace(z - half, z + half, L), -zmax, zmax)
            lo, hi = ctr[m] - half, ctr[m] + half
            st = (hi - lo) / (L - 1)
            for a in range(L):
                v = a * st + lo if a < L - 1 else hi
                Z[a, m] = min(max(v, -zmax), zmax)
        _chain_rows(kc, xs[0], xs[1], xs[2], Z, L, RX[0], RY[0], RC[0], OK[0])
        _pairs(L, RX[0], RY[0], RC[0], OK[0], PR)
        _bounds(L, RX[0], RY[0], RC[0], PR, UB, DET)
        kl, il = _scan(kc, XP[0], Z, L, best, k_best, -1, UB, DET)
        if il >= 0:
            za, zb, zc, k_best = Z[il // (L * L), 0], Z[(il // L) % L, 1], Z[il % L, 2], kl
        half /= 3.0
    out[0], out[1], out[2] = za, zb, zc
    out[3], out[4], out[5] = best, bnd[q], bnd[1 - q]
    return 0


@njit(cache=True, fastmath=FM, error_model="numpy")
def search_nb(c, G, P, refine, L, min_bound, X_start, X_end, status, zeta, sign, bound, other):
    """The start search of the draws ``X_start, X_end`` (N, 3); fills the outputs of ``search_batch``.

    ``c``: :func:`constants`; ``G, P``: grid points per zeta axis and path samples; ``refine, L``: local
    refinements and their points per axis; ``min_bound``: the acceptance threshold (> 0).
    """
    n = max(G, L)
    Z = np.empty((n, 3))
    XP = np.empty((P, 4))
    RX, RY, RC = np.empty((P, 3, n)), np.empty((P, 3, n)), np.empty((P, 3, n))
    OK = np.empty((P, 3, n), dtype=np.bool_)
    PR = np.empty((9, n * n))
    UB, DET = np.empty(n * n * n), np.empty(n * n * n)
    LB, LI = np.empty((2, P)), np.empty((2, P), np.int64)
    out = np.empty(6)
    for i in range(X_start.shape[0]):
        st = _one(c, G, P, refine, L, min_bound, X_start[i], X_end[i], Z, XP, RX, RY, RC, OK, PR, UB, DET, LB, LI,
                  out)
        status[i] = st
        if st == 0:
            zeta[i, 0], zeta[i, 1], zeta[i, 2] = out[0], out[1], out[2]
            sign[i], bound[i], other[i] = int(out[3]), out[4], out[5]


cache.guard(__name__.rsplit(".", 1)[-1], [_chain_rows, _exact, _scan, _climb, _pairs, _bounds, _one, search_nb])
