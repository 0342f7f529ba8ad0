"""Tracking controller of the prototype (SPEC section 4): per-joint PD plus inverse-dynamics feed-forward.

The EPOS2 boards run "Interpolated Position Mode": position feedback with linear feed-forward, gains
tuned by hand (paper section 2). The model here is the textbook equivalent, per actuator k (Theta order)

    u_k = clip(tau_ff,k(t) + kp_k (Theta_ref,k(t) - Theta_k) + kd_k (Thetadot_ref,k(t) - Thetadot_k), +-limit_k)

with ``tau_ff`` the inverse dynamics of the planned motion (no disturbance: the controller does not
know it) and the limits ``params.effort_limit_array``.

How the gains are chosen (``RobotParams.kp_array`` / ``kd_array``, overridable with ``kp``/``kd``): each
axis is treated as a decoupled double integrator with the inertia it moves with the other joints held,
``J = params.reflected_inertia_array`` (0.0144 kg m^2 per theta axis, links and rotor included; 432.9 kg per
zeta axis, dominated by the 430 kg reflected screw drive), and placed at natural frequency
``w = 2 pi f`` and damping ratio ``d``: ``kp = J w^2``, ``kd = 2 d J w``. The default f = 10 Hz, d = 1
(critical, no overshoot) gives kp = 57 N m/rad and 1.7e6 N/m, kd = 1.8 N m s/rad and 5.4e4 N s/m. 10 Hz
is a typical position-loop bandwidth for such drives, well below the 1 kHz rate at which plans are
sampled, and keeps the closed loop non-stiff for the 2 ms RK4 step of the disturbance study
(``w h = 0.13``). A theta torque saturates (0.9 N m) at a 16 mrad error, a zeta force (500 N) at 0.3 mm.
"""

from __future__ import annotations

import numpy as np

from ._validation import as_batch
from .dynamics import ACTUATED_IDX, inverse_dynamics
from .errors import InvalidInputError
from .kinematics import actuator_positions, full_coordinates
from .params import RobotParams

__all__ = ["TrackingController", "reference_from_plan"]


def reference_from_plan(params: RobotParams, X, Xdot, Xddot, zeta, zetadot, zetaddot):
    """Planned ``Theta`` (N, 6), ``Thetadot`` (N, 6) and feed-forward efforts (N, 6) of a motion.

    X, Xdot, Xddot : (N, 3) [m, m, rad] and derivatives; zeta, zetadot, zetaddot : (N, 3) [m] and derivatives.
    Feed-forward efforts at exact singularities (``inf`` from inverse dynamics) are clipped to the
    limits by the controller, as a real drive would saturate.
    """
    q, qd, _ = full_coordinates(params, X, Xdot, Xddot, zeta, zetadot, zetaddot)
    with np.errstate(invalid="ignore", over="ignore"):
        ff = inverse_dynamics(params, X, Xdot, Xddot, zeta, zetadot, zetaddot)
    ff = np.nan_to_num(ff, nan=0.0, posinf=np.inf, neginf=-np.inf)
    return actuator_positions(q), qd[..., ACTUATED_IDX], ff


class TrackingController:
    """PD around a sampled reference plus feed-forward, saturated; ``controller(t, q, qdot) -> (6,)``.

    Parameters
    ----------
    params : RobotParams
        Supplies ``kp_array``, ``kd_array`` and ``effort_limit_array`` (Theta order).
    t : (N,) array_like [s]
        Uniformly spaced reference times.
    Theta_ref, Theta_dot_ref : (N, 6) array_like [rad x3, m x3], [rad/s x3, m/s x3]
    feedforward : (N, 6) array_like [N m x3, N x3], optional (default zero)

    Between samples the reference is interpolated linearly; outside ``[t[0], t[-1]]`` it is held.

    """

    def __init__(self, params: RobotParams, t, Theta_ref, Theta_dot_ref, feedforward=None):
        t = np.asarray(t, dtype=float)
        if t.ndim != 1 or t.size < 2 or not np.all(np.isfinite(t)):
            raise InvalidInputError(f"t: expected a 1-D array of >= 2 finite times, got shape {t.shape}")
        h = np.diff(t)
        if np.any(h <= 0) or np.ptp(h) > 1e-6 * h.mean():
            raise InvalidInputError("t: the reference times must be increasing and uniformly spaced")
        n = t.size
        ref = [as_batch("Theta_ref", Theta_ref, (6,)).copy(), as_batch("Theta_dot_ref", Theta_dot_ref, (6,))]
        ff = np.zeros((n, 6)) if feedforward is None else np.asarray(feedforward, dtype=float)
        if ff.shape != (n, 6) or np.any(np.isnan(ff)):
            raise InvalidInputError(f"feedforward: expected shape ({n}, 6) without NaN, got {ff.shape}")
        for name, a in zip(("Theta_ref", "Theta_dot_ref"), ref):
            if a.shape != (n, 6):
                raise InvalidInputError(f"{name}: expected shape ({n}, 6), got {a.shape}")
        ref[0][:, :3] = np.unwrap(ref[0][:, :3], axis=0)     # continuous theta for interpolation
        self.limits = params.effort_limit_array
        self._neg_limits = -self.limits
        self.kp, self.kd = params.kp_array, params.kd_array
        self.t0, self.h, self.n = float(t[0]), float(h.mean()), n
        self._table = np.concatenate([ref[0], ref[1], np.clip(ff, -self.limits, self.limits)], axis=1)  # (N, 18)

    @classmethod
    def from_plan(cls, params: RobotParams, t, X, Xdot, Xddot, zeta, zetadot, zetaddot) -> "TrackingController":
        """Controller tracking a planned motion, feed-forward by inverse dynamics (see :func:`reference_from_plan`)."""
        Theta, Theta_dot, ff = reference_from_plan(params, X, Xdot, Xddot, zeta, zetadot, zetaddot)
        return cls(params, t, Theta, Theta_dot, ff)

    def reference(self, t: float) -> np.ndarray:
        """``(18,)``: Theta_ref, Theta_dot_ref, clipped feed-forward at time t [s] (linear interpolation)."""
        s = (t - self.t0) / self.h
        if s <= 0.0:
            return self._table[0]
        if s >= self.n - 1:
            return self._table[-1]
        i = int(s)
        w = s - i
        if w < 1e-9:
            return self._table[i]
        return (1.0 - w) * self._table[i] + w * self._table[i + 1]

    def __call__(self, t: float, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """Saturated efforts (6,) [N m x3, N x3] at time t [s] and state q, qdot (12,)."""
        r = self.reference(t)
        err = r[:6] - q[ACTUATED_IDX]
        if abs(err[0]) > np.pi or abs(err[1]) > np.pi or abs(err[2]) > np.pi:
            err[:3] = np.pi - np.mod(np.pi - err[:3], 2.0 * np.pi)  # theta errors wrapped to (-pi, pi]
        u = r[12:] + self.kp * err + self.kd * (r[6:12] - qdot[ACTUATED_IDX])
        return np.minimum(np.maximum(u, self._neg_limits), self.limits)
