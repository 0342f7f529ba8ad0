"""Dynamics of the 3PRRR (paper section 3.2, SPEC section 4): pure, broadcasting functions.

Full coordinates ``q = [zeta1, theta1, beta1, zeta2, theta2, beta2, zeta3, theta3, beta3, x, y, alpha]``
(..., 12). Bodies of chain i (paper eq. 8): the carriage at A_i (mass ``m1``, translating), link A_iB_i
(``m2``, ``I2``, CoM at ``s2`` from A_i), link B_iC_i (``m3``, ``I3``, CoM at ``s3`` from B_i); then the
end-effector (``mN``, ``IN``). The reflected drive inertias ``drive_mass_zeta`` and ``drive_inertia_theta``
are added on the diagonal of the actuated coordinates (the rotors turn with them, SPEC section 4).

Equations of motion (eqs. 15-16): ``M qddot + b + G^T lambda = tau_gen``, ``g(q) = 0``, with
``tau_gen`` holding the actuator efforts on the actuated rows, zero on the passive ``beta_i`` and the
external wrench ``[Fx, Fy, Mz]`` on ``x, y, alpha``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ._validation import as_batch, broadcast_batch
from .kinematics import chain_motion
from .params import RobotParams

__all__ = [
    "ZETA_IDX", "THETA_IDX", "BETA_IDX", "X_IDX", "ACTUATED_IDX", "PASSIVE_IDX",
    "DynamicsTerms", "mass_matrix", "constraints", "constraint_jacobian", "bias", "dynamics_terms",
    "kinetic_energy", "friction_efforts", "inverse_dynamics_q", "inverse_dynamics",
]

ZETA_IDX = np.array([0, 3, 6])
THETA_IDX = np.array([1, 4, 7])
BETA_IDX = np.array([2, 5, 8])
X_IDX = np.array([9, 10, 11])
#: rows of q in Theta order [theta1, theta2, theta3, zeta1, zeta2, zeta3]
ACTUATED_IDX = np.concatenate([THETA_IDX, ZETA_IDX])
#: the paper's k^c = 3, 6, 9, 10, 11, 12 (0-based)
PASSIVE_IDX = np.concatenate([BETA_IDX, X_IDX])


class DynamicsTerms(NamedTuple):
    """Terms of eqs. (15-17) at one state: ``M`` (..., 12, 12), ``g`` (..., 6), ``G`` (..., 6, 12), ``b`` (..., 12)."""

    M: np.ndarray
    g: np.ndarray
    G: np.ndarray
    b: np.ndarray


def _chain_blocks(params: RobotParams, theta, beta):
    """Entries of the chain mass matrix M_i (eq. 10): returns (m_zz, m_zt, m_zb, m_tt, m_tb, m_bb), each (..., 3)."""
    k = params.mass_constants
    g = params.gamma_array
    m_zz = np.full(theta.shape, k["m_zz"])
    m_zt = k["c_zt"] * np.sin(g - theta)
    m_zb = k["c_zb"] * np.sin(g - beta)
    m_tt = np.full(theta.shape, k["m_tt"])
    m_tb = k["c_tb"] * np.cos(theta - beta)
    m_bb = np.full(theta.shape, k["m_bb"])
    return m_zz, m_zt, m_zb, m_tt, m_tb, m_bb


def mass_matrix(params: RobotParams, q) -> np.ndarray:
    """Mass matrix M(q) of eq. (13), block diagonal (M_1, M_2, M_3, M_N): (..., 12, 12) [kg, kg m, kg m^2]."""
    q = as_batch("q", q, (12,))
    theta, beta = q[..., THETA_IDX], q[..., BETA_IDX]
    m_zz, m_zt, m_zb, m_tt, m_tb, m_bb = _chain_blocks(params, theta, beta)
    M = np.zeros(q.shape[:-1] + (12, 12))
    for i in range(3):
        z, t, b = 3 * i, 3 * i + 1, 3 * i + 2
        M[..., z, z] = m_zz[..., i]
        M[..., t, t] = m_tt[..., i]
        M[..., b, b] = m_bb[..., i]
        M[..., z, t] = M[..., t, z] = m_zt[..., i]
        M[..., z, b] = M[..., b, z] = m_zb[..., i]
        M[..., t, b] = M[..., b, t] = m_tb[..., i]
    M[..., 9, 9] = M[..., 10, 10] = params.mN
    M[..., 11, 11] = params.IN
    return M


def constraints(params: RobotParams, q) -> np.ndarray:
    """Loop closures of eq. (14): ``g_i = A_i + l2 u(theta_i) + l3 u(beta_i) - C_i``, (..., 6) [m]."""
    q = as_batch("q", q, (12,))
    p = params
    zeta, theta, beta, X = q[..., ZETA_IDX], q[..., THETA_IDX], q[..., BETA_IDX], q[..., X_IDX]
    A = p.guide_origins + zeta[..., None] * p.guide_directions
    ag = X[..., 2:3] + p.gamma_array
    C = X[..., None, :2] + p.h * np.stack([-np.sin(ag), np.cos(ag)], axis=-1)
    g = (A + p.l2 * np.stack([np.cos(theta), np.sin(theta)], axis=-1)
         + p.l3 * np.stack([np.cos(beta), np.sin(beta)], axis=-1) - C)
    return g.reshape(q.shape[:-1] + (6,))


def constraint_jacobian(params: RobotParams, q) -> np.ndarray:
    """``G = dg/dq`` (..., 6, 12); rows ``(2i, 2i+1)`` are the x and y closures of chain i."""
    q = as_batch("q", q, (12,))
    p = params
    theta, beta, alpha = q[..., THETA_IDX], q[..., BETA_IDX], q[..., 11:12]
    ag = alpha + p.gamma_array
    G = np.zeros(q.shape[:-1] + (6, 12))
    ug = p.guide_directions
    for i in range(3):
        r = slice(2 * i, 2 * i + 2)
        G[..., r, 3 * i] = ug[i]
        G[..., r, 3 * i + 1] = p.l2 * np.stack([-np.sin(theta[..., i]), np.cos(theta[..., i])], axis=-1)
        G[..., r, 3 * i + 2] = p.l3 * np.stack([-np.sin(beta[..., i]), np.cos(beta[..., i])], axis=-1)
        G[..., 2 * i, 9] = -1.0
        G[..., 2 * i + 1, 10] = -1.0
        G[..., r, 11] = p.h * np.stack([np.cos(ag[..., i]), np.sin(ag[..., i])], axis=-1)
    return G


def _chain_bias(params: RobotParams, theta, beta, theta_dot, beta_dot):
    """Velocity-product terms ``b = sum_j K_j^T mu_j (Kdot_j qdot)`` of one chain: 3 arrays (..., 3).

    The CoM accelerations at zero joint acceleration are ``-s2 thd^2 u(theta)`` (link 2) and
    ``-l2 thd^2 u(theta) - s3 bd^2 u(beta)`` (link 3); projecting them with K_2, K_3 of eq. (8) gives
    ``Mdot qdot - dT/dq`` of eq. (17).
    """
    k = params.mass_constants
    g = params.gamma_array
    td2, bd2 = theta_dot**2, beta_dot**2
    # link 2 bias acceleration a2 = -s2 td2 u(theta); link 3: a3 = -l2 td2 u(theta) - s3 bd2 u(beta)
    # row zeta:  u(gamma) . (m2 a2 + m3 a3)
    b_z = (-k["c_zt"] * td2 * np.cos(theta - g) - k["c_zb"] * bd2 * np.cos(beta - g))
    # row theta: s2 u'(theta) . m2 a2 + l2 u'(theta) . m3 a3 ; u'(th).u(th) = 0, u'(th).u(b) = sin(b - th)
    b_t = -k["c_tb"] * bd2 * np.sin(beta - theta)
    # row beta: s3 u'(beta) . m3 a3 ; u'(b).u(th) = sin(th - b)
    b_b = -k["c_tb"] * td2 * np.sin(theta - beta)
    return b_z, b_t, b_b


def bias(params: RobotParams, q, qdot) -> np.ndarray:
    """Velocity-product vector ``b(q, qdot) = Mdot qdot - dT/dq`` of eq. (17): (..., 12) [N, N m]."""
    q = as_batch("q", q, (12,))
    qdot = as_batch("qdot", qdot, (12,))
    q, qdot = broadcast_batch(q=(q, 1), qdot=(qdot, 1))
    b_z, b_t, b_b = _chain_bias(params, q[..., THETA_IDX], q[..., BETA_IDX],
                                qdot[..., THETA_IDX], qdot[..., BETA_IDX])
    b = np.zeros(q.shape)
    b[..., ZETA_IDX], b[..., THETA_IDX], b[..., BETA_IDX] = b_z, b_t, b_b
    return b


def dynamics_terms(params: RobotParams, q, qdot) -> DynamicsTerms:
    """``M, g, G, b`` of eqs. (13-17) at ``(q, qdot)``, each broadcast over the batch axes."""
    q = as_batch("q", q, (12,))
    qdot = as_batch("qdot", qdot, (12,))
    q, qdot = broadcast_batch(q=(q, 1), qdot=(qdot, 1))
    return DynamicsTerms(mass_matrix(params, q), constraints(params, q), constraint_jacobian(params, q),
                         bias(params, q, qdot))


def kinetic_energy(params: RobotParams, q, qdot) -> np.ndarray:
    """``T = 1/2 qdot^T M qdot`` (eq. 12) [J], shape (...)."""
    M = mass_matrix(params, q)
    qdot = np.asarray(qdot, dtype=float)
    return 0.5 * np.einsum("...i,...ij,...j->...", qdot, M, qdot)


def friction_efforts(params: RobotParams, Theta_dot) -> np.ndarray:
    """Efforts [N m x3, N x3] that overcome the actuated joints' Coulomb + viscous friction, (..., 6)."""
    Theta_dot = np.asarray(Theta_dot, dtype=float)
    return (np.asarray(params.friction_coulomb) * np.sign(Theta_dot)
            + np.asarray(params.friction_viscous) * Theta_dot)


def _wrench(wrench, batch_shape):
    if wrench is None:
        return np.zeros(batch_shape + (3,))
    w = as_batch("wrench", wrench, (3,))
    return np.broadcast_to(w, np.broadcast_shapes(batch_shape, w.shape[:-1]) + (3,))


def inverse_dynamics_q(params: RobotParams, q, qdot, qddot, wrench=None):
    """Inverse dynamics in full coordinates, literally by eq. (18).

    ``lambda = (G_kc^T)^-1 (tau_kc - M_kc qddot - b_kc)`` on the passive rows ``k^c`` (``beta_i, x, y,
    alpha``; ``tau_kc`` is zero on ``beta_i`` and the wrench on ``X``), then the actuated rows give the efforts.

    q, qdot, qddot : (..., 12) array_like, consistent with ``g = 0`` and its derivatives.
    wrench : (..., 3) array_like [N, N, N m] on the end-effector, optional.
    Returns ``(efforts, lam)``: (..., 6) in Theta order [N m x3, N x3] (friction included) and (..., 6) [N].
    Raises ``numpy.linalg.LinAlgError`` only if a whole batch is exactly singular; near a type II
    singularity the numbers grow without bound (use :func:`inverse_dynamics` for the guarded version).
    """
    M, _, G, b = dynamics_terms(params, q, qdot)
    qddot = np.asarray(qddot, dtype=float)
    rhs = np.einsum("...ij,...j->...i", M, qddot) + b                 # (..., 12)
    tau_kc = np.zeros(rhs.shape[:-1] + (6,))
    tau_kc[..., 3:] = _wrench(wrench, rhs.shape[:-1])
    GT = np.swapaxes(G, -1, -2)                                         # (..., 12, 6)
    lam = np.linalg.solve(GT[..., PASSIVE_IDX, :], (tau_kc - rhs[..., PASSIVE_IDX])[..., None])[..., 0]
    efforts = rhs[..., ACTUATED_IDX] + np.einsum("...ij,...j->...i", GT[..., ACTUATED_IDX, :], lam)
    qdot = np.asarray(qdot, dtype=float)
    return efforts + friction_efforts(params, qdot[..., ACTUATED_IDX]), lam


def inverse_dynamics(params: RobotParams, X, Xdot, Xddot, zeta, zetadot, zetaddot, wrench=None,
                     *, singular_tol: float = 1e-9) -> np.ndarray:
    """Actuator efforts that produce a motion given by the end-effector and the redundant joints.

    Eq. (18) with its 6x6 system solved in closed form: the ``beta_i`` rows fix the component of each
    chain's closure force normal to link 3, and the ``X`` rows leave ``A^T mu = l3 (...)`` for the axial
    components ``mu`` (A of eq. 6), so the parallel singularity appears exactly as ``det A = 0``.

    Parameters
    ----------
    X, Xdot, Xddot : (..., 3) array_like, [m, m, rad], [m/s, m/s, rad/s], [m/s^2, m/s^2, rad/s^2]
    zeta, zetadot, zetaddot : (..., 3) array_like, [m], [m/s], [m/s^2]
    wrench : (..., 3) array_like, [N, N, N m], optional
        External force and moment applied to the end-effector (the disturbance).
    singular_tol : float
        Samples with ``kappa_inv``-like ratio ``|det A_hat| / prod(row norms)`` below this, or with a
        serial singularity ``|sin(beta_i - theta_i)|`` below it, return ``inf`` efforts (documented
        rather than a silent huge number).

    Returns
    -------
    efforts : (..., 6) ndarray in Theta order ``[tau1, tau2, tau3, F1, F2, F3]``, [N m x3, N x3].

    Raises
    ------
    UnreachableError, InvalidInputError
        On an unreachable pose or bad input (NaN, wrong shape).

    """
    cm = chain_motion(params, X, Xdot, Xddot, zeta, zetadot, zetaddot)
    shape = cm.theta.shape
    X, Xdd, zd, zdd = (np.broadcast_to(np.asarray(a, dtype=float), shape) for a in (X, Xddot, zetadot, zetaddot))
    return _motion_efforts(params, cm, X, Xdd, zd, zdd, wrench, singular_tol)


def _motion_efforts(params: RobotParams, cm, X, Xdd, zd, zdd, wrench, singular_tol):
    """The body of :func:`inverse_dynamics` from a :class:`ChainMotion` ``cm`` (broadcast arrays, no checks).

    NaN efforts where ``cm`` holds NaN angles (an unreachable sample), inf where singular.
    """
    p = params
    th, be, td, bd, tdd, bdd = cm
    shape = th.shape
    m_zz, m_zt, m_zb, m_tt, m_tb, m_bb = _chain_blocks(p, th, be)
    b_z, b_t, b_b = _chain_bias(p, th, be, td, bd)
    # generalised inertial + velocity forces on each chain coordinate: M_i qddot_i + b_i
    r_z = m_zz * zdd + m_zt * tdd + m_zb * bdd + b_z
    r_t = m_zt * zdd + m_tt * tdd + m_tb * bdd + b_t
    r_b = m_zb * zdd + m_tb * tdd + m_bb * bdd + b_b
    # lambda_i = mu_i u(beta_i) + nu_i u'(beta_i); the beta_i row gives l3 nu_i + r_b = 0
    ub = np.stack([np.cos(be), np.sin(be)], axis=-1)
    ubp = np.stack([-ub[..., 1], ub[..., 0]], axis=-1)
    nu = -r_b / p.l3
    # X rows: M_N Xdd + sum_i G_X,i^T lambda_i = w; G_X,i^T u(beta_i) = -A_i / l3
    ag = X[..., 2:3] + p.gamma_array
    uag = np.stack([np.cos(ag), np.sin(ag)], axis=-1)
    GXt_ubp = np.concatenate([-ubp, p.h * np.sum(uag * ubp, axis=-1, keepdims=True)], axis=-1)  # (...,3,3)
    w = _wrench(wrench, shape[:-1])
    mN = np.array([p.mN, p.mN, p.IN])
    rhs = w - mN * Xdd - np.sum(GXt_ubp * nu[..., None], axis=-2)      # (..., 3) = sum_i (-A_i/l3) mu_i
    A = np.stack([p.l3 * ub[..., 0], p.l3 * ub[..., 1], -p.l3 * p.h * np.cos(be - ag)], axis=-1)
    # solve A^T mu = -l3 rhs with Cramer's rule (A^T columns are the rows A_i)
    detA = np.linalg.det(A)
    with np.errstate(divide="ignore", invalid="ignore"):
        mu = -p.l3 * _cramer_transpose(A, rhs, detA)
    lam = mu[..., None] * ub + nu[..., None] * ubp                    # (..., 3, 2)
    ug = p.guide_directions
    F = r_z + np.sum(lam * ug, axis=-1)
    tau = r_t + p.l2 * np.sum(lam * np.stack([-np.sin(th), np.cos(th)], axis=-1), axis=-1)
    efforts = np.concatenate([tau, F], axis=-1)
    Theta_dot = np.concatenate([td, zd], axis=-1)
    efforts = efforts + friction_efforts(p, Theta_dot)
    # guard the two singularities
    row_norms = np.prod(np.linalg.norm(A * np.array([1.0, 1.0, 1.0 / p.h]), axis=-1), axis=-1)
    parallel = np.abs(detA / p.h) < singular_tol * row_norms
    serial = np.any(np.abs(np.sin(be - th)) < singular_tol, axis=-1)
    return np.where((parallel | serial)[..., None], np.inf, efforts)


def _cramer_transpose(A, rhs, detA):
    """Solve ``A^T x = rhs`` for a batch of 3x3 ``A`` by Cramer's rule: (..., 3)."""
    a0, a1, a2 = A[..., 0, :], A[..., 1, :], A[..., 2, :]   # columns of A^T
    x0 = np.sum(rhs * np.cross(a1, a2), axis=-1)
    x1 = np.sum(a0 * np.cross(rhs, a2), axis=-1)
    x2 = np.sum(a0 * np.cross(a1, rhs), axis=-1)
    return np.stack([x0, x1, x2], axis=-1) / detA[..., None]
