"""The evaluator's numpy backend (the reference): the robot at a batch of samples, broadcasting.

Composed of the model's building blocks in :mod:`pkm_env.kinematics` and :mod:`pkm_env.dynamics` (eqs.
3-6 in atan2 form, the loop-closure rates, eq. 18 in closed form, the closed-form singular values of
``A_hat``, friction), without their input validation: the callers (the env, the shield, the task search)
validate once. Every function broadcasts over leading batch axes; chain quantities have a trailing axis
of 3, efforts of 6 (Theta order).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .. import dynamics as _dyn
from .. import kinematics as _kin
from ..params import RobotParams

__all__ = ["Evaluation", "ChainAngles", "evaluate", "chain_angles", "kappa_det", "a_hat_columns", "rigidity_sign",
           "quintic", "quintic_path"]


class Evaluation(NamedTuple):
    """The robot at a batch of samples (batch shape ``(...)``), from :func:`evaluate`."""

    #: (..., 6) Theta order [N m x3, N x3], friction included; inf if singular, NaN if unreachable
    efforts: np.ndarray
    reachable: np.ndarray   #: (...) bool: every chain closes (the stroke is the caller's)
    kappa: np.ndarray       #: (...) kappa_inv in [0, 1] (NaN if unreachable)
    det: np.ndarray         #: (...) det(A_hat) / l3^3 [m^2] (the sign of det(A_hat); NaN if unreachable)
    margin: np.ndarray      #: (..., 3) [m] reach margin of each chain (>= 0: it closes)
    theta: np.ndarray       #: (..., 3) [rad] active angles (NaN where a chain cannot close)
    beta: np.ndarray        #: (..., 3) [rad] passive angles
    theta_dot: np.ndarray   #: (..., 3) [rad/s]
    A: np.ndarray | None    #: (..., 3, 3) matrix A of eq. (6) if ``matrices=True``
    B: np.ndarray | None    #: (..., 3, 6) matrix B of eq. (6) if ``matrices=True``


class ChainAngles(NamedTuple):
    """The chains at a batch of poses and zeta, from :func:`chain_angles`."""

    theta: np.ndarray       #: (..., 3) [rad] (NaN where the chain cannot close)
    beta: np.ndarray        #: (..., 3) [rad]
    margin: np.ndarray      #: (..., 3) [m] reach margins
    reachable: np.ndarray   #: (...) bool, every chain closes


def chain_angles(params: RobotParams, X, zeta) -> ChainAngles:
    """Eqs. (4)-(5) and the reach margins at (X, zeta) (broadcast, not validated; NaN where unreachable)."""
    X, zeta = np.broadcast_arrays(np.asarray(X, dtype=float), np.asarray(zeta, dtype=float))
    with np.errstate(invalid="ignore"):
        theta, beta, d2, disc = _kin._chain_geometry(params, X, zeta)
    return ChainAngles(theta, beta, _kin._margin(params, d2), np.all(disc >= 0.0, axis=-1))


def kappa_det(params: RobotParams, X, beta):
    """``kappa_inv`` and ``det(A_hat) / l3^3`` (...) from poses X (..., 3) and passive angles beta (..., 3).

    The singular values of ``A_hat`` in closed form (the formula of :func:`pkm_env.kinematics.rigidity`).
    """
    with np.errstate(invalid="ignore"):
        return _kin._kappa_det(params, np.asarray(X, dtype=float), np.asarray(beta, dtype=float))


def a_hat_columns(params: RobotParams, X, beta):
    """``cos b_i``, ``sin b_i``, ``-cos(b_i - gamma_i - alpha)``, each (..., 3): the columns of ``A_hat / l3``."""
    return _kin._a_hat_columns(params, np.asarray(X, dtype=float), beta)


def evaluate(params: RobotParams, X, Xd, Xdd, zeta, zd, zdd, *, matrices: bool = False) -> Evaluation:
    """Chain angles and rates, efforts (eq. 18, no wrench, with friction), rigidity, det sign and reach margins.

    X, Xd, Xdd : (..., 3) [m, m, rad] and per s, per s^2; zeta, zd, zdd : (..., 3) [m], [m/s], [m/s^2]
    (mutually broadcastable, not validated). ``matrices=True`` also returns ``A`` and ``B`` of eq. (6).
    """
    X, Xd, Xdd, zeta, zd, zdd = np.broadcast_arrays(*(np.asarray(a, dtype=float)
                                                      for a in (X, Xd, Xdd, zeta, zd, zdd)))
    with np.errstate(all="ignore"):
        theta, beta, d2, disc = _kin._chain_geometry(params, X, zeta)
        kappa, det = _kin._kappa_det(params, X, beta)
        cm = _kin._chain_rates(params, X, Xd, Xdd, zd, zdd, theta, beta)
        efforts = _dyn._motion_efforts(params, cm, X, Xdd, zd, zdd, None, 1e-9)
        A = B = None
        if matrices:
            A, B = _kin.velocity_matrices(params, X, zeta, theta=theta, beta=beta)
    return Evaluation(efforts, np.all(disc >= 0.0, axis=-1), kappa, det, _kin._margin(params, d2), theta, beta,
                      cm.theta_dot, A, B)


def rigidity_sign(params: RobotParams, X, zeta, *, mask_stroke: bool = True):
    """``kappa_inv`` and the sign of ``det(A_hat)`` at (X, zeta) (broadcast), 0 where unreachable.

    X : (..., 3) [m, m, rad]; zeta : (..., 3) [m]; ``mask_stroke`` also zeroes zeta outside the stroke.
    Returns ``kappa`` (...) in [0, 1] and ``sign`` (...) int in {-1, 0, +1}.
    """
    X, zeta = np.broadcast_arrays(np.asarray(X, dtype=float), np.asarray(zeta, dtype=float))
    with np.errstate(all="ignore"):
        _, beta, _, disc = _kin._chain_geometry(params, X, zeta)
        kappa, det = _kin._kappa_det(params, X, beta)
    ok = np.all(disc >= 0.0, axis=-1)
    if mask_stroke:
        ok = ok & np.all(np.abs(zeta) <= params.zeta_max + 1e-12, axis=-1)
    return np.where(ok, kappa, 0.0), np.where(ok, np.sign(det), 0).astype(int)


def quintic(tau):
    """Quintic rest-to-rest time law ``s = 10 tau^3 - 15 tau^4 + 6 tau^5`` and its derivatives in ``tau``.

    tau : (...) array_like, dimensionless (clipped to [0, 1]). Returns ``s, ds/dtau, d2s/dtau2``, each (...).
    """
    tau = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    ds = 30.0 * tau**2 * (1.0 - tau) ** 2
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    return s, ds, dds


def quintic_path(X_start, dX, duration, t):
    """The path of :class:`pkm_env.tasks.Task` (SPEC 5) batched over tasks: ``X, Xdot, Xddot`` (..., K, 3).

    X_start, dX : (..., 3) [m, m, rad]; duration : (...) [s]; t : (..., K) [s] (clipped to [0, duration]).
    """
    T = np.asarray(duration, dtype=float)[..., None]
    s, ds, dds = quintic(t / T)
    d = np.asarray(dX, dtype=float)[..., None, :]
    return (np.asarray(X_start, dtype=float)[..., None, :] + s[..., None] * d, (ds / T)[..., None] * d,
            (dds / T**2)[..., None] * d)
