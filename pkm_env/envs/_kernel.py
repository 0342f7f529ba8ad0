"""The environment's hot path: path, inverse dynamics and rigidity along a task, trig-free and batched.

The env evaluates the robot at ten 1 ms sub-samples per control step, for every env of a batch. The
model functions of :mod:`pkm_env.kinematics` and :mod:`pkm_env.dynamics` validate their input and work
with angles; here the same equations (paper eqs. 3-6 and 18, SPEC sections 2 and 4) are written with
planar vectors as complex numbers (``u(phi) = exp(i phi)``), so that the chain angles never go through
``atan2``/``sin``/``cos``: ``u(theta_i) = rho_i (e3_i + i sigma_i sqrt(disc_i)) / (2 l2 |rho_i|^2)`` is
eq. (4) and ``u(beta_i) = (rho_i - l2 u(theta_i)) / l3`` eq. (5). Nothing here is validated: the env
validates its own input once. Tested against :meth:`Robot.inverse_dynamics` and :meth:`Robot.rigidity`
(``tests/pkm_env/test_env_api.py``).

Shapes: every function broadcasts over leading batch axes ``(...)``; chain quantities have a trailing
axis of 3.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..params import RobotParams

__all__ = ["KernelConstants", "Evaluation", "quintic_path", "evaluate"]

_ROLL1 = [1, 2, 0]
_ROLL2 = [2, 0, 1]


class KernelConstants:
    """Numbers of one :class:`RobotParams` arranged for :func:`evaluate` (built once per env)."""

    def __init__(self, params: RobotParams):
        p = params
        self.params = p
        self.l2, self.l3, self.h = p.l2, p.l3, p.h
        self.ug = np.exp(1j * p.gamma_array)                          # (3,) u(gamma_i)
        self.ugc = np.conj(self.ug)
        self.origin = p.guide_origins @ np.array([1.0, 1j])           # (3,) a u(gamma_i + pi/2)
        self.sigma_i = 1j * p.sigma_array                             # (3,)
        self.k_e3 = p.l2**2 - p.l3**2
        self.four_l2sq = 4.0 * p.l2**2
        self.inv_2l2 = 1.0 / (2.0 * p.l2)
        self.k2 = p.m2 * p.s2 + p.m3 * p.l2
        self.k3 = p.m3 * p.s3
        self.k4 = p.m3 * p.l2 * p.s3
        self.m_zz = p.m1 + p.m2 + p.m3 + p.drive_mass_zeta
        self.m_tt = p.m2 * p.s2**2 + p.I2 + p.m3 * p.l2**2 + p.drive_inertia_theta
        self.m_bb = p.m3 * p.s3**2 + p.I3
        self.mN, self.IN = p.mN, p.IN
        self.zeta_max = p.zeta_max
        self.coulomb = np.asarray(p.friction_coulomb)
        self.viscous = np.asarray(p.friction_viscous)
        self.friction = bool(np.any(self.coulomb) or np.any(self.viscous))
        self.inv_effort_limits = 1.0 / p.effort_limit_array           # (6,)
        self.inv_theta_speed_limits = 1.0 / p.speed_limit_array[:3]  # (3,)


def quintic_path(X_start, dX, duration, t):
    """The task path of :class:`pkm_env.tasks.Task` (quintic rest-to-rest, SPEC 5), batched over tasks.

    X_start, dX : (..., 3) [m, m, rad]; duration : (...) [s]; t : (..., K) [s] (clipped to [0, duration]).
    Returns ``X, Xdot, Xddot`` (..., K, 3); the same arithmetic as :meth:`Task.pose`.
    """
    T = duration[..., None]
    tau = np.clip(t / T, 0.0, 1.0)
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    ds = 30.0 * tau**2 * (1.0 - tau) ** 2
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    d = dX[..., None, :]
    return (X_start[..., None, :] + s[..., None] * d, (ds / T)[..., None] * d, (dds / T**2)[..., None] * d)


class Evaluation(NamedTuple):
    """Result of :func:`evaluate` at a batch of samples (shape ``(...)``)."""

    efforts: np.ndarray       #: (..., 6) Theta order [N m x3, N x3]; inf at a singularity, NaN if unreachable
    reachable: np.ndarray     #: (...) bool: every chain closes (the stroke is checked by the caller)
    kappa: np.ndarray         #: (...) kappa_inv in [0, 1] (NaN if unreachable)
    det: np.ndarray           #: (...) det of A_hat / l3^3 (same sign as det A_hat) [m^2]
    theta_dot: np.ndarray     #: (..., 3) [rad/s]
    d2: np.ndarray            #: (..., 3) [m^2] |C_i - A_i|^2
    u_theta: np.ndarray       #: (..., 3) complex u(theta_i)
    u_beta: np.ndarray        #: (..., 3) complex u(beta_i)


def evaluate(k: KernelConstants, X, Xd, Xdd, zeta, zd, zdd) -> Evaluation:
    """Inverse dynamics (eq. 18, no wrench), rigidity and det(A_hat) at a batch of samples.

    X, Xd, Xdd : (..., 3) [m, m, rad] and derivatives; zeta, zd, zdd : (..., 3) [m] and derivatives.
    """
    ug, l2, l3, h = k.ug, k.l2, k.l3, k.h
    with np.errstate(all="ignore"):
        ea = np.cos(X[..., 2]) + 1j * np.sin(X[..., 2])                    # (...) u(alpha)
        uag = ea[..., None] * ug                                           # (..., 3) u(alpha + gamma_i)
        p = X[..., 0] + 1j * X[..., 1]
        rho = (p[..., None] - k.origin) + (1j * h) * uag - zeta * ug       # C_i - A_i
        d2 = rho.real**2 + rho.imag**2
        e3 = d2 + k.k_e3
        disc = k.four_l2sq * d2 - e3 * e3
        reachable = (disc >= 0.0).all(-1)
        ut = rho * (e3 + k.sigma_i * np.sqrt(disc)) / (d2 * (2.0 * l2))   # eq. (4)
        ub = (rho - l2 * ut) / l3                                          # eq. (5)
        cut, cub = np.conj(ut), np.conj(ub)
        tb = ut * cub                                                      # u(theta - beta)
        s = -tb.imag                                                       # sin(beta - theta)
        inv_l2s, inv_l3s = 1.0 / (l2 * s), 1.0 / (l3 * s)
        # velocities: l2 thd i u(theta) + l3 bd i u(beta) = Cdot - zd u(gamma)
        w = (Xd[..., 0] + 1j * Xd[..., 1])[..., None] - (h * Xd[..., 2])[..., None] * uag - zd * ug
        td = (cub * w).real * inv_l2s
        bd = -(cut * w).real * inv_l3s
        td2, bd2 = td * td, bd * bd
        w2 = ((Xdd[..., 0] + 1j * Xdd[..., 1])[..., None] - (h * (Xdd[..., 2] + 1j * Xd[..., 2] ** 2))[..., None] * uag
              - zdd * ug + (l2 * td2) * ut + (l3 * bd2) * ub)
        tdd = (cub * w2).real * inv_l2s
        bdd = -(cut * w2).real * inv_l3s
        # chain mass matrix (eq. 10) and velocity terms (eq. 17)
        gt, gb = ug * cut, ug * cub                                        # u(gamma - theta), u(gamma - beta)
        m_zt, m_zb, m_tb = k.k2 * gt.imag, k.k3 * gb.imag, k.k4 * tb.real
        r_z = k.m_zz * zdd + m_zt * tdd + m_zb * bdd - k.k2 * td2 * gt.real - k.k3 * bd2 * gb.real
        r_t = m_zt * zdd + k.m_tt * tdd + m_tb * bdd - k.k4 * bd2 * s
        r_b = m_zb * zdd + m_tb * tdd + k.m_bb * bdd + k.k4 * td2 * s
        nu = -r_b / l3                                                     # closure force normal to link 3
        ab = ub * np.conj(uag)                                             # u(beta - alpha - gamma)
        c = ab.real
        rhs_xy = -k.mN * (Xdd[..., 0] + 1j * Xdd[..., 1]) + 1j * (ub * nu).sum(-1)
        rhs_a = -k.IN * Xdd[..., 2] + h * (ab.imag * nu).sum(-1)
        # A^T mu = -l3 rhs with A_i = l3 [u(beta_i), -h c_i]: Cramer's rule with rolled columns
        wc = -h * c
        ub1, ub2, w1, w2c = ub[..., _ROLL1], ub[..., _ROLL2], wc[..., _ROLL1], wc[..., _ROLL2]
        cof_xy = 1j * (w1 * ub2 - w2c * ub1)
        cof_z = (np.conj(ub1) * ub2).imag
        det = (cub[..., 0] * cof_xy[..., 0]).real + wc[..., 0] * cof_z[..., 0]
        mu = -((np.conj(rhs_xy)[..., None] * cof_xy).real + rhs_a[..., None] * cof_z) / det[..., None]
        lam = (mu + 1j * nu) * ub
        F = r_z + (np.conj(lam) * ug).real
        tau = r_t - l2 * (np.conj(lam) * ut).imag
        efforts = np.concatenate([tau, F], axis=-1)
        if k.friction:
            efforts = efforts + k.coulomb * np.sign(np.concatenate([td, zd], -1)) \
                + k.viscous * np.concatenate([td, zd], -1)
        # rigidity: eigenvalues of S = R R^T, rows R_i = [u(beta_i), -c_i] (A_hat / l3)
        c1 = c[..., _ROLL1]
        off = (cub * ub1).real + c * c1                                    # S01, S12, S20
        dg = 1.0 + c * c
        detR = det / h
        kappa = _kappa(dg, off, detR)
        # singular samples (as dynamics.inverse_dynamics): inf efforts
        norms = np.sqrt(dg[..., 0] * dg[..., 1] * dg[..., 2])
        singular = (np.abs(detR) < 1e-9 * norms) | (np.abs(s) < 1e-9).any(-1)
        efforts = np.where(singular[..., None], np.inf, efforts)
    return Evaluation(efforts, reachable, kappa, detR, td, d2, ut, ub)


def _kappa(dg, off, detR):
    """sigma_min / sigma_max from the eigenvalues of a symmetric 3x3 (closed form, SPEC 2)."""
    q = dg.sum(-1) / 3.0
    b = dg - q[..., None]
    p2 = (b * b).sum(-1) + 2.0 * (off * off).sum(-1)
    pp = np.sqrt(np.maximum(p2 / 6.0, 1e-300))
    b = b / pp[..., None]
    o = off / pp[..., None]                                                # o01, o12, o20
    r = 0.5 * (b[..., 0] * (b[..., 1] * b[..., 2] - o[..., 1] ** 2) - o[..., 0] * (o[..., 0] * b[..., 2] - o[..., 1]
               * o[..., 2]) + o[..., 2] * (o[..., 0] * o[..., 1] - b[..., 1] * o[..., 2]))
    e_max = q + 2.0 * pp * np.cos(np.arccos(np.clip(r, -1.0, 1.0)) / 3.0)
    s_rest = 3.0 * q - e_max                                               # e_mid + e_min
    prod = detR * detR / e_max                                             # e_mid * e_min
    e_mid = 0.5 * (s_rest + np.sqrt(np.maximum(s_rest * s_rest - 4.0 * prod, 0.0)))
    e_min = prod / np.maximum(e_mid, 1e-300)
    return np.sqrt(np.maximum(e_min, 0.0) / e_max)
