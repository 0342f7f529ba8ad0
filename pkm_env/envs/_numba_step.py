"""The control step of :class:`pkm_env.envs._core.Core` compiled with numba (optional ``fast`` extra).

The numpy code of ``_core.Core._step_numpy`` and ``_kernel.evaluate`` (same equations, same order of
the sums; a few divisions replaced by multiplications with a reciprocal), fused into loops over envs and
sub-samples so that an env-step costs well under a microsecond instead of a few hundred numpy calls.
Each complex number of ``_kernel`` is a pair of floats here and the sub-sample code has no branches, so
that LLVM vectorises the loop over a block of envs (:func:`step_nb`). Differences at the round-off
level only: the rigidity's ``cos(acos(r) / 3)`` is a polynomial fit (error < 4e-14, :func:`cos_acos_3`),
and ``u(alpha)`` along a control step is rotated from its first sub-sample by a Taylor series
(:func:`rotate`), so a sub-sample needs no trigonometric call. ``tests/pkm_env/test_env_api.py`` checks
the helpers and that both backends give the same observations, rewards and infos. Import fails cleanly
without numba; the core then uses numpy.

The sample and the step share this module on purpose: numba's on-disk cache does not notice a change
to a function inlined from another file (code elsewhere that inlines :func:`sample` needs its cache
cleared after a change here).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["step_nb", "rest_nb", "accel_nb"]

#: fast-math flags that keep NaN and inf semantics (the step tests x != x and uses inf); reassociation
#: changes round-off only (tested against the numpy backend)
FM = {"contract", "arcp", "afn", "nsz", "reassoc"}
#: monomial coefficients (in x = 2 sqrt((1 + r) / 2) - 1) of a Chebyshev fit of cos(acos(r) / 3)
_ACOS3 = (0.7660444431189825, 0.2474090663233218, -0.015509188437109559, 0.0024663527977167054,
          -0.000504124678161971, 0.00011642563873324437, -2.892003889456742e-05, 7.5402059963014925e-06,
          -2.0354733923422787e-06, 5.662404368289156e-07, -1.603673045748445e-07, 4.3216951611653274e-08,
          -1.241651363077075e-08, 5.576810680749744e-09, -1.707601524656726e-09)


@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def cos_acos_3(r):
    """``cos(acos(r) / 3)`` for r in [-1, 1] (the largest root of ``4 y^3 - 3 y = r``), trig-free.

    A degree-14 Chebyshev fit in ``x = 2 sqrt((1 + r) / 2) - 1``, in which the function is analytic
    (max error 3.9e-14 over [-1, 1], tested), evaluated by Estrin's scheme.
    """
    x = 2.0 * math.sqrt(max(0.5 * (1.0 + r), 0.0)) - 1.0
    c = _ACOS3
    x2 = x * x
    x4 = x2 * x2
    x8 = x4 * x4
    lo = ((c[0] + c[1] * x) + (c[2] + c[3] * x) * x2) + ((c[4] + c[5] * x) + (c[6] + c[7] * x) * x2) * x4
    hi = ((c[8] + c[9] * x) + (c[10] + c[11] * x) * x2) + ((c[12] + c[13] * x) + c[14] * x2) * x4
    return lo + hi * x8


@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def sgn(x):
    """``np.sign`` of a float (NaN stays NaN), inlined."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else (0.0 if x == 0.0 else x))


@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def rotate(ex, ey, d):
    """``u(a_ref + d)`` as ``(x, y)`` given ``(ex, ey) = u(a_ref)``, for ``|d| < 0.1`` (Taylor, < 1e-20)."""
    d2 = d * d
    cd = 1.0 + d2 * (-1.0 / 2.0 + d2 * (1.0 / 24.0 + d2 * (-1.0 / 720.0 + d2 * (1.0 / 40320.0 + d2 * (
        -1.0 / 3628800.0 + d2 * (1.0 / 479001600.0))))))
    sd = d * (1.0 + d2 * (-1.0 / 6.0 + d2 * (1.0 / 120.0 + d2 * (-1.0 / 5040.0 + d2 * (1.0 / 362880.0 + d2 * (
        -1.0 / 39916800.0))))))
    return ex * cd - ey * sd, ex * sd + ey * cd


@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def _chain(cc, ugx, ugy, sig, uax, uay, rx, ry, d2, inv_d2, pdx, pdy, pddx, pddy, xd2, xdd2, zdm, zddm):
    """One chain: eqs. (4)-(5), its rates and accelerations and its terms of eq. (18) (as ``_kernel``).

    ``(ugx, ugy) = u(gamma)``, ``(uax, uay) = u(alpha + gamma)``, ``(rx, ry) = rho``, ``d2 = |rho|^2``.
    Returns ``u(theta), u(beta)`` (4 floats), ``thetadot``, ``s = sin(beta - theta)``, ``r_zeta, r_theta``,
    ``nu``, the two components of ``u(beta - alpha - gamma)`` and ``disc`` (< 0: the chain cannot close).
    """
    l2, l3, h, ke3, fl2, k2, k3, k4, mzz, mtt, mbb, _mn, _in, inv_l2, inv_l3, inv_2l2 = cc
    e3 = d2 + ke3
    disc = fl2 * d2 - e3 * e3
    q = sig * math.sqrt(disc)
    fr = inv_d2 * inv_2l2
    utx, uty = (rx * e3 - ry * q) * fr, (rx * q + ry * e3) * fr
    ubx, uby = (rx - l2 * utx) * inv_l3, (ry - l2 * uty) * inv_l3
    tbr = utx * ubx + uty * uby
    s = utx * uby - uty * ubx
    inv_s = 1.0 / s
    inv_l2s, inv_l3s = inv_s * inv_l2, inv_s * inv_l3
    hx = h * xd2
    wx = pdx - hx * uax - zdm * ugx
    wy = pdy - hx * uay - zdm * ugy
    thd = (ubx * wx + uby * wy) * inv_l2s
    bed = -(utx * wx + uty * wy) * inv_l3s
    td2, bd2 = thd * thd, bed * bed
    hr, hi = h * xdd2, h * (xd2 * xd2)
    at, ab = l2 * td2, l3 * bd2
    w2x = pddx - (hr * uax - hi * uay) - zddm * ugx + at * utx + ab * ubx
    w2y = pddy - (hr * uay + hi * uax) - zddm * ugy + at * uty + ab * uby
    tdd = (ubx * w2x + uby * w2y) * inv_l2s
    bdd = -(utx * w2x + uty * w2y) * inv_l3s
    gtr, gti = ugx * utx + ugy * uty, ugy * utx - ugx * uty
    gbr, gbi = ugx * ubx + ugy * uby, ugy * ubx - ugx * uby
    m_zt, m_zb, m_tb = k2 * gti, k3 * gbi, k4 * tbr
    rz = mzz * zddm + m_zt * tdd + m_zb * bdd - k2 * td2 * gtr - k3 * bd2 * gbr
    rt = m_zt * zddm + mtt * tdd + m_tb * bdd - k4 * bd2 * s
    r_b = m_zb * zddm + m_tb * tdd + mbb * bdd + k4 * td2 * s
    return (utx, uty, ubx, uby, thd, s, rz, rt, -r_b * inv_l3, ubx * uax + uby * uay, uby * uax - ubx * uay,
            disc)


@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def _cof(h, uax, uay, ca, ubx, uby, cb):
    """Cofactor ``a x b`` of two columns ``(u(beta), -h c)`` of ``A^T / l3``: (x, y, z)."""
    ha, hb = -h * ca, -h * cb
    return -(ha * uby - hb * uay), ha * ubx - hb * uax, uax * uby - uay * ubx


@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def sample(cc, g, o, sg, px, py, ex, ey, xd0, xd1, xd2, xdd0, xdd1, xdd2, z0, z1, z2, zd0, zd1, zd2,
           a0, a1, a2):
    """The robot at one sample, without friction (the caller adds it and sets inf where singular).

    ``cc``: the 16 constants of :func:`_chain`; ``g, o``: u(gamma_i) and the guide origins as 6 floats
    each; ``sg``: the 3 branch signs; ``(px, py, alpha)`` with ``(ex, ey) = u(alpha)``, the pose rates,
    zeta, zetadot and zetaddot. Returns ``reach, kappa, detR, singular``, the 6 efforts (Theta order),
    the 3 theta rates and the 3 ``|rho_i|^2`` (valid also when not ``reach``; the rest is then junk).
    """
    l2, h, mn, inn = cc[0], cc[2], cc[11], cc[12]
    gx0, gy0, gx1, gy1, gx2, gy2 = g
    uax0, uay0 = ex * gx0 - ey * gy0, ex * gy0 + ey * gx0
    uax1, uay1 = ex * gx1 - ey * gy1, ex * gy1 + ey * gx1
    uax2, uay2 = ex * gx2 - ey * gy2, ex * gy2 + ey * gx2
    rx0, ry0 = (px - o[0]) - h * uay0 - z0 * gx0, (py - o[1]) + h * uax0 - z0 * gy0
    rx1, ry1 = (px - o[2]) - h * uay1 - z1 * gx1, (py - o[3]) + h * uax1 - z1 * gy1
    rx2, ry2 = (px - o[4]) - h * uay2 - z2 * gx2, (py - o[5]) + h * uax2 - z2 * gy2
    d0 = rx0 * rx0 + ry0 * ry0
    d1 = rx1 * rx1 + ry1 * ry1
    d2 = rx2 * rx2 + ry2 * ry2
    d01 = d0 * d1
    inv_all = 1.0 / (d01 * d2)       # the three 1 / d2 from one division
    inv_01 = inv_all * d2
    utx0, uty0, ubx0, uby0, td0, s0, rz0, rt0, nu0, c0, a_0, q0 = _chain(
        cc, gx0, gy0, sg[0], uax0, uay0, rx0, ry0, d0, inv_01 * d1, xd0, xd1, xdd0, xdd1, xd2, xdd2, zd0, a0)
    utx1, uty1, ubx1, uby1, td1, s1, rz1, rt1, nu1, c1, a_1, q1 = _chain(
        cc, gx1, gy1, sg[1], uax1, uay1, rx1, ry1, d1, inv_01 * d0, xd0, xd1, xdd0, xdd1, xd2, xdd2, zd1, a1)
    utx2, uty2, ubx2, uby2, td2, s2, rz2, rt2, nu2, c2, a_2, q2 = _chain(
        cc, gx2, gy2, sg[2], uax2, uay2, rx2, ry2, d2, inv_all * d01, xd0, xd1, xdd0, xdd1, xd2, xdd2, zd2, a2)
    reach = not (q0 < 0.0 or q1 < 0.0 or q2 < 0.0)
    rhx = -mn * xdd0 - ((uby0 * nu0 + uby1 * nu1) + uby2 * nu2)
    rhy = -mn * xdd1 + ((ubx0 * nu0 + ubx1 * nu1) + ubx2 * nu2)
    rha = -inn * xdd2 + h * ((a_0 * nu0 + a_1 * nu1) + a_2 * nu2)
    cx0, cy0, cz0 = _cof(h, ubx1, uby1, c1, ubx2, uby2, c2)
    cx1, cy1, cz1 = _cof(h, ubx2, uby2, c2, ubx0, uby0, c0)
    cx2, cy2, cz2 = _cof(h, ubx0, uby0, c0, ubx1, uby1, c1)
    det = (ubx0 * cx0 + uby0 * cy0) + (-h * c0) * cz0
    inv_det = 1.0 / det
    mu0 = -((rhx * cx0 + rhy * cy0) + rha * cz0) * inv_det
    mu1 = -((rhx * cx1 + rhy * cy1) + rha * cz1) * inv_det
    mu2 = -((rhx * cx2 + rhy * cy2) + rha * cz2) * inv_det
    lx0, ly0 = mu0 * ubx0 - nu0 * uby0, mu0 * uby0 + nu0 * ubx0
    lx1, ly1 = mu1 * ubx1 - nu1 * uby1, mu1 * uby1 + nu1 * ubx1
    lx2, ly2 = mu2 * ubx2 - nu2 * uby2, mu2 * uby2 + nu2 * ubx2
    f0 = rz0 + (lx0 * gx0 + ly0 * gy0)
    f1 = rz1 + (lx1 * gx1 + ly1 * gy1)
    f2 = rz2 + (lx2 * gx2 + ly2 * gy2)
    t0 = rt0 - l2 * (lx0 * uty0 - ly0 * utx0)
    t1 = rt1 - l2 * (lx1 * uty1 - ly1 * utx1)
    t2 = rt2 - l2 * (lx2 * uty2 - ly2 * utx2)
    # rigidity: eigenvalues of S = R R^T with rows [u(beta_i), -c_i]
    g0, g1, g2 = 1.0 + c0 * c0, 1.0 + c1 * c1, 1.0 + c2 * c2
    o0 = (ubx0 * ubx1 + uby0 * uby1) + c0 * c1
    o1 = (ubx1 * ubx2 + uby1 * uby2) + c1 * c2
    o2 = (ubx2 * ubx0 + uby2 * uby0) + c2 * c0
    det_r = det / h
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
    kappa = math.sqrt(max(prod, 0.0) * inv_emax / max(e_mid, 1e-300))     # sqrt(e_min / e_max)
    # |detR| < 1e-9 sqrt(g0 g1 g2), squared (no square root)
    singular = det_r * det_r < 1e-18 * (g0 * g1 * g2) or abs(s0) < 1e-9 or abs(s1) < 1e-9 or abs(s2) < 1e-9
    return reach, kappa, det_r, singular, t0, t1, t2, f0, f1, f2, td0, td1, td2, d0, d1, d2


# indices into the constants vector built by _core.Core
L2, L3, H, KE3, FOURL2SQ, K2, K3, K4, MZZ, MTT, MBB, MN, IN, ZMAX, VMAX, DT, RIGTHR, ADIFF, LSUM, FRIC = range(20)
W0 = 20          # 8 reward weights from here
CAP, INV_L2, INV_L3, INV_2L2 = 28, 29, 30, 31
#: envs per block: the sub-sample loop runs over the envs of a block with all per-env values in rows of
#: one scratch vector ``W[row * B + j]`` (compile-time offsets: LLVM proves the rows disjoint and vectorises)
B = 32
#: rows of W. Per env for the whole step: zeta, zetadot and zetaddot of the step (3 each), the task's start
#: pose and its change (3 each), 6 effort-ratio maxima (RA0..RA0+5), then one row each (TS..SREACH: start
#: time, 1 / duration, duration, u(alpha_ref), alpha_ref and the running maxima/minima/flags); per sub-sample:
#: u(alpha) (PEX, PEY) and the last |rho_i|^2, zeta, pose, pose rate and acceleration (3 rows each)
ZE0, V00, ACC0, XS0, DX0 = 0, 3, 6, 9, 12
RA0 = 15
(TS, IT, TI, EX, EY, AREF, KMIN, CROSS, SEXIT, UNR, ZUSE, SUSE, PREV, LKAP, LDET, VPEAK, SKMIN, SKSUM, SCOUNT,
 SSTROKE, SSPEED, SCROSS, SREACH, PEX, PEY) = range(21, 46)
D20, LZ0, PX0, PXD0, PXDD0 = 46, 49, 52, 55, 58
NROWS = 61


@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def _quintic(t, iT):
    """Path parameter ``s(tau)`` and its first two derivatives in tau at ``tau = clip(t / T)``."""
    tau = min(max(t * iT, 0.0), 1.0)
    tau2, omt = tau * tau, 1.0 - tau
    return (tau2 * tau * (10.0 - 15.0 * tau + 6.0 * tau2), 30.0 * tau2 * (omt * omt),
            60.0 * tau * omt * (1.0 - 2.0 * tau))


@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def _consts(c, ug, origin, sig):
    """The constant tuples of :func:`sample` from the constants vector and the complex arrays of ``_kernel``."""
    cc = (c[L2], c[L3], c[H], c[KE3], c[FOURL2SQ], c[K2], c[K3], c[K4], c[MZZ], c[MTT], c[MBB], c[MN], c[IN],
          c[INV_L2], c[INV_L3], c[INV_2L2])
    g = (ug[0].real, ug[0].imag, ug[1].real, ug[1].imag, ug[2].real, ug[2].imag)
    o = (origin[0].real, origin[0].imag, origin[1].real, origin[1].imag, origin[2].real, origin[2].imag)
    return cc, g, o, (sig[0].imag, sig[1].imag, sig[2].imag)


@njit(cache=True, fastmath=FM, error_model="numpy")
def rest_nb(c, ug, origin, sig, X, z, L0, reach, kappa, det, d2):
    """The envs at rest at poses ``X`` (m, 3) and zeta ``z`` (m, 3), as ``_kernel.evaluate`` (for resets).

    Fills ``L0`` (m, 6, 3) (efforts per unit zetaddot: NaN if unreachable, inf if singular), ``reach``
    (m,), ``kappa`` (m,) (0 if unreachable), ``det`` (m,) (NaN if unreachable) and ``d2`` (m, 3).
    """
    cc, g, o, sg = _consts(c, ug, origin, sig)
    for i in range(X.shape[0]):
        ex, ey = math.cos(X[i, 2]), math.sin(X[i, 2])
        for m in range(3):
            ok, kap, dr, singular, e0, e1, e2, e3, e4, e5, _t0, _t1, _t2, q0, q1, q2 = sample(
                cc, g, o, sg, X[i, 0], X[i, 1], ex, ey, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, z[i, 0], z[i, 1], z[i, 2],
                0.0, 0.0, 0.0, 1.0 if m == 0 else 0.0, 1.0 if m == 1 else 0.0, 1.0 if m == 2 else 0.0)
            bad = np.nan if not ok else (np.inf if singular else 0.0)
            L0[i, 0, m], L0[i, 1, m], L0[i, 2, m] = (bad, bad, bad) if bad != 0.0 else (e0, e1, e2)
            L0[i, 3, m], L0[i, 4, m], L0[i, 5, m] = (bad, bad, bad) if bad != 0.0 else (e3, e4, e5)
        reach[i] = ok
        kappa[i] = kap if ok else 0.0
        det[i] = dr if ok else np.nan
        d2[i, 0], d2[i, 1], d2[i, 2] = q0, q1, q2


@njit(cache=True, fastmath=FM, error_model="numpy")
def step_nb(c, ug, origin, sig, coul, visc, inv_lim, inv_tlim, offsets, action,
            zeta, zd, step_idx, X0, dX, T, kappa_s, det_s, margin, ratio_s, L0, clipped_total,
            s_peak, s_kmin, s_ksum, s_count, s_stroke, s_speed, s_cross, s_reach,
            record, zh, vh, O, acc_mode, acc_in):
    """Advance all envs; writes the state in place and the step's outputs in ``O`` (22, n).

    ``acc_mode``: the zetaddot of the step is ``acc_in`` (n, 3) (``action_mode="acceleration"``, from
    :func:`accel_nb`) instead of ``(action * vmax - zetadot) / dt``; ``action`` still counts the clipping.

    Per block of :data:`B` envs: a scalar loop over the envs sets up their rows of ``W``, then per
    sub-sample a vectorised loop computes the path, one the robot and the running maxima/minima, and a
    scalar loop over the envs writes the state, reward and outputs.
    """
    n, K = action.shape[0], offsets.shape[0]
    W = np.empty(NROWS * B)
    cc, g, o, sg = _consts(c, ug, origin, sig)
    il0, il1, il2, il3, il4, il5 = inv_lim[0], inv_lim[1], inv_lim[2], inv_lim[3], inv_lim[4], inv_lim[5]
    it0, it1, it2 = inv_tlim[0], inv_tlim[1], inv_tlim[2]
    cl0, cl1, cl2, cl3, cl4, cl5 = coul[0], coul[1], coul[2], coul[3], coul[4], coul[5]
    vi0, vi1, vi2, vi3, vi4, vi5 = visc[0], visc[1], visc[2], visc[3], visc[4], visc[5]
    dt, vmax, zmax, cap = c[DT], c[VMAX], c[ZMAX], c[CAP]
    izmax, ivmax = 1.0 / zmax, 1.0 / vmax
    ztol, vtol = zmax * (1 + 1e-9), vmax * (1 + 1e-9)
    fric = c[FRIC] != 0.0
    inf = np.inf
    for b0 in range(0, n, B):
        nb = min(B, n - b0)
        big = False                     # some env turns by >= 0.1 rad in this step: cos/sin needed
        for j in range(nb):
            i = b0 + j
            clipped = 0
            for m in range(3):
                a = action[i, m]
                ac = min(max(a, -1.0), 1.0)
                if ac != a:
                    clipped += 1
                v0 = zd[i, m]
                W[(ZE0 + m) * B + j] = zeta[i, m]
                W[(V00 + m) * B + j] = v0
                W[(ACC0 + m) * B + j] = acc_in[i, m] if acc_mode else (ac * vmax - v0) / dt
                W[(XS0 + m) * B + j] = X0[i, m]
                W[(DX0 + m) * B + j] = dX[i, m]
            clipped_total[i] += clipped
            O[19, i] = clipped
            r0max = 0.0
            for jj in range(6):
                r = 0.0
                if step_idx[i] == 0:   # the t = 0 sample with this step's zetaddot (efforts at rest: linear)
                    r = abs(L0[i, jj, 0] * W[ACC0 * B + j] + L0[i, jj, 1] * W[(ACC0 + 1) * B + j]
                            + L0[i, jj, 2] * W[(ACC0 + 2) * B + j]) * inv_lim[jj]
                W[(RA0 + jj) * B + j] = r
                r0max = max(r0max, r)
            t0 = step_idx[i] * dt
            iT = 1.0 / T[i]
            W[TS * B + j], W[IT * B + j], W[TI * B + j] = t0, iT, T[i]
            a_ref = X0[i, 2] + _quintic(t0 + offsets[0], iT)[0] * dX[i, 2]
            W[EX * B + j], W[EY * B + j], W[AREF * B + j] = math.cos(a_ref), math.sin(a_ref), a_ref
            if abs(X0[i, 2] + _quintic(t0 + offsets[K - 1], iT)[0] * dX[i, 2] - a_ref) >= 0.099:
                big = True
            W[KMIN * B + j], W[CROSS * B + j], W[SEXIT * B + j], W[UNR * B + j] = inf, 0.0, 0.0, 0.0
            W[ZUSE * B + j], W[SUSE * B + j], W[PREV * B + j] = 0.0, 0.0, sgn(det_s[i])
            W[VPEAK * B + j], W[SKMIN * B + j], W[SKSUM * B + j], W[SCOUNT * B + j] = r0max, s_kmin[i], s_ksum[i], 0.0
            W[SSTROKE * B + j] = 1.0 if s_stroke[i] else 0.0
            W[SSPEED * B + j] = 1.0 if s_speed[i] else 0.0
            W[SCROSS * B + j] = 1.0 if s_cross[i] else 0.0
            W[SREACH * B + j] = 1.0 if s_reach[i] else 0.0
        for k in range(K):
            s = offsets[k]
            s22 = s * s * 0.5
            for j in range(nb):         # the path (vectorised)
                iT = W[IT * B + j]
                sq, ds, dds = _quintic(W[TS * B + j] + s, iT)
                dsT, ddsT = ds * iT, dds * (iT * iT)
                d0, d1, d2 = W[DX0 * B + j], W[(DX0 + 1) * B + j], W[(DX0 + 2) * B + j]
                W[PX0 * B + j] = W[XS0 * B + j] + sq * d0         # no inner loop: LLVM vectorises innermost loops
                W[(PX0 + 1) * B + j] = W[(XS0 + 1) * B + j] + sq * d1
                W[(PX0 + 2) * B + j] = W[(XS0 + 2) * B + j] + sq * d2
                W[PXD0 * B + j], W[(PXD0 + 1) * B + j], W[(PXD0 + 2) * B + j] = dsT * d0, dsT * d1, dsT * d2
                W[PXDD0 * B + j], W[(PXDD0 + 1) * B + j], W[(PXDD0 + 2) * B + j] = ddsT * d0, ddsT * d1, ddsT * d2
                W[PEX * B + j], W[PEY * B + j] = rotate(W[EX * B + j], W[EY * B + j],
                                                        W[(PX0 + 2) * B + j] - W[AREF * B + j])
            if big:
                for j in range(nb):
                    a = W[(PX0 + 2) * B + j]
                    if abs(a - W[AREF * B + j]) >= 0.1:
                        W[PEX * B + j], W[PEY * B + j] = math.cos(a), math.sin(a)
            for j in range(nb):         # the robot and the running scores (vectorised)
                z0 = W[ZE0 * B + j] + W[V00 * B + j] * s + W[ACC0 * B + j] * s22
                z1 = W[(ZE0 + 1) * B + j] + W[(V00 + 1) * B + j] * s + W[(ACC0 + 1) * B + j] * s22
                z2 = W[(ZE0 + 2) * B + j] + W[(V00 + 2) * B + j] * s + W[(ACC0 + 2) * B + j] * s22
                a0, a1, a2 = W[ACC0 * B + j], W[(ACC0 + 1) * B + j], W[(ACC0 + 2) * B + j]
                zd0, zd1, zd2 = W[V00 * B + j] + a0 * s, W[(V00 + 1) * B + j] + a1 * s, W[(V00 + 2) * B + j] + a2 * s
                reach, kap, det, singular, e0, e1, e2, e3, e4, e5, td0, td1, td2, q0, q1, q2 = sample(
                    cc, g, o, sg, W[PX0 * B + j], W[(PX0 + 1) * B + j], W[PEX * B + j], W[PEY * B + j],
                    W[PXD0 * B + j], W[(PXD0 + 1) * B + j], W[(PXD0 + 2) * B + j],
                    W[PXDD0 * B + j], W[(PXDD0 + 1) * B + j], W[(PXDD0 + 2) * B + j],
                    z0, z1, z2, zd0, zd1, zd2, a0, a1, a2)
                if fric:
                    e0 = (e0 + cl0 * sgn(td0)) + vi0 * td0
                    e1 = (e1 + cl1 * sgn(td1)) + vi1 * td1
                    e2 = (e2 + cl2 * sgn(td2)) + vi2 * td2
                    e3 = (e3 + cl3 * sgn(zd0)) + vi3 * zd0
                    e4 = (e4 + cl4 * sgn(zd1)) + vi4 * zd1
                    e5 = (e5 + cl5 * sgn(zd2)) + vi5 * zd2
                sing = singular and reach
                r0 = inf if sing or not reach else abs(e0) * il0
                r1 = inf if sing or not reach else abs(e1) * il1
                r2 = inf if sing or not reach else abs(e2) * il2
                r3 = inf if sing or not reach else abs(e3) * il3
                r4 = inf if sing or not reach else abs(e4) * il4
                r5 = inf if sing or not reach else abs(e5) * il5
                W[RA0 * B + j] = max(W[RA0 * B + j], r0)
                W[(RA0 + 1) * B + j] = max(W[(RA0 + 1) * B + j], r1)
                W[(RA0 + 2) * B + j] = max(W[(RA0 + 2) * B + j], r2)
                W[(RA0 + 3) * B + j] = max(W[(RA0 + 3) * B + j], r3)
                W[(RA0 + 4) * B + j] = max(W[(RA0 + 4) * B + j], r4)
                W[(RA0 + 5) * B + j] = max(W[(RA0 + 5) * B + j], r5)
                smax = max(max(max(max(max(max(0.0, r0), r1), r2), r3), r4), r5)
                if not reach:
                    kap, det, td0, td1, td2 = 0.0, np.nan, np.nan, np.nan, np.nan
                W[UNR * B + j] = 1.0 if not reach else W[UNR * B + j]
                W[KMIN * B + j] = min(W[KMIN * B + j], kap)
                sd = sgn(det)
                cr = sd == 0.0 or sd * W[PREV * B + j] < 0.0
                W[CROSS * B + j] = 1.0 if cr else W[CROSS * B + j]
                W[PREV * B + j] = sd
                az0, az1, az2 = abs(z0), abs(z1), abs(z2)
                exit_ = az0 > zmax or az1 > zmax or az2 > zmax
                W[SEXIT * B + j] = 1.0 if exit_ else W[SEXIT * B + j]
                valid = W[TS * B + j] + s <= W[TI * B + j] + 1e-9
                out = az0 > ztol or az1 > ztol or az2 > ztol
                W[SSTROKE * B + j] = 0.0 if valid and out else W[SSTROKE * B + j]
                W[ZUSE * B + j] = max(W[ZUSE * B + j], max(max(az0, az1), az2) * izmax)
                tr0, tr1, tr2 = abs(td0) * it0, abs(td1) * it1, abs(td2) * it2
                az0, az1, az2 = abs(zd0), abs(zd1), abs(zd2)
                su = max(max(max(az0, az1), az2) * ivmax, max(max(tr0 if tr0 == tr0 else 1.0,
                                                                   tr1 if tr1 == tr1 else 1.0),
                                                               tr2 if tr2 == tr2 else 1.0))
                W[SUSE * B + j] = max(W[SUSE * B + j], su)
                sp_ok = (tr0 <= 1 + 1e-9 and tr1 <= 1 + 1e-9 and tr2 <= 1 + 1e-9
                         and az0 <= vtol and az1 <= vtol and az2 <= vtol)
                W[VPEAK * B + j] = max(W[VPEAK * B + j], smax) if valid else W[VPEAK * B + j]
                W[SKMIN * B + j] = min(W[SKMIN * B + j], kap) if valid else W[SKMIN * B + j]
                W[SKSUM * B + j] += kap if valid else 0.0
                W[SCOUNT * B + j] += 1.0 if valid else 0.0
                W[SSPEED * B + j] = 0.0 if valid and not sp_ok else W[SSPEED * B + j]
                W[SCROSS * B + j] = 1.0 if valid and cr else W[SCROSS * B + j]
                W[SREACH * B + j] = 0.0 if valid and not reach else W[SREACH * B + j]
                W[LKAP * B + j], W[LDET * B + j] = kap, det
                W[D20 * B + j], W[(D20 + 1) * B + j], W[(D20 + 2) * B + j] = q0, q1, q2
                W[LZ0 * B + j], W[(LZ0 + 1) * B + j], W[(LZ0 + 2) * B + j] = z0, z1, z2
        for j in range(nb):             # new state, reward and outputs (scalar)
            i = b0 + j
            s_peak[i] = max(s_peak[i], W[VPEAK * B + j])
            s_kmin[i], s_ksum[i] = W[SKMIN * B + j], W[SKSUM * B + j]
            s_count[i] += int(W[SCOUNT * B + j])
            s_stroke[i], s_speed[i] = W[SSTROKE * B + j] != 0.0, W[SSPEED * B + j] != 0.0
            s_cross[i], s_reach[i] = W[SCROSS * B + j] != 0.0, W[SREACH * B + j] != 0.0
            det_s[i] = W[LDET * B + j]
            kappa_s[i] = W[LKAP * B + j]
            dv2 = 0.0
            for m in range(3):
                v0 = W[(V00 + m) * B + j]
                v1 = v0 + W[(ACC0 + m) * B + j] * dt if acc_mode else min(max(action[i, m], -1.0), 1.0) * vmax
                zeta[i, m] = W[(LZ0 + m) * B + j]
                zd[i, m] = v1
                dd = math.sqrt(W[(D20 + m) * B + j])
                margin[i, m] = min(dd - c[ADIFF], c[LSUM] - dd)
                dvm = (v1 - v0) / vmax
                dv2 += dvm * dvm
            peak = 0.0
            for jj in range(6):
                ra = W[(RA0 + jj) * B + j]
                ratio_s[i, jj] = min(ra, cap)
                peak = max(peak, ra)
            peak = min(peak, cap)
            step_idx[i] += 1
            if record:
                jj = min(step_idx[i], zh.shape[1] - 1)
                for m in range(3):
                    zh[i, jj, m] = zeta[i, m]
                    vh[i, jj, m] = zd[i, m]
            stroke_exit, unreachable = W[SEXIT * B + j] != 0.0, W[UNR * B + j] != 0.0
            crossing = W[CROSS * B + j] != 0.0
            terminated = stroke_exit or unreachable
            truncated = (not terminated) and step_idx[i] * dt >= T[i] - 1e-9
            kmin = 0.0 if crossing else W[KMIN * B + j]
            low = max(0.0, 1.0 - kmin / c[RIGTHR])
            excess = max(0.0, peak - 1.0)
            terms0 = c[W0] * kmin
            terms1 = -c[W0 + 1] * low
            terms2 = -c[W0 + 2] * excess
            terms3 = -c[W0 + 3] * peak * peak
            terms4 = -c[W0 + 4] * min(max((W[ZUSE * B + j] - 0.9) / 0.1, 0.0), 2.0)
            terms5 = -c[W0 + 5] * min(max((W[SUSE * B + j] - 0.9) / 0.1, 0.0), 2.0)
            terms6 = -c[W0 + 6] * (dv2 / 3.0)
            terms7 = -c[W0 + 7] * (1.0 if terminated else 0.0)
            O[0, i] = terms0 + terms1 + terms2 + terms3 + terms4 + terms5 + terms6 + terms7
            O[1, i], O[2, i], O[3, i], O[4, i] = terminated, truncated, stroke_exit, unreachable
            O[5, i], O[6, i], O[7, i], O[8, i] = terms0, terms1, terms2, terms3
            O[9, i], O[10, i], O[11, i], O[12, i] = terms4, terms5, terms6, terms7
            O[13, i], O[14, i], O[15, i] = excess + low, excess, low
            O[16, i], O[17, i], O[18, i] = peak, kmin, crossing
            O[20, i], O[21, i] = clipped_total[i], step_idx[i] * dt


# ------------------------------------------------------------------ action_mode="acceleration"
@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def _upper_stroke(z, v, dt, zmax, decel):
    """``action_modes._upper_stroke`` for one axis."""
    r = zmax - z - 0.5 * v * dt
    if r >= 0.0:
        half = 0.5 * decel * dt
        return (-half + math.sqrt(half * half + 2.0 * decel * r) - v) / dt
    return -v * v / (2.0 * max(zmax - z, 1e-300))


@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def _combine(plo, phi, slo, shi):
    """``action_modes.combine`` for one axis."""
    if slo > shi:
        slo = shi = 0.5 * (slo + shi)
    return min(max(slo, plo), phi), min(max(shi, plo), phi)


@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def _zeta_forces(cc, g, o, sg, X0, dX, i, t, iT, ex, ey, zeta, zd, s, u0, u1, u2, rg, kg, adiff, lsum):
    """The zeta forces of env ``i`` at ``s`` after the step's start ``t``, with ``u(alpha) = (ex, ey)``.

    The zetaddot is ``(u0, u1, u2)`` (the state moving with it). Returns ``valid, guarded, F1, F2, F3``
    (valid: reachable and not singular; guarded: also above the reach and rigidity guards).
    """
    sq, ds, dds = _quintic(t + s, iT)
    dsT, ddsT = ds * iT, dds * (iT * iT)
    hs = 0.5 * s * s
    reach, kap, _det, singular, _e0, _e1, _e2, f0, f1, f2, _t0, _t1, _t2, q0, q1, q2 = sample(
        cc, g, o, sg, X0[i, 0] + sq * dX[i, 0], X0[i, 1] + sq * dX[i, 1], ex, ey,
        dsT * dX[i, 0], dsT * dX[i, 1], dsT * dX[i, 2], ddsT * dX[i, 0], ddsT * dX[i, 1], ddsT * dX[i, 2],
        zeta[i, 0] + zd[i, 0] * s + u0 * hs, zeta[i, 1] + zd[i, 1] * s + u1 * hs, zeta[i, 2] + zd[i, 2] * s + u2 * hs,
        zd[i, 0] + u0 * s, zd[i, 1] + u1 * s, zd[i, 2] + u2 * s, u0, u1, u2)
    valid = reach and not singular
    d0, d1, d2 = math.sqrt(q0), math.sqrt(q1), math.sqrt(q2)
    mg = min(min(min(d0 - adiff, lsum - d0), min(d1 - adiff, lsum - d1)), min(d2 - adiff, lsum - d2))
    return valid, valid and mg >= rg and kap >= kg, f0, f1, f2


@njit(cache=True, fastmath=FM, error_model="numpy")
def accel_nb(c, ug, origin, sig, offsets, action, zeta, zd, step_idx, X0, dX, T, am, acc, infeasible):
    """``action_modes.AccelerationMode.accelerations`` of every env (the numpy code, same order).

    ``am``: ``decel, amax, zmax, fmax (3), viscous (3), reach guard, kappa guard``. Writes ``acc`` (n, 3)
    [m/s^2] and ``infeasible`` (n,) bool. The robot is evaluated by :func:`sample` at zero zetaddot at the
    step's start and its K sub-samples, and at the three unit zetaddots at the start and the end, in loops
    over the envs that LLVM vectorises (``u(alpha)`` rotated from the start as in :func:`step_nb`); then a
    scalar loop per env intersects the intervals.
    """
    cc, g, o, sg = _consts(c, ug, origin, sig)
    n, K = action.shape[0], offsets.shape[0]
    P = K + 1
    dt, vmax = c[DT], c[VMAX]
    decel, amax, zmax, rg, kg = am[0], am[1], am[2], am[9], am[10]
    adiff, lsum = c[ADIFF], c[LSUM]
    inf = np.inf
    t0, iT = np.empty(n), np.empty(n)
    EX, EY = np.empty((P, n)), np.empty((P, n))
    for i in range(n):                  # start times and u(alpha) at every sample (scalar)
        t0[i], iT[i] = step_idx[i] * dt, 1.0 / T[i]
        a_ref = X0[i, 2] + _quintic(t0[i], iT[i])[0] * dX[i, 2]
        ex, ey = math.cos(a_ref), math.sin(a_ref)
        EX[0, i], EY[0, i] = ex, ey
        for p in range(1, P):
            al = X0[i, 2] + _quintic(t0[i] + offsets[p - 1], iT[i])[0] * dX[i, 2]
            if abs(al - a_ref) < 0.1:
                EX[p, i], EY[p, i] = rotate(ex, ey, al - a_ref)
            else:
                EX[p, i], EY[p, i] = math.cos(al), math.sin(al)
    F0 = np.empty((P, 3, n))
    ok0 = np.empty((P, n), np.bool_)
    Le = np.empty((2, 3, 3, n))         # [start/end, i, m]: dF_i per unit zetaddot_m
    gd = np.ones(n, np.bool_)
    lok = np.ones(n, np.bool_)
    for p in range(P):
        s = 0.0 if p == 0 else offsets[p - 1]
        for i in range(n):              # zero zetaddot (vectorised)
            ok, gi, f0, f1, f2 = _zeta_forces(cc, g, o, sg, X0, dX, i, t0[i], iT[i], EX[p, i], EY[p, i], zeta, zd,
                                              s, 0.0, 0.0, 0.0, rg, kg, adiff, lsum)
            F0[p, 0, i], F0[p, 1, i], F0[p, 2, i], ok0[p, i] = f0, f1, f2, ok
            gd[i] = gd[i] and gi
        if p == 0 or p == K:
            q = 0 if p == 0 else 1
            for e in range(3):
                u0, u1, u2 = 1.0 if e == 0 else 0.0, 1.0 if e == 1 else 0.0, 1.0 if e == 2 else 0.0
                for i in range(n):      # unit zetaddot e (vectorised)
                    ok, gi, f0, f1, f2 = _zeta_forces(cc, g, o, sg, X0, dX, i, t0[i], iT[i], EX[p, i], EY[p, i],
                                                      zeta, zd, s, u0, u1, u2, rg, kg, adiff, lsum)
                    gd[i] = gd[i] and gi
                    lok[i] = lok[i] and ok and ok0[p, i]
                    Le[q, 0, e, i], Le[q, 1, e, i] = f0 - F0[p, 0, i], f1 - F0[p, 1, i]
                    Le[q, 2, e, i] = f2 - F0[p, 2, i]
    klo, khi, flo, fhi, Lr = np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    for i in range(n):                  # the intervals (scalar)
        for m in range(3):
            z, v = zeta[i, m], zd[i, m]
            lo, hi = -_upper_stroke(-z, -v, dt, zmax, decel), _upper_stroke(z, v, dt, zmax, decel)
            lo, hi = _combine(lo, hi, (-vmax - v) / dt, (vmax - v) / dt)
            klo[m], khi[m] = _combine(lo, hi, -amax, amax)
            flo[m], fhi[m] = -inf, inf
        for p in range(P):
            if not (lok[i] and ok0[p, i]):
                continue                # a singular or unreachable sample constrains nothing (numpy: non-finite)
            s = 0.0 if p == 0 else offsets[p - 1]
            w = s / offsets[K - 1]
            for r in range(3):
                for jj in range(3):
                    Lr[jj] = Le[0, r, jj, i] + w * (Le[1, r, jj, i] - Le[0, r, jj, i])
                Lr[r] += am[6 + r] * s
                f_0 = F0[p, r, i] + am[6 + r] * zd[i, r]
                dhi, dlo = 0.0, 0.0
                for jj in range(3):
                    if jj != r:
                        x, y = Lr[jj] * klo[jj], Lr[jj] * khi[jj]
                        dhi += max(x, y)
                        dlo += min(x, y)
                d = Lr[r]
                clo, chi = -am[3 + r] - f_0 - dlo, am[3 + r] - f_0 - dhi
                lo, hi = (clo / d, chi / d) if d > 0.0 else (chi / d, clo / d)
                if d != 0.0 and abs(lo) < inf and abs(hi) < inf:
                    flo[r], fhi[r] = max(flo[r], lo), min(fhi[r], hi)
        meets = True
        for r in range(3):
            if not (flo[r] <= fhi[r] and flo[r] <= khi[r] and fhi[r] >= klo[r]):
                meets = False
            lo, hi = _combine(klo[r], khi[r], flo[r], fhi[r])
            a = min(max(action[i, r], -1.0), 1.0)
            pv = min(max(0.0, lo), hi)
            acc[i, r] = pv + a * (hi - pv) if a >= 0.0 else pv + a * (pv - lo)
        infeasible[i] = not (gd[i] and meets)
