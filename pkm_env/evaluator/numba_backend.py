"""The evaluator's numba backend (optional ``fast`` extra): the robot at one sample, as inlined scalar code.

The same equations as :mod:`pkm_env.evaluator.numpy_backend` (paper eqs. 3-6 and 18, SPEC sections 2 and
4) written for one sample with planar vectors as pairs of floats, trig-free: ``u(theta_i) = rho_i (e3_i +
i sigma_i sqrt(disc_i)) / (2 l2 |rho_i|^2)`` is eq. (4) and ``u(beta_i) = (rho_i - l2 u(theta_i)) / l3``
eq. (5); the rigidity from the eigenvalues of ``R R^T`` (rows ``R_i = [u(beta_i), -c_i]``, ``A_hat / l3``)
in closed form with ``cos(acos(r) / 3)`` as a polynomial fit (error < 4e-14, :func:`cos_acos_3`).
Every function is ``inline="always"``: the kernels that call them (the env step
``pkm_env.envs._numba_step``, the shield ``baselines._shield_nb``, the random-task start search) get
the arithmetic fused into their loops, with no call and no branch that would stop LLVM vectorising.

Kernels in other files that inline these functions are cached by numba under their own file's stamp
only; :func:`pkm_env.evaluator.cache.guard` (called by each such module after its definitions) clears
their cache when this file changes, so that no stale compiled copy survives an edit here.

Importing this module without numba raises ``ImportError`` naming the ``fast`` extra.
"""

from __future__ import annotations

import math

try:
    from numba import njit
except ImportError as exc:  # pragma: no cover - the extra is installed in CI
    raise ImportError("pkm_env.evaluator.numba_backend needs numba: pip install 'pkm-env[fast]'") from exc

from .constants import RobotConstants

__all__ = ["FM", "sgn", "cos_acos_3", "rotate", "quintic_nb", "sample", "sample_rigidity", "effort_ratio_peak",
           "make_unpacker", "unpack_robot"]


def make_unpacker(cls):
    """An ``inline="always"`` njit function ``v -> cls(v[0], v[1], ...)`` for a NamedTuple class of floats.

    Kernels take their constants as the float64 array ``np.array(kc)`` (numba types an array argument in
    well under a microsecond, a named tuple of 57 floats in ~12 us per call) and rebuild the named tuple
    inside with this function, generated from ``cls._fields`` (so it cannot fall out of step with them).
    """
    args = ", ".join(f"v[{i}]" for i in range(len(cls._fields)))
    ns = {cls.__name__: cls}
    exec(f"def unpack(v):\n    return {cls.__name__}({args})\n", ns)  # noqa: S102 - generated from cls._fields
    fn = ns["unpack"]
    fn.__doc__ = f"The :class:`{cls.__name__}` held by the float64 array ``v`` (``np.array(constants)``)."
    return njit(fastmath=FM, error_model="numpy", inline="always")(fn)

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
def _chain(kc, ugx, ugy, sig, uax, uay, rx, ry, d2, inv_d2, pdx, pdy, pddx, pddy, xd2, xdd2, zdm, zddm):
    """One chain: eqs. (4)-(5), its rates and accelerations and its terms of eq. (18).

    ``(ugx, ugy) = u(gamma)``, ``(uax, uay) = u(alpha + gamma)``, ``(rx, ry) = rho``, ``d2 = |rho|^2``.
    Returns ``u(theta), u(beta)`` (4 floats), ``thetadot``, ``s = sin(beta - theta)``, ``r_zeta, r_theta``,
    ``nu``, the two components of ``u(beta - alpha - gamma)`` and ``disc`` (< 0: the chain cannot close).
    """
    l2, l3, h, ke3, fl2, inv_l2, inv_l3, inv_2l2 = kc.l2, kc.l3, kc.h, kc.l2sq_minus_l3sq, kc.four_l2sq, \
        kc.inv_l2, kc.inv_l3, kc.inv_2l2
    k2, k3, k4, mzz, mtt, mbb = kc.c_zt, kc.c_zb, kc.c_tb, kc.m_zz, kc.m_tt, kc.m_bb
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
def sample(kc, px, py, ex, ey, xd0, xd1, xd2, xdd0, xdd1, xdd2, z0, z1, z2, zd0, zd1, zd2, a0, a1, a2):
    """The robot at one sample: chain angles (eqs. 4-5), rates, efforts (eq. 18 + friction), rigidity.

    ``kc``: a :class:`pkm_env.evaluator.RobotConstants`; ``(px, py)`` [m] and ``(ex, ey) = u(alpha)``,
    the pose rates ``xd*`` and accelerations ``xdd*``, zeta ``z*`` [m], zetadot ``zd*`` [m/s] and
    zetaddot ``a*`` [m/s^2]. Returns ``reach, kappa, detR, singular``, the 6 efforts (Theta order,
    friction included, not yet set to inf where ``singular``), the 3 theta rates [rad/s] and the 3
    ``|rho_i|^2`` [m^2] (valid also when not ``reach``; the rest is then junk). ``detR`` is
    ``det(A_hat) / l3^3`` (same sign as det(A_hat)); ``singular``: a type II or serial singularity
    (the tolerances of :func:`pkm_env.dynamics.inverse_dynamics`).
    """
    l2, h, mn, inn = kc.l2, kc.h, kc.mN, kc.IN
    gx0, gy0, gx1, gy1, gx2, gy2 = kc.ug0x, kc.ug0y, kc.ug1x, kc.ug1y, kc.ug2x, kc.ug2y
    o0, o1, o2, o3, o4, o5 = kc.org0x, kc.org0y, kc.org1x, kc.org1y, kc.org2x, kc.org2y
    uax0, uay0 = ex * gx0 - ey * gy0, ex * gy0 + ey * gx0
    uax1, uay1 = ex * gx1 - ey * gy1, ex * gy1 + ey * gx1
    uax2, uay2 = ex * gx2 - ey * gy2, ex * gy2 + ey * gx2
    rx0, ry0 = (px - o0) - h * uay0 - z0 * gx0, (py - o1) + h * uax0 - z0 * gy0
    rx1, ry1 = (px - o2) - h * uay1 - z1 * gx1, (py - o3) + h * uax1 - z1 * gy1
    rx2, ry2 = (px - o4) - h * uay2 - z2 * gx2, (py - o5) + h * uax2 - z2 * gy2
    d0 = rx0 * rx0 + ry0 * ry0
    d1 = rx1 * rx1 + ry1 * ry1
    d2 = rx2 * rx2 + ry2 * ry2
    d01 = d0 * d1
    inv_all = 1.0 / (d01 * d2)       # the three 1 / d2 from one division
    inv_01 = inv_all * d2
    utx0, uty0, ubx0, uby0, td0, s0, rz0, rt0, nu0, c0, a_0, q0 = _chain(
        kc, gx0, gy0, kc.sigma0, uax0, uay0, rx0, ry0, d0, inv_01 * d1, xd0, xd1, xdd0, xdd1, xd2, xdd2, zd0, a0)
    utx1, uty1, ubx1, uby1, td1, s1, rz1, rt1, nu1, c1, a_1, q1 = _chain(
        kc, gx1, gy1, kc.sigma1, uax1, uay1, rx1, ry1, d1, inv_01 * d0, xd0, xd1, xdd0, xdd1, xd2, xdd2, zd1, a1)
    utx2, uty2, ubx2, uby2, td2, s2, rz2, rt2, nu2, c2, a_2, q2 = _chain(
        kc, gx2, gy2, kc.sigma2, uax2, uay2, rx2, ry2, d2, inv_all * d01, xd0, xd1, xdd0, xdd1, xd2, xdd2, zd2, a2)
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
    if kc.friction != 0.0:          # Coulomb + viscous friction of the actuated joints
        t0 = (t0 + kc.coulomb0 * sgn(td0)) + kc.viscous0 * td0
        t1 = (t1 + kc.coulomb1 * sgn(td1)) + kc.viscous1 * td1
        t2 = (t2 + kc.coulomb2 * sgn(td2)) + kc.viscous2 * td2
        f0 = (f0 + kc.coulomb3 * sgn(zd0)) + kc.viscous3 * zd0
        f1 = (f1 + kc.coulomb4 * sgn(zd1)) + kc.viscous4 * zd1
        f2 = (f2 + kc.coulomb5 * sgn(zd2)) + kc.viscous5 * zd2
    return reach, kappa, det_r, singular, t0, t1, t2, f0, f1, f2, td0, td1, td2, d0, d1, d2




@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def quintic_nb(tau):
    """The quintic rest-to-rest law ``s(tau)`` and its two derivatives in tau (tau in [0, 1]: the caller clips)."""
    tau2, omt = tau * tau, 1.0 - tau
    return (tau2 * tau * (10.0 - 15.0 * tau + 6.0 * tau2), 30.0 * tau2 * (omt * omt),
            60.0 * tau * omt * (1.0 - 2.0 * tau))


@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def sample_rigidity(kc, px, py, alpha, z0, z1, z2):
    """``reach, kappa_inv, det(A_hat) / l3^3`` at the pose ``(px, py, alpha)`` [m, m, rad] with zeta ``z*`` [m].

    For the start search of random tasks (at rest); kappa and det are junk where not ``reach``.
    """
    reach, kap, det, _s, _e0, _e1, _e2, _e3, _e4, _e5, _t0, _t1, _t2, _q0, _q1, _q2 = sample(
        kc, px, py, math.cos(alpha), math.sin(alpha), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, z0, z1, z2,
        0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    return reach, kap, det


@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def effort_ratio_peak(kc, e0, e1, e2, e3, e4, e5):
    """``max_k |effort_k| / limit_k`` of the 6 efforts (Theta order)."""
    return max(max(max(abs(e0) * kc.inv_effort0, abs(e1) * kc.inv_effort1),
                   max(abs(e2) * kc.inv_effort2, abs(e3) * kc.inv_effort3)),
               max(abs(e4) * kc.inv_effort4, abs(e5) * kc.inv_effort5))


#: ``unpack_robot(np.array(kc))`` is the :class:`RobotConstants` ``kc`` inside a kernel
unpack_robot = make_unpacker(RobotConstants)
