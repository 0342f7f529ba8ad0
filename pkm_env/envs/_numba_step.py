"""The control step of :class:`pkm_env.envs._core.Core` compiled with numba (optional ``fast`` extra).

The numpy code of ``_core.Core._step_numpy`` and ``_kernel.evaluate`` (same equations, same order of
the sums; a few divisions replaced by multiplications with a reciprocal), fused into one loop over envs
and sub-samples so that a step costs a few
microseconds instead of a few hundred numpy calls. Differences at the round-off level only: the
rigidity's ``cos(acos(r) / 3)`` is a polynomial fit (error < 4e-14, :func:`_cos_acos_3`), and
``u(alpha)`` at the sub-samples after the first of a step is rotated from the first by a Taylor series
(:func:`_rotate`), so a sub-sample needs no trigonometric call. ``tests/pkm_env/test_env_api.py`` checks that both
backends give the same observations, rewards and infos. Import fails cleanly without numba; the core
then uses numpy.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["step_nb", "observation_nb"]

# indices into the constants vector built by _core.Core
L2, L3, H, KE3, FOURL2SQ, K2, K3, K4, MZZ, MTT, MBB, MN, IN, ZMAX, VMAX, DT, RIGTHR, ADIFF, LSUM, FRIC = range(20)
W0 = 20          # 8 reward weights from here
CAP, INV_L2, INV_L3, INV_2L2 = 28, 29, 30, 31
#: fast-math flags that keep NaN and inf semantics (the step tests x != x and uses inf); reassociation
#: changes round-off only (tested against the numpy backend)
_FM = {"contract", "arcp", "afn", "nsz", "reassoc"}
#: monomial coefficients (in x = 2 sqrt((1 + r) / 2) - 1) of a Chebyshev fit of cos(acos(r) / 3) (_cos_acos_3)
_ACOS3 = (0.7660444431189825, 0.2474090663233218, -0.015509188437109559, 0.0024663527977167054,
          -0.000504124678161971, 0.00011642563873324437, -2.892003889456742e-05, 7.5402059963014925e-06,
          -2.0354733923422787e-06, 5.662404368289156e-07, -1.603673045748445e-07, 4.3216951611653274e-08,
          -1.241651363077075e-08, 5.576810680749744e-09, -1.707601524656726e-09)


@njit(cache=True, fastmath=_FM, error_model="numpy", inline="always")
def _chain(c, ugm, sigm, uag, rho, d2, inv_d2, pd, pdd, Xd2, Xdd2, zdm, zddm):
    """One chain: eqs. (4)-(5), its rates and accelerations, and its terms of eq. (18) (as ``_kernel``)."""
    l2, l3, h = c[L2], c[L3], c[H]
    inv_l2, inv_l3 = c[INV_L2], c[INV_L3]       # precomputed: no division per sample
    e3 = d2 + c[KE3]
    disc = c[FOURL2SQ] * d2 - e3 * e3
    u_t = rho * (e3 + sigm * math.sqrt(disc)) * (inv_d2 * c[INV_2L2])
    u_b = (rho - l2 * u_t) * inv_l3
    cut, cub = u_t.conjugate(), u_b.conjugate()
    tb = u_t * cub
    s = -tb.imag
    inv_s = 1.0 / s
    inv_l2s, inv_l3s = inv_s * inv_l2, inv_s * inv_l3
    w = pd - (h * Xd2) * uag - zdm * ugm
    thd = (cub * w).real * inv_l2s
    bed = -(cut * w).real * inv_l3s
    td2, bd2 = thd * thd, bed * bed
    w2 = pdd - (h * complex(Xdd2, Xd2 * Xd2)) * uag - zddm * ugm + (l2 * td2) * u_t + (l3 * bd2) * u_b
    tdd = (cub * w2).real * inv_l2s
    bdd = -(cut * w2).real * inv_l3s
    gt, gb = ugm * cut, ugm * cub
    m_zt, m_zb, m_tb = c[K2] * gt.imag, c[K3] * gb.imag, c[K4] * tb.real
    rz = c[MZZ] * zddm + m_zt * tdd + m_zb * bdd - c[K2] * td2 * gt.real - c[K3] * bd2 * gb.real
    rt = m_zt * zddm + c[MTT] * tdd + m_tb * bdd - c[K4] * bd2 * s
    r_b = m_zb * zddm + m_tb * tdd + c[MBB] * bdd + c[K4] * td2 * s
    nu = -r_b * inv_l3
    ab = u_b * uag.conjugate()
    return u_t, u_b, thd, s, rz, rt, nu, ab.real, ab.imag


@njit(cache=True, fastmath=_FM, error_model="numpy", inline="always")
def _cof(h, ua, ca, ub_, cb):
    """Cofactor ``a x b`` of two columns ``(u(beta), -h c)`` of ``A^T / l3``: (xy complex, z)."""
    return 1j * ((-h * ca) * ub_ - (-h * cb) * ua), (ua.conjugate() * ub_).imag


@njit(cache=True, fastmath=_FM, error_model="numpy", inline="always")
def _cos_acos_3(r):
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


@njit(cache=True, fastmath=_FM, error_model="numpy", inline="always")
def _sgn(x):
    """``np.sign`` of a float (NaN stays NaN), inlined."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else (0.0 if x == 0.0 else x))


@njit(cache=True, fastmath=_FM, error_model="numpy", inline="always")
def _rotate(ea_ref, a_ref, a):
    """``u(a)`` given ``ea_ref = u(a_ref)``, without cos and sin for small steps.

    ``ea_ref * u(a - a_ref)`` with u of the angle step within a control step (below 0.1 rad) from its
    Taylor series (truncation < 1e-20); cos and sin otherwise.
    """
    d = a - a_ref
    if abs(d) < 0.1:
        d2 = d * d
        cd = 1.0 + d2 * (-1.0 / 2.0 + d2 * (1.0 / 24.0 + d2 * (-1.0 / 720.0 + d2 * (1.0 / 40320.0 + d2 * (
            -1.0 / 3628800.0 + d2 * (1.0 / 479001600.0))))))
        sd = d * (1.0 + d2 * (-1.0 / 6.0 + d2 * (1.0 / 120.0 + d2 * (-1.0 / 5040.0 + d2 * (1.0 / 362880.0 + d2 * (
            -1.0 / 39916800.0))))))
        return ea_ref * complex(cd, sd)
    return complex(math.cos(a), math.sin(a))


@njit(cache=True, fastmath=_FM, error_model="numpy", inline="always")
def _sample(c, ug, origin, sig, X, ea, Xd, Xdd, z, zd, zdd, eff, td, d2o):
    """One sample (``ea = u(X[2])``): fills eff (6), td (3), d2o (3); returns (reach, kappa, detR, singular).

    The efforts are without friction; the caller adds it, then sets them to inf if ``singular``.
    """
    l2, h = c[L2], c[H]
    p = complex(X[0], X[1])
    uag0, uag1, uag2 = ea * ug[0], ea * ug[1], ea * ug[2]
    ih = 1j * h
    rho0 = (p - origin[0]) + ih * uag0 - z[0] * ug[0]
    rho1 = (p - origin[1]) + ih * uag1 - z[1] * ug[1]
    rho2 = (p - origin[2]) + ih * uag2 - z[2] * ug[2]
    d0_ = rho0.real * rho0.real + rho0.imag * rho0.imag
    d1_ = rho1.real * rho1.real + rho1.imag * rho1.imag
    d2s = rho2.real * rho2.real + rho2.imag * rho2.imag
    d2o[0], d2o[1], d2o[2] = d0_, d1_, d2s
    reach = True
    for m in range(3):
        e3 = d2o[m] + c[KE3]
        if c[FOURL2SQ] * d2o[m] - e3 * e3 < 0.0:
            reach = False
    if not reach:
        for j in range(6):
            eff[j] = np.nan
        for m in range(3):
            td[m] = np.nan
        return False, np.nan, np.nan, False
    d01 = d0_ * d1_
    inv_all = 1.0 / (d01 * d2s)       # the three 1 / d2 from one division
    i2 = inv_all * d01
    inv_01 = inv_all * d2s
    i0, i1 = inv_01 * d1_, inv_01 * d0_
    pd = complex(Xd[0], Xd[1])
    pdd = complex(Xdd[0], Xdd[1])
    ut0, ub0, td0, s0, rz0, rt0, nu0, c0, a0 = _chain(c, ug[0], sig[0], uag0, rho0, d0_, i0, pd, pdd, Xd[2], Xdd[2],
                                                      zd[0], zdd[0])
    ut1, ub1, td1, s1, rz1, rt1, nu1, c1, a1 = _chain(c, ug[1], sig[1], uag1, rho1, d1_, i1, pd, pdd, Xd[2], Xdd[2],
                                                      zd[1], zdd[1])
    ut2, ub2, td2, s2, rz2, rt2, nu2, c2, a2 = _chain(c, ug[2], sig[2], uag2, rho2, d2s, i2, pd, pdd, Xd[2], Xdd[2],
                                                      zd[2], zdd[2])
    td[0], td[1], td[2] = td0, td1, td2
    rhs_xy = -c[MN] * pdd + 1j * ((ub0 * nu0 + ub1 * nu1) + ub2 * nu2)
    rhs_a = -c[IN] * Xdd[2] + h * ((a0 * nu0 + a1 * nu1) + a2 * nu2)
    cx0, cz0 = _cof(h, ub1, c1, ub2, c2)
    cx1, cz1 = _cof(h, ub2, c2, ub0, c0)
    cx2, cz2 = _cof(h, ub0, c0, ub1, c1)
    det = (ub0.conjugate() * cx0).real + (-h * c0) * cz0
    inv_det = 1.0 / det
    rc = rhs_xy.conjugate()
    mu0 = -((rc * cx0).real + rhs_a * cz0) * inv_det
    mu1 = -((rc * cx1).real + rhs_a * cz1) * inv_det
    mu2 = -((rc * cx2).real + rhs_a * cz2) * inv_det
    lam0, lam1, lam2 = (mu0 + 1j * nu0) * ub0, (mu1 + 1j * nu1) * ub1, (mu2 + 1j * nu2) * ub2
    f0 = rz0 + (lam0.conjugate() * ug[0]).real
    f1 = rz1 + (lam1.conjugate() * ug[1]).real
    f2 = rz2 + (lam2.conjugate() * ug[2]).real
    t0 = rt0 - l2 * (lam0.conjugate() * ut0).imag
    t1 = rt1 - l2 * (lam1.conjugate() * ut1).imag
    t2 = rt2 - l2 * (lam2.conjugate() * ut2).imag
    eff[0], eff[1], eff[2], eff[3], eff[4], eff[5] = t0, t1, t2, f0, f1, f2
    # rigidity: eigenvalues of S = R R^T with rows [u(beta_i), -c_i]
    g0, g1, g2 = 1.0 + c0 * c0, 1.0 + c1 * c1, 1.0 + c2 * c2
    o0 = (ub0.conjugate() * ub1).real + c0 * c1
    o1 = (ub1.conjugate() * ub2).real + c1 * c2
    o2 = (ub2.conjugate() * ub0).real + c2 * c0
    detR = det / h
    q = (g0 + g1 + g2) / 3.0
    b0, b1, b2 = g0 - q, g1 - q, g2 - q
    p2 = (b0 * b0 + b1 * b1 + b2 * b2) + 2.0 * (o0 * o0 + o1 * o1 + o2 * o2)
    pp = math.sqrt(max(p2 / 6.0, 1e-300))
    ipp = 1.0 / pp
    b0, b1, b2, o0, o1, o2 = b0 * ipp, b1 * ipp, b2 * ipp, o0 * ipp, o1 * ipp, o2 * ipp
    r = 0.5 * (b0 * (b1 * b2 - o1 * o1) - o0 * (o0 * b2 - o1 * o2) + o2 * (o0 * o1 - b1 * o2))
    e_max = q + 2.0 * pp * _cos_acos_3(min(max(r, -1.0), 1.0))
    s_rest = 3.0 * q - e_max
    inv_emax = 1.0 / e_max
    prod = detR * detR * inv_emax
    e_mid = 0.5 * (s_rest + math.sqrt(max(s_rest * s_rest - 4.0 * prod, 0.0)))
    kappa = math.sqrt(max(prod, 0.0) * inv_emax / max(e_mid, 1e-300))     # sqrt(e_min / e_max)
    # |detR| < 1e-9 sqrt(g0 g1 g2), squared (no square root)
    singular = detR * detR < 1e-18 * (g0 * g1 * g2) or abs(s0) < 1e-9 or abs(s1) < 1e-9 or abs(s2) < 1e-9
    return True, kappa, detR, singular


@njit(cache=True, fastmath=_FM, error_model="numpy")
def step_nb(c, ug, origin, sig, coul, visc, inv_lim, inv_tlim, offsets, action,
            zeta, zd, step_idx, X0, dX, T, kappa_s, det_s, margin, ratio_s, L0, clipped_total,
            s_peak, s_kmin, s_ksum, s_count, s_stroke, s_speed, s_cross, s_reach,
            record, zh, vh, O):
    """Advance all envs; writes the state in place and the step's outputs in ``O`` (n, 26)."""
    n, K = action.shape[0], offsets.shape[0]
    eff, td, d2o = np.empty(6), np.empty(3), np.empty(3)
    X, Xd, Xdd = np.empty(3), np.empty(3), np.empty(3)
    z, zdv, acc, v0, v1 = np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    ract = np.empty(6)
    dt, vmax, zmax, cap = c[DT], c[VMAX], c[ZMAX], c[CAP]
    fric = c[FRIC] != 0.0
    for i in range(n):
        clipped = 0
        for m in range(3):
            a = action[i, m]
            ac = min(max(a, -1.0), 1.0)
            if ac != a:
                clipped += 1
            v0[m] = zd[i, m]
            v1[m] = ac * vmax
            acc[m] = (v1[m] - v0[m]) / dt
        clipped_total[i] += clipped
        first = step_idx[i] == 0
        for j in range(6):
            ract[j] = 0.0
        if first:   # the t = 0 sample with this step's zetaddot (efforts at rest are linear in it)
            for j in range(6):
                ract[j] = abs(L0[i, j, 0] * acc[0] + L0[i, j, 1] * acc[1] + L0[i, j, 2] * acc[2]) * inv_lim[j]
        r0max = 0.0
        for j in range(6):
            r0max = max(r0max, ract[j])
        t0 = step_idx[i] * dt
        Ti = T[i]
        iT = 1.0 / Ti
        iT2 = iT * iT
        kmin_step = np.inf
        crossing = False
        stroke_exit = False
        unreachable = False
        zmax_use = 0.0
        speed_use = 0.0
        prev = np.sign(det_s[i])
        last_kappa, last_det = 0.0, 0.0
        vpeak = r0max
        for k in range(K):
            s = offsets[k]
            t = t0 + s
            for m in range(3):
                z[m] = zeta[i, m] + v0[m] * s + acc[m] * (s * s * 0.5)
                zdv[m] = v0[m] + acc[m] * s
            tau = min(max(t * iT, 0.0), 1.0)
            tau2, omt = tau * tau, 1.0 - tau
            sq = tau2 * tau * (10.0 - 15.0 * tau + 6.0 * tau2)
            ds = 30.0 * tau2 * (omt * omt)
            dds = 60.0 * tau * omt * (1.0 - 2.0 * tau)
            for m in range(3):
                X[m] = X0[i, m] + sq * dX[i, m]
                Xd[m] = (ds * iT) * dX[i, m]
                Xdd[m] = (dds * iT2) * dX[i, m]
            if k == 0:
                a_ref = X[2]
                ea_ref = complex(math.cos(a_ref), math.sin(a_ref))
                ea = ea_ref
            else:
                ea = _rotate(ea_ref, a_ref, X[2])
            reach, kap, det, singular = _sample(c, ug, origin, sig, X, ea, Xd, Xdd, z, zdv, acc, eff, td, d2o)
            # friction, then the singular samples' inf efforts, as _kernel.evaluate (done here rather than
            # in _sample: the same arithmetic, but the compiled loop is much faster this way)
            if fric and reach:
                for m in range(3):
                    eff[m] = (eff[m] + coul[m] * _sgn(td[m])) + visc[m] * td[m]
                    eff[3 + m] = (eff[3 + m] + coul[3 + m] * _sgn(zdv[m])) + visc[3 + m] * zdv[m]
            if singular:
                for j in range(6):
                    eff[j] = np.inf
            valid = t <= Ti + 1e-9
            smax = 0.0
            for j in range(6):
                r = abs(eff[j]) * inv_lim[j] if reach else np.inf
                ract[j] = max(ract[j], r)
                smax = max(smax, r)
            if not reach:
                unreachable = True
                kap = 0.0
            kmin_step = min(kmin_step, kap)
            sg = _sgn(det)
            cr = sg == 0.0 or sg * prev < 0.0
            crossing = crossing or cr
            prev = sg
            sp_ok = True
            for m in range(3):
                az = abs(z[m])
                if az > zmax:
                    stroke_exit = True
                    if valid and az > zmax * (1 + 1e-9):
                        s_stroke[i] = False
                zmax_use = max(zmax_use, az / zmax)
                speed_use = max(speed_use, abs(zdv[m]) / vmax)
                tr = abs(td[m]) * inv_tlim[m]
                speed_use = max(speed_use, tr if tr == tr else 1.0)
                if not (tr <= 1 + 1e-9) or not (abs(zdv[m]) <= vmax * (1 + 1e-9)):
                    sp_ok = False
            if valid:
                vpeak = max(vpeak, smax)
                s_kmin[i] = min(s_kmin[i], kap)
                s_ksum[i] += kap
                s_count[i] += 1
                if not sp_ok:
                    s_speed[i] = False
                if cr:
                    s_cross[i] = True
                if not reach:
                    s_reach[i] = False
            last_kappa, last_det = kap, det
        s_peak[i] = max(s_peak[i], vpeak)
        # new state
        det_s[i] = last_det
        for m in range(3):
            zeta[i, m] = z[m]
            zd[i, m] = v1[m]
            dd = math.sqrt(d2o[m])
            margin[i, m] = min(dd - c[ADIFF], c[LSUM] - dd)
        kappa_s[i] = last_kappa
        peak = 0.0
        for j in range(6):
            ratio_s[i, j] = min(ract[j], cap)
            peak = max(peak, ract[j])
        peak = min(peak, cap)
        step_idx[i] += 1
        if record:
            jj = min(step_idx[i], zh.shape[1] - 1)
            for m in range(3):
                zh[i, jj, m] = z[m]
                vh[i, jj, m] = v1[m]
        terminated = stroke_exit or unreachable
        truncated = (not terminated) and step_idx[i] * dt >= Ti - 1e-9
        kmin = 0.0 if crossing else kmin_step
        low = max(0.0, 1.0 - kmin / c[RIGTHR])
        excess = max(0.0, peak - 1.0)
        dv2 = 0.0
        for m in range(3):
            dvm = (v1[m] - v0[m]) / vmax
            dv2 += dvm * dvm
        terms0 = c[W0] * kmin
        terms1 = -c[W0 + 1] * low
        terms2 = -c[W0 + 2] * excess
        terms3 = -c[W0 + 3] * peak * peak
        terms4 = -c[W0 + 4] * min(max((zmax_use - 0.9) / 0.1, 0.0), 2.0)
        terms5 = -c[W0 + 5] * min(max((speed_use - 0.9) / 0.1, 0.0), 2.0)
        terms6 = -c[W0 + 6] * (dv2 / 3.0)
        terms7 = -c[W0 + 7] * (1.0 if terminated else 0.0)
        O[i, 0] = terms0 + terms1 + terms2 + terms3 + terms4 + terms5 + terms6 + terms7
        O[i, 1], O[i, 2], O[i, 3], O[i, 4] = terminated, truncated, stroke_exit, unreachable
        O[i, 5], O[i, 6], O[i, 7], O[i, 8] = terms0, terms1, terms2, terms3
        O[i, 9], O[i, 10], O[i, 11], O[i, 12] = terms4, terms5, terms6, terms7
        O[i, 13], O[i, 14], O[i, 15] = excess + low, excess, low
        O[i, 16], O[i, 17], O[i, 18] = peak, kmin, crossing
        O[i, 19], O[i, 20], O[i, 21] = clipped, clipped_total[i], step_idx[i] * dt


@njit(cache=True, fastmath=_FM, error_model="numpy")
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
