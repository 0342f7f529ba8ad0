"""The compiled start search of :mod:`pkm_env.start_search` (numba, optional ``fast`` extra).

One call of :func:`search_nb` runs the whole rule for a batch of draws (:func:`_one` per draw): the
rows of the three chains for the values of their own zeta at every path sample (:func:`_chain_rows`),
then per pose and branch the best combination, evaluated exactly only where the interlacing bound of
:func:`_bounds` (a branch-free loop that LLVM vectorises) does not rule it out. Import fails cleanly
without numba.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit

from .envs._numba_step import cos_acos_3

__all__ = ["search_nb", "constants"]

FM = {"contract", "arcp", "afn", "nsz", "reassoc"}


@functools.lru_cache(maxsize=16)
def constants(params) -> np.ndarray:
    """The float64 constants vector of :func:`search_nb` for one :class:`RobotParams` (read-only, cached)."""
    p = params
    ug = np.exp(1j * p.gamma_array)
    org = p.guide_origins
    c = np.array([p.l2, p.l3, p.h, p.l2**2 - p.l3**2, 4.0 * p.l2**2, 1.0 / (2.0 * p.l2), 1.0 / p.l3,
                  ug[0].real, ug[0].imag, ug[1].real, ug[1].imag, ug[2].real, ug[2].imag,
                  org[0, 0], org[0, 1], org[1, 0], org[1, 1], org[2, 0], org[2, 1], *p.sigma_array], dtype=float)
    c.setflags(write=False)
    return c


# ------------------------------------------------------------------ TEMPORARY: until the shared evaluator lands
@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def _row(l2, inv_l3, ke3, fl2, inv_2l2, sig, rx, ry):
    """Eqs. (4)-(5) for one chain from ``rho = C_i - A_i``: ``u(beta)`` and ``disc`` (< 0: cannot close)."""
    d2 = rx * rx + ry * ry
    e3 = d2 + ke3
    disc = fl2 * d2 - e3 * e3
    q = sig * math.sqrt(disc)
    fr = inv_2l2 / d2
    utx, uty = (rx * e3 - ry * q) * fr, (rx * q + ry * e3) * fr
    return (rx - l2 * utx) * inv_l3, (ry - l2 * uty) * inv_l3, disc


@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def _kappa(g0, g1, g2, o0, o1, o2, det_r):
    """sigma_min / sigma_max from S = R R^T (diagonal g, off-diagonal S01, S12, S20, det R)."""
    q = (g0 + g1 + g2) / 3.0
    b0, b1, b2 = g0 - q, g1 - q, g2 - q
    p2 = (b0 * b0 + b1 * b1 + b2 * b2) + 2.0 * (o0 * o0 + o1 * o1 + o2 * o2)
    pp = math.sqrt(max(p2 / 6.0, 1e-300))
    ipp = 1.0 / pp
    b0, b1, b2, o0, o1, o2 = b0 * ipp, b1 * ipp, b2 * ipp, o0 * ipp, o1 * ipp, o2 * ipp
    r = 0.5 * (b0 * (b1 * b2 - o1 * o1) - o0 * (o0 * b2 - o1 * o2) + o2 * (o0 * o1 - b1 * o2))
    e_max = q + 2.0 * pp * cos_acos_3(min(max(r, -1.0), 1.0))
    s_rest = 3.0 * q - e_max
    inv_emax = 1.0 / e_max
    prod = det_r * det_r * inv_emax
    e_mid = 0.5 * (s_rest + math.sqrt(max(s_rest * s_rest - 4.0 * prod, 0.0)))
    return math.sqrt(max(prod, 0.0) * inv_emax / max(e_mid, 1e-300))
# ------------------------------------------------------------------ end TEMPORARY


@njit(cache=True, fastmath=FM, error_model="numpy")
def _chain_rows(c, px, py, alpha, Z, n, RX, RY, RC, OK):
    """Rows ``[u(beta_i), -c_i]`` of each chain i at pose ``(px, py, alpha)`` for its zeta values ``Z[:n, i]``.

    Fills ``RX, RY, RC`` (3, n) and ``OK`` (3, n) (the chain closes).
    """
    l2, inv_l3, h, ke3, fl2, inv_2l2 = c[0], c[6], c[2], c[3], c[4], c[5]
    ex, ey = math.cos(alpha), math.sin(alpha)
    for i in range(3):
        gx, gy, ox, oy, sig = c[7 + 2 * i], c[8 + 2 * i], c[13 + 2 * i], c[14 + 2 * i], c[19 + i]
        uax, uay = ex * gx - ey * gy, ex * gy + ey * gx                       # u(alpha + gamma_i)
        bx, by = (px - ox) - h * uay, (py - oy) + h * uax                     # C_i - guide origin
        for a in range(n):
            z = Z[a, i]
            ubx, uby, disc = _row(l2, inv_l3, ke3, fl2, inv_2l2, sig, bx - z * gx, by - z * gy)
            RX[i, a], RY[i, a], RC[i, a] = ubx, uby, -(ubx * uax + uby * uay)
            OK[i, a] = disc >= 0.0


@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def _gram(x0, y0, z0, x1, y1, z1, x2, y2, z2):
    """``S = R R^T`` of three rows ``[u(beta_i), -c_i]``: diagonal, S01, S12, S20, and ``det R``."""
    det = x0 * (y1 * z2 - z1 * y2) + y0 * (z1 * x2 - x1 * z2) + z0 * (x1 * y2 - y1 * x2)
    return (1.0 + z0 * z0, 1.0 + z1 * z1, 1.0 + z2 * z2, x0 * x1 + y0 * y1 + z0 * z1, x1 * x2 + y1 * y2 + z1 * z2,
            x2 * x0 + y2 * y0 + z2 * z0, det)


@njit(cache=True, fastmath=FM, error_model="numpy")
def _pairs(n, RX, RY, RC, OK, PT):
    """Eigenvalues ``mu_1 <= mu_2`` of the 2 x 2 principal submatrices of S for every pair of rows of chains
    (0, 1), (1, 2) and (0, 2), and the cross products of chains 1 and 2, in ``PT`` (9, n^2):
    rows 0-1 ``mu`` of (0, 1) at ``a n + b``, 2-3 of (1, 2) at ``b n + c``, 4-5 of (0, 2) at ``a n + c``
    (``mu_1 = -1`` where a chain cannot close), 6-8 ``R_1 x R_2`` at ``b n + c``."""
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
    """An upper bound of ``kappa_inv^2`` of every combination (``UB``, -1 where a chain cannot close) and
    ``det R`` (``DET``), index ``a n^2 + b n + c``, without eigenvalues (pruning only).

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


@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def _exact(n, j, sgn, RX, RY, RC):
    """kappa_inv of combination ``j`` (all three chains close) if ``sign(det R) == sgn``, else -1."""
    a, b, cc = j // (n * n), (j // n) % n, j % n
    g0, g1, g2, o0, o1, o2, det = _gram(RX[0, a], RY[0, a], RC[0, a], RX[1, b], RY[1, b], RC[1, b],
                                        RX[2, cc], RY[2, cc], RC[2, cc])
    return _kappa(g0, g1, g2, o0, o1, o2, det) if det * sgn > 0.0 else -1.0


@njit(cache=True, fastmath=FM, error_model="numpy")
def _scan(n, sgn, kb, ib, RX, RY, RC, UB, DET):
    """First argmax of kappa_inv over the combinations with ``sign(det R) == sgn`` whose kappa exceeds ``kb``.

    Returns ``(kb, ib)`` unchanged when none does. A combination is evaluated only where its bound
    (:func:`_bounds`) reaches ``kb^2`` less a relative 1e-6 for round-off, so the result is np.argmax's.
    """
    thr = kb * kb * (1.0 - 1e-6) if kb > 0.0 else -0.5
    for j in range(n * n * n):
        if UB[j] >= thr and DET[j] * sgn > 0.0:
            k = _exact(n, j, sgn, RX, RY, RC)
            if k > kb:
                kb, ib = k, j
                thr = kb * kb * (1.0 - 1e-6)
    return kb, ib


@njit(cache=True, fastmath=FM, error_model="numpy")
def _climb(n, sgn, j, RX, RY, RC, OK):
    """Hill-climb over the 26 grid neighbours from combination ``j``: a local max ``(kappa, index)`` on the
    branch ``sgn`` (``(-1, j)`` when no neighbourhood visited has a combination on it). A lower bound only."""
    nn = n * n
    kb = -1.0
    a, b, cc = j // nn, (j // n) % n, j % n
    if OK[0, a] and OK[1, b] and OK[2, cc]:
        kb = _exact(n, j, sgn, RX, RY, RC)
    while True:
        a, b, cc = j // nn, (j // n) % n, j % n
        bj = j
        for a1 in range(max(a - 1, 0), min(a + 2, n)):
            if not OK[0, a1]:
                continue
            for b1 in range(max(b - 1, 0), min(b + 2, n)):
                if not OK[1, b1]:
                    continue
                for c1 in range(max(cc - 1, 0), min(cc + 2, n)):
                    if OK[2, c1]:
                        jj = a1 * nn + b1 * n + c1
                        k = _exact(n, jj, sgn, RX, RY, RC)
                        if k > kb:
                            kb, bj = k, jj
        if bj == j:
            return kb, j
        j = bj


@njit(cache=True, fastmath=FM, error_model="numpy")
def _one(c, zmax, G, P, refine, L, min_bound, xs, xe, Z, RX, RY, RC, OK, PR, UB, DET, LB, LI, out):
    """The rule for one draw; ``out`` = zeta (3), sign, bound, other. Returns 0 (accepted) or 1 (rejected).

    A branch's bound is the minimum over the path of its best kappa, so only the poses where that best
    can fall below the bound need an exhaustive (pruned) scan: pose 0 is scanned for both branches, every
    other pose gets a lower bound by hill-climbing from the previous pose's best, and then the poses whose
    lower bound is below the branch's current bound are scanned, lowest first. ``RX .. OK`` hold the rows
    of every pose (P, 3, n); ``LB, LI`` (2, P) the lower bounds and their combinations.
    """
    step = 2.0 * zmax / (G - 1)
    for a in range(G):
        v = a * step - zmax if a < G - 1 else zmax                           # np.linspace(-zmax, zmax, G)
        Z[a, 0], Z[a, 1], Z[a, 2] = v, v, v
    ds = 1.0 / (P - 1)
    for p in range(P):
        s = p * ds if p < P - 1 else 1.0
        _chain_rows(c, xs[0] + s * (xe[0] - xs[0]), xs[1] + s * (xe[1] - xs[1]), xs[2] + s * (xe[2] - xs[2]),
                    Z, G, RX[p], RY[p], RC[p], OK[p])
    bnd = np.empty(2)
    k00 = np.empty(2)
    i00 = np.empty(2, np.int64)
    _pairs(G, RX[0], RY[0], RC[0], OK[0], PR)
    _bounds(G, RX[0], RY[0], RC[0], PR, UB, DET)
    for q in range(2):
        sgn = 1.0 if q == 0 else -1.0
        kb, ib = _scan(G, sgn, -1.0, -1, RX[0], RY[0], RC[0], UB, DET)
        k00[q], i00[q] = kb, max(ib, 0)
        bnd[q] = max(kb, 0.0)
        j = max(ib, 0)
        for p in range(1, P):
            kb, j = _climb(G, sgn, j, RX[p], RY[p], RC[p], OK[p])
            LB[q, p], LI[q, p] = kb, j
    if max(bnd[0], bnd[1]) <= 0.0:
        return 1                        # pose 0 unreachable on the grid (the reference raises)
    for p in range(1, P):               # lower bounds both <= 0: scan to tell an unreachable pose
        if LB[0, p] <= 0.0 and LB[1, p] <= 0.0:
            _pairs(G, RX[p], RY[p], RC[p], OK[p], PR)
            _bounds(G, RX[p], RY[p], RC[p], PR, UB, DET)
            for q in range(2):
                kb, ib = _scan(G, 1.0 if q == 0 else -1.0, -1.0, -1, RX[p], RY[p], RC[p], UB, DET)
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
            kb, _ = _scan(G, sgn, LB[q, pm], LI[q, pm], RX[pm], RY[pm], RC[pm], UB, DET)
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
        _chain_rows(c, xs[0], xs[1], xs[2], Z, L, RX[0], RY[0], RC[0], OK[0])
        _pairs(L, RX[0], RY[0], RC[0], OK[0], PR)
        _bounds(L, RX[0], RY[0], RC[0], PR, UB, DET)
        kl, il = _scan(L, best, k_best, -1, RX[0], RY[0], RC[0], UB, DET)
        if il >= 0:
            za, zb, zc, k_best = Z[il // (L * L), 0], Z[(il // L) % L, 1], Z[il % L, 2], kl
        half /= 3.0
    out[0], out[1], out[2] = za, zb, zc
    out[3], out[4], out[5] = best, bnd[q], bnd[1 - q]
    return 0


@njit(cache=True, fastmath=FM, error_model="numpy")
def search_nb(c, zmax, G, P, refine, L, min_bound, X_start, X_end, status, zeta, sign, bound, other):
    """The start search of the draws ``X_start, X_end`` (N, 3); fills the outputs of ``search_batch``."""
    n = max(G, L)
    Z = np.empty((n, 3))
    RX, RY, RC = np.empty((P, 3, n)), np.empty((P, 3, n)), np.empty((P, 3, n))
    OK = np.empty((P, 3, n), dtype=np.bool_)
    PR = np.empty((9, n * n))
    UB, DET = np.empty(n * n * n), np.empty(n * n * n)
    LB, LI = np.empty((2, P)), np.empty((2, P), np.int64)
    out = np.empty(6)
    for i in range(X_start.shape[0]):
        st = _one(c, zmax, G, P, refine, L, min_bound, X_start[i], X_end[i], Z, RX, RY, RC, OK, PR, UB, DET, LB, LI,
                  out)
        status[i] = st
        if st == 0:
            zeta[i, 0], zeta[i, 1], zeta[i, 2] = out[0], out[1], out[2]
            sign[i], bound[i], other[i] = int(out[3]), out[4], out[5]
