"""Kinematics of the 3PRRR (paper section 3.1, SPEC section 2): pure functions of ``RobotParams``.

Every function broadcasts over leading batch axes: ``X`` of shape ``(..., 3)`` and ``zeta`` of shape
``(..., 3)`` (mutually broadcastable) give results with the broadcast batch shape.

Conventions (SPEC section 2), with ``u(phi) = [cos phi, sin phi]`` and ``u'(phi) = [-sin phi, cos phi]``:
``A_i = a u(gamma_i + pi/2) + zeta_i u(gamma_i)``, ``B_i = A_i + l2 u(theta_i)``,
``C_i = [x, y] + h u(alpha + gamma_i + pi/2)``, ``C_i - B_i = l3 u(beta_i)``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ._validation import as_batch, broadcast_batch
from .errors import ConvergenceError, InvalidInputError, UnreachableError
from .params import RobotParams

__all__ = [
    "wrap_angle", "chain_points", "reachability_margin", "is_reachable", "inverse_kinematics",
    "forward_kinematics", "velocity_matrices", "jacobian", "rigidity", "det_A_hat",
    "ChainMotion", "chain_motion", "full_coordinates", "actuator_positions",
]


def wrap_angle(phi):
    """Wrap angles [rad] to the interval (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(phi, dtype=float), 2.0 * np.pi)


def _pose_and_zeta(X, zeta):
    X = as_batch("X", X, (3,))
    zeta = as_batch("zeta", zeta, (3,))
    return broadcast_batch(X=(X, 1), zeta=(zeta, 1))


def _rho(params: RobotParams, X: np.ndarray, zeta: np.ndarray):
    """Vector ``C_i - A_i`` of every chain: (..., 3, 2) [m], plus ``alpha + gamma_i`` (..., 3) [rad]."""
    g = params.gamma_array
    ag = X[..., 2:3] + g                                     # (..., 3) alpha + gamma_i
    A = params.guide_origins + zeta[..., None] * params.guide_directions  # (..., 3, 2)
    # C_i = p + h u(alpha + gamma_i + pi/2) = p + h [-sin(ag), cos(ag)]
    C = X[..., None, :2] + params.h * np.stack([-np.sin(ag), np.cos(ag)], axis=-1)
    return C - A, ag, A, C


def reachability_margin(params: RobotParams, X, zeta) -> np.ndarray:
    """Signed distance [m] of each chain from the edge of its annulus of reach.

    X : (..., 3) array_like, [m, m, rad]; zeta : (..., 3) array_like, [m].
    Returns (..., 3) ndarray [m]: ``min(d - |l2 - l3|, l2 + l3 - d)`` with ``d = |C_i - A_i|``;
    >= 0 exactly when ``e1^2 + e2^2 - e3^2 >= 0`` (SPEC section 2), i.e. the chain can close.
    """
    X, zeta = _pose_and_zeta(X, zeta)
    rho, *_ = _rho(params, X, zeta)
    return _margin(params, np.sum(rho * rho, axis=-1))


def is_reachable(params: RobotParams, X, zeta) -> np.ndarray:
    """True where every chain can close (margin >= 0) and zeta is within the stroke; shape (...)."""
    X, zeta = _pose_and_zeta(X, zeta)
    inside = np.all(np.abs(zeta) <= params.zeta_max, axis=-1)
    return np.all(reachability_margin(params, X, zeta) >= 0.0, axis=-1) & inside


def chain_points(params: RobotParams, X, zeta, theta) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joint positions ``A_i, B_i, C_i`` of each chain, each (..., 3, 2) [m] (for drawing and tests)."""
    X, zeta = _pose_and_zeta(X, zeta)
    theta = as_batch("theta", theta, (3,))
    _, _, A, C = _rho(params, X, zeta)
    B = A + params.l2 * np.stack([np.cos(theta), np.sin(theta)], axis=-1)
    return A, B, C


def inverse_kinematics(params: RobotParams, X, zeta, *, on_unreachable: str = "raise"):
    """Active and passive angles of the chains for a pose and redundant joints (paper eqs. 3-5).

    Eq. (4) in atan2 form: with ``rho = C_i - A_i``, ``d = |rho|``, ``e3 = d^2 + l2^2 - l3^2`` and
    ``disc = e1^2 + e2^2 - e3^2 = 4 l2^2 d^2 - e3^2``,
    ``theta_i = atan2(rho_y, rho_x) + sigma_i atan2(sqrt(disc), e3)``; ``sigma_i = +1`` is eq. (4) with the
    ``+`` sign, the solution with ``sin(beta_i - theta_i) < 0``. Eq. (5): ``beta_i = atan2(C_i - B_i)``.

    Parameters
    ----------
    params : RobotParams
    X : (..., 3) array_like, [m, m, rad]
    zeta : (..., 3) array_like, [m]
    on_unreachable : {"raise", "nan"}
        ``"raise"`` raises :class:`UnreachableError` naming the chain and the excess; ``"nan"`` returns
        NaN for the unreachable chains (for vectorised searches that test reachability themselves).

    Returns
    -------
    theta, beta : (..., 3) ndarray, [rad], wrapped to (-pi, pi].

    """
    if on_unreachable not in ("raise", "nan"):
        raise InvalidInputError(f"on_unreachable must be 'raise' or 'nan', got {on_unreachable!r}")
    X, zeta = _pose_and_zeta(X, zeta)
    rho, d2, e3, disc = _closure(params, X, zeta)
    bad = disc < 0.0
    if np.any(bad) and on_unreachable == "raise":
        d = np.sqrt(d2)
        excess = np.where(bad, np.maximum(abs(params.l2 - params.l3) - d, d - params.l2 - params.l3), 0.0)
        idx = np.unravel_index(np.argmax(excess), excess.shape)
        chain = int(idx[-1])
        sample = idx[:-1]
        where = f" at batch index {tuple(int(i) for i in sample)}" if sample else ""
        raise UnreachableError(
            f"pose X={np.round(X[sample], 6).tolist()} is unreachable for zeta={np.round(zeta[sample], 6).tolist()}"
            f"{where}: chain {chain} needs |C-A| in [{abs(params.l2 - params.l3):.4f}, "
            f"{params.l2 + params.l3:.4f}] m, off by {excess[idx]:.3e} m",
            chain=chain, excess_m=float(excess[idx]))
    theta, beta = _angles(params, rho, e3, disc)
    return theta, beta


def _angles(params: RobotParams, rho, e3, disc):
    """Eqs. (4)-(5) from ``rho = C_i - A_i`` (..., 3, 2), ``e3`` and ``disc`` (..., 3): ``theta, beta``.

    NaN for the chains with ``disc < 0`` (they cannot close); theta wrapped to (-pi, pi].
    """
    sq = np.sqrt(np.where(disc < 0.0, np.nan, np.maximum(disc, 0.0)))
    theta = np.arctan2(rho[..., 1], rho[..., 0]) + params.sigma_array * np.arctan2(sq, e3)
    theta = wrap_angle(theta)
    beta = np.arctan2(rho[..., 1] - params.l2 * np.sin(theta), rho[..., 0] - params.l2 * np.cos(theta))
    return theta, beta


def _closure(params: RobotParams, X, zeta):
    """``rho = C_i - A_i`` (..., 3, 2), ``d2 = |rho|^2``, ``e3 = d2 + l2^2 - l3^2`` and ``disc = 4 l2^2 d2 - e3^2``."""
    rho, _, _, _ = _rho(params, X, zeta)
    d2 = np.sum(rho * rho, axis=-1)
    e3 = d2 + params.l2**2 - params.l3**2
    return rho, d2, e3, 4.0 * params.l2**2 * d2 - e3 * e3


def _chain_geometry(params: RobotParams, X, zeta):
    """``theta, beta, d2, disc`` (..., 3) of broadcast, validated-elsewhere X, zeta; NaN angles where unreachable."""
    rho, d2, e3, disc = _closure(params, X, zeta)
    theta, beta = _angles(params, rho, e3, disc)
    return theta, beta, d2, disc


def _margin(params: RobotParams, d2):
    """Reach margin (..., 3) [m] from ``d2 = |C_i - A_i|^2`` (see :func:`reachability_margin`)."""
    d = np.sqrt(d2)
    return np.minimum(d - abs(params.l2 - params.l3), params.l2 + params.l3 - d)


def _a_hat_columns(params: RobotParams, X, beta):
    """Columns of ``A_hat / l3`` (eq. 6 scaled by diag(1, 1, 1/h)), each (..., 3) over the chains i.

    ``cos b_i``, ``sin b_i`` and ``-cos(b_i - gamma_i - alpha)``: row i of ``A_hat / l3`` is their entry i.
    """
    ag = X[..., 2:3] + params.gamma_array
    return np.cos(beta), np.sin(beta), -np.cos(beta - ag)


def _kappa_det(params: RobotParams, X, beta):
    """``kappa_inv`` and ``det(A_hat) / l3^3`` (...) from the pose X (..., 3) and the passive angles (..., 3).

    The rows of ``A_hat / l3`` are ``[cos b_i, sin b_i, -cos(b_i - gamma_i - alpha)]``; the singular values
    in closed form: eigenvalues of the symmetric 3x3 ``A_hat^T A_hat`` (trigonometric solution), the
    smallest one from ``det(A_hat)^2`` for accuracy near a singularity. NaN where beta is NaN.
    """
    c0, c1, c2 = _a_hat_columns(params, X, beta)
    det = (c0[..., 0] * (c1[..., 1] * c2[..., 2] - c1[..., 2] * c2[..., 1])
           - c1[..., 0] * (c0[..., 1] * c2[..., 2] - c0[..., 2] * c2[..., 1])
           + c2[..., 0] * (c0[..., 1] * c1[..., 2] - c0[..., 2] * c1[..., 1]))
    # M = A_hat^T A_hat (columns are c0, c1, c2 over the three rows)
    m00, m11, m22 = np.sum(c0 * c0, -1), np.sum(c1 * c1, -1), np.sum(c2 * c2, -1)
    m01, m02, m12 = np.sum(c0 * c1, -1), np.sum(c0 * c2, -1), np.sum(c1 * c2, -1)
    q = (m00 + m11 + m22) / 3.0
    p1 = m01**2 + m02**2 + m12**2
    p2 = (m00 - q) ** 2 + (m11 - q) ** 2 + (m22 - q) ** 2 + 2.0 * p1
    pp = np.sqrt(np.maximum(p2 / 6.0, 1e-300))
    b00, b11, b22 = (m00 - q) / pp, (m11 - q) / pp, (m22 - q) / pp
    b01, b02, b12 = m01 / pp, m02 / pp, m12 / pp
    r = 0.5 * (b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02) + b02 * (b01 * b12 - b11 * b02))
    e_max = q + 2.0 * pp * np.cos(np.arccos(np.clip(r, -1.0, 1.0)) / 3.0)
    s_rest = 3.0 * q - e_max                                                 # e_mid + e_min
    prod = det * det / e_max                                                 # e_mid * e_min
    e_mid = 0.5 * (s_rest + np.sqrt(np.maximum(s_rest * s_rest - 4.0 * prod, 0.0)))
    e_min = prod / np.maximum(e_mid, 1e-300)
    return np.sqrt(np.maximum(e_min, 0.0) / e_max), det


def forward_kinematics(params: RobotParams, theta, zeta, X0=None, *, tol: float = 1e-13,
                       max_iter: int = 50) -> np.ndarray:
    """End-effector pose from the six actuator positions, by Newton's method on eq. (1).

    Residual of chain i: ``f_i(X) = |C_i(X) - B_i|^2 - l3^2``; its analytic Jacobian row is
    ``2 (C_i - B_i) . dC_i/dX`` (twice the row of ``A`` of eq. 6 on the constraint manifold).

    Parameters
    ----------
    theta : (..., 3) array_like, [rad]
    zeta : (..., 3) array_like, [m]
    X0 : (..., 3) array_like, [m, m, rad], optional
        Initial guess, typically the current pose; default the workspace centre ``(0, 0, 0)``.
    tol : float
        [m] convergence threshold on the Newton step and on ``|C_i - B_i| - l3``.

    Returns
    -------
    X : (..., 3) ndarray, [m, m, rad], alpha wrapped to (-pi, pi].

    Raises
    ------
    ConvergenceError
        If any sample has not converged in ``max_iter`` iterations, or converged to a pose whose
        working modes differ from ``params.sigma`` (so that inverse kinematics would not return ``theta``).

    """
    theta = as_batch("theta", theta, (3,))
    zeta = as_batch("zeta", zeta, (3,))
    X0 = np.zeros(3) if X0 is None else as_batch("X0", X0, (3,))
    theta, zeta, X = (np.array(a, dtype=float) for a in broadcast_batch(
        theta=(theta, 1), zeta=(zeta, 1), X0=(X0, 1)))
    A = params.guide_origins + zeta[..., None] * params.guide_directions
    B = A + params.l2 * np.stack([np.cos(theta), np.sin(theta)], axis=-1)       # (..., 3, 2)
    g = params.gamma_array
    done = np.zeros(X.shape[:-1], dtype=bool)
    for _ in range(max_iter):
        ag = X[..., 2:3] + g
        uag = np.stack([np.cos(ag), np.sin(ag)], axis=-1)                       # u(alpha + gamma)
        C = X[..., None, :2] + params.h * np.stack([-uag[..., 1], uag[..., 0]], axis=-1)
        r = C - B
        f = np.sum(r * r, axis=-1) - params.l3**2                               # (..., 3)
        jac = 2.0 * np.concatenate([r, -params.h * np.sum(r * uag, axis=-1, keepdims=True)], axis=-1)
        with np.errstate(all="ignore"):
            step = np.linalg.solve(jac, f[..., None])[..., 0] if jac.ndim > 2 else np.linalg.solve(jac, f)
        step = np.where(np.isfinite(step), step, 0.0)
        # limit the step so a poor guess cannot jump across the workspace
        scale = np.maximum(1.0, np.max(np.abs(step) / np.array([0.05, 0.05, 0.3]), axis=-1, keepdims=True))
        X = np.where(done[..., None], X, X - step / scale)
        small = np.max(np.abs(step), axis=-1) < tol
        closed = np.max(np.abs(np.sqrt(np.sum(r * r, axis=-1)) - params.l3), axis=-1) < tol
        done = done | (small & closed)
        if np.all(done):
            break
    if not np.all(done):
        n = int(np.sum(~done))
        raise ConvergenceError(f"forward_kinematics: {n} of {done.size} sample(s) did not converge in "
                               f"{max_iter} Newton iterations; pass X0 closer to the pose (e.g. the current one)")
    X[..., 2] = wrap_angle(X[..., 2])
    ag = X[..., 2:3] + g
    C = X[..., None, :2] + params.h * np.stack([-np.sin(ag), np.cos(ag)], axis=-1)
    beta = np.arctan2(C[..., 1] - B[..., 1], C[..., 0] - B[..., 0])
    wrong_mode = params.sigma_array * np.sin(beta - theta) >= 0.0
    if np.any(wrong_mode):
        raise ConvergenceError("forward_kinematics converged to an assembly with working modes other than "
                               f"sigma={params.sigma} for {int(np.sum(np.any(wrong_mode, axis=-1)))} sample(s); "
                               "pass X0 near the intended pose")
    return X


def velocity_matrices(params: RobotParams, X, zeta, *, theta=None, beta=None):
    """Matrices ``A`` and ``B`` of eq. (6), ``A Xdot = B Thetadot``.

    X : (..., 3) array_like, [m, m, rad]; zeta : (..., 3) array_like, [m]; ``theta``, ``beta``
    (..., 3) [rad] may be passed when already known (skips inverse kinematics).
    Returns ``A`` (..., 3, 3) [m^2, m^2, m^3] and ``B`` (..., 3, 6) [m^3 per rad, m^2 per m] with rows
    ``A_i = [l3 cos b_i, l3 sin b_i, -l3 h cos(b_i - gamma_i - alpha)]``,
    ``B_ii = l2 l3 sin(b_i - theta_i)``, ``B_i,i+3 = l3 cos(b_i - gamma_i)``.
    """
    X, zeta = _pose_and_zeta(X, zeta)
    if theta is None or beta is None:
        theta, beta = inverse_kinematics(params, X, zeta)
    g = params.gamma_array
    l2, l3, h = params.l2, params.l3, params.h
    A = np.stack([l3 * np.cos(beta), l3 * np.sin(beta), -l3 * h * np.cos(beta - g - X[..., 2:3])], axis=-1)
    eye = np.eye(3)
    B = np.concatenate([eye * (l2 * l3 * np.sin(beta - theta))[..., None, :],
                        eye * (l3 * np.cos(beta - g))[..., None, :]], axis=-1)
    return A, B


def jacobian(params: RobotParams, X, zeta) -> np.ndarray:
    """``J = A^-1 B`` of eq. (7): (..., 3, 6), ``Xdot = J Thetadot``; inf-free only away from singularities."""
    A, B = velocity_matrices(params, X, zeta)
    return np.linalg.solve(A, B)


def det_A_hat(params: RobotParams, X, zeta) -> np.ndarray:
    """Signed ``det(A @ diag(1, 1, 1/h))`` [m^5]; changes sign across a type II singularity. Shape (...)."""
    X, zeta = _pose_and_zeta(X, zeta)
    _, beta = inverse_kinematics(params, X, zeta)
    return _kappa_det(params, X, beta)[1] * params.l3**3


def rigidity(params: RobotParams, X, zeta) -> np.ndarray:
    """Rigidity index ``kappa_inv = sigma_min / sigma_max`` of ``A_hat = A diag(1, 1, 1/h)`` (SPEC 2).

    X : (..., 3) array_like, [m, m, rad]; zeta : (..., 3) array_like, [m].
    Returns (...) ndarray in [0, 1]; 0 at a type II (parallel) singularity. The singular values in closed
    form (see ``_kappa_det``; ``tests/pkm_env/test_kinematics.py`` checks them against an SVD).
    """
    X, zeta = _pose_and_zeta(X, zeta)
    _, beta = inverse_kinematics(params, X, zeta)
    return _kappa_det(params, X, beta)[0]


class ChainMotion(NamedTuple):
    """Angles of the chains and their first two time derivatives, each (..., 3)."""

    theta: np.ndarray       #: [rad]
    beta: np.ndarray        #: [rad]
    theta_dot: np.ndarray   #: [rad/s]
    beta_dot: np.ndarray    #: [rad/s]
    theta_ddot: np.ndarray  #: [rad/s^2]
    beta_ddot: np.ndarray   #: [rad/s^2]


def _solve_chain(params, theta, beta, rhs):
    """Solve ``[l2 u'(theta), l3 u'(beta)] [theta_dot, beta_dot]^T = rhs`` per chain (Cramer's rule).

    The determinant ``l2 l3 sin(beta - theta)`` is ``B_ii`` of eq. (6): zero at a serial singularity,
    where the result is +-inf or NaN (documented).
    """
    gt = params.l2 * np.stack([-np.sin(theta), np.cos(theta)], axis=-1)
    gb = params.l3 * np.stack([-np.sin(beta), np.cos(beta)], axis=-1)
    det = gt[..., 0] * gb[..., 1] - gt[..., 1] * gb[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        td = (rhs[..., 0] * gb[..., 1] - rhs[..., 1] * gb[..., 0]) / det
        bd = (gt[..., 0] * rhs[..., 1] - gt[..., 1] * rhs[..., 0]) / det
    return td, bd


def chain_motion(params: RobotParams, X, Xdot, Xddot, zeta, zetadot, zetaddot) -> ChainMotion:
    """Chain angles, rates and accelerations from the motion of the end-effector and of zeta.

    Differentiates the loop closure ``g_i = A_i + l2 u(theta_i) + l3 u(beta_i) - C_i = 0`` once and twice.
    X, Xdot, Xddot : (..., 3) array_like, [m, m, rad], per s, per s^2;
    zeta, zetadot, zetaddot : (..., 3) array_like, [m], [m/s], [m/s^2].
    """
    arrs = [as_batch(n, v, (3,)) for n, v in [("X", X), ("Xdot", Xdot), ("Xddot", Xddot), ("zeta", zeta),
                                               ("zetadot", zetadot), ("zetaddot", zetaddot)]]
    X, Xd, Xdd, z, zd, zdd = broadcast_batch(**{str(i): (a, 1) for i, a in enumerate(arrs)})
    theta, beta = inverse_kinematics(params, X, z)
    return _chain_rates(params, X, Xd, Xdd, zd, zdd, theta, beta)


def _chain_rates(params: RobotParams, X, Xd, Xdd, zd, zdd, theta, beta) -> ChainMotion:
    """:func:`chain_motion` from known chain angles (broadcast arrays, no validation)."""
    ug = params.guide_directions                                            # (3, 2)
    ag = X[..., 2:3] + params.gamma_array
    uag = np.stack([np.cos(ag), np.sin(ag)], axis=-1)                      # u(alpha + gamma)
    uag_p = np.stack([-uag[..., 1], uag[..., 0]], axis=-1)                 # u'(alpha + gamma)
    h = params.h
    rhs_v = -ug * zd[..., None] + Xd[..., None, :2] - h * Xd[..., 2:3, None] * uag
    td, bd = _solve_chain(params, theta, beta, rhs_v)
    ut = np.stack([np.cos(theta), np.sin(theta)], axis=-1)
    ub = np.stack([np.cos(beta), np.sin(beta)], axis=-1)
    gdot_qdot = (-params.l2 * (td**2)[..., None] * ut - params.l3 * (bd**2)[..., None] * ub
                 + h * (Xd[..., 2:3] ** 2)[..., None] * uag_p)
    rhs_a = -ug * zdd[..., None] + Xdd[..., None, :2] - h * Xdd[..., 2:3, None] * uag - gdot_qdot
    tdd, bdd = _solve_chain(params, theta, beta, rhs_a)
    return ChainMotion(theta, beta, td, bd, tdd, bdd)


def _interleave(zeta, theta, beta, X):
    """Assemble q = [zeta1, theta1, beta1, ..., zeta3, theta3, beta3, x, y, alpha] (..., 12)."""
    chains = np.stack([zeta, theta, beta], axis=-1).reshape(zeta.shape[:-1] + (9,))
    return np.concatenate([chains, X], axis=-1)


def full_coordinates(params: RobotParams, X, Xdot, Xddot, zeta, zetadot, zetaddot):
    """Full coordinates of the DAE (paper eq. 12, SPEC section 1) and their two time derivatives.

    Returns ``q, qdot, qddot``, each (..., 12), ordered
    ``[zeta1, theta1, beta1, zeta2, theta2, beta2, zeta3, theta3, beta3, x, y, alpha]``.
    """
    cm = chain_motion(params, X, Xdot, Xddot, zeta, zetadot, zetaddot)
    arrs = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (X, Xdot, Xddot, zeta, zetadot, zetaddot)),
                               cm.theta)
    X, Xd, Xdd, z, zd, zdd, _ = arrs
    return (_interleave(z, cm.theta, cm.beta, X), _interleave(zd, cm.theta_dot, cm.beta_dot, Xd),
            _interleave(zdd, cm.theta_ddot, cm.beta_ddot, Xdd))


def actuator_positions(q) -> np.ndarray:
    """Theta = [theta1, theta2, theta3, zeta1, zeta2, zeta3] (..., 6) from full coordinates q (..., 12)."""
    q = np.asarray(q, dtype=float)
    return np.concatenate([q[..., 1:9:3], q[..., 0:9:3]], axis=-1)
