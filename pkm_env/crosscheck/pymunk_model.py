"""The 3PRRR in pymunk (Chipmunk): an independent engine built from the same :class:`RobotParams`.

This is the only module that knows pymunk. Bodies sit at their centres of mass with explicit mass and
moment and no shapes (no collisions). Per chain: the carriage (a "slider", mass ``m1 + drive_mass_zeta``,
infinite moment, so the guide absorbs the motor's reaction torque) on a ``GrooveJoint`` along the guide;
link A_iB_i (``m2``, moment ``I2 + drive_inertia_theta``: the rotor turns with theta_i, the carriage does
not rotate, so the rotor's absolute rate is theta_i dot) and link B_iC_i (``m3``, ``I3``) joined by
``PivotJoint`` constraints; the end-effector (``mN``, ``IN``) pinned to each chain at C_i. The drive inertias
are therefore included (use ``RobotParams.links_only()`` for the paper's pure link model).

Two modes (physics note ``/work/shared/notes/physics.md``):

- :meth:`PymunkDriver.drive` (inverse dynamics): each actuator follows a kinematic driver body, a
  ``GrooveJoint`` normal to the guide for zeta_i and a ``GearJoint`` for theta_i. ``Constraint.impulse``
  is unsigned, so a known bias effort ``u0`` (larger than any effort expected) is applied to each actuated
  body; the constraint then always pushes back and ``u = u0 - impulse / dt``.
- :meth:`PymunkDriver.simulate` (forward dynamics): efforts are applied as forces and torques.

Timing: Chipmunk updates positions before velocities, so the effort applied in (or read from) step k
belongs to ``t_{k+1}``; the driver of step k moves with ``(Theta(t_{k+2}) - Theta(t_{k+1})) / dt`` from
``Theta(t_{k+1}) - v dt``, which puts the bodies exactly on the path.
"""

from __future__ import annotations

import math

import numpy as np

from ..dynamics import ACTUATED_IDX, constraints
from ..errors import InvalidInputError
from ..kinematics import full_coordinates

__all__ = ["PymunkDriver"]

#: solver iterations of the first step after the drivers are switched on (impulses start from zero)
_COLD_ITERATIONS = 2000


def _u(phi):
    return np.array([math.cos(phi), math.sin(phi)])


def _up(phi):
    return np.array([-math.sin(phi), math.cos(phi)])


class PymunkDriver:
    """The 3PRRR as a pymunk space.

    Parameters
    ----------
    robot : pkm_env.Robot
    dt : float [s]
        Engine step; the accuracy is first order in dt (1e-4 s: ~1e-4 relative on efforts).
    iterations : int
        ``space.iterations`` (10 suffice at 1e-4 s thanks to warm starting).
    bias_effort : (6,) array_like [N m x3, N x3], optional
        The known bias of :meth:`drive`; default four times ``params.effort_limit_array`` (efforts up to
        twice the limits can be measured). It must be at least twice the largest |effort| of the motion
        (checked at every step); its size does not change the accuracy.

    """

    def __init__(self, robot, dt: float = 1e-4, iterations: int = 20, bias_effort=None):
        import pymunk  # noqa: F401  (core dependency; imported here to keep pkm_env import light)

        if not (math.isfinite(dt) and dt > 0):
            raise InvalidInputError(f"dt must be a finite number > 0 s, got {dt!r}")
        if int(iterations) < 1:
            raise InvalidInputError(f"iterations must be >= 1, got {iterations!r}")
        self.params = p = robot.params
        self.dt, self.iterations = float(dt), int(iterations)
        self.bias = 4.0 * p.effort_limit_array if bias_effort is None else np.asarray(bias_effort, dtype=float)
        if self.bias.shape != (6,) or not np.all(np.isfinite(self.bias) & (self.bias > 0)):
            raise InvalidInputError(f"bias_effort must be 6 finite values > 0, got {bias_effort!r}")
        self.origins, self.dirs = p.guide_origins, p.guide_directions
        self.normals = np.stack([-self.dirs[:, 1], self.dirs[:, 0]], axis=-1)
        self.c_local = p.h * np.stack([-np.sin(p.gamma_array), np.cos(p.gamma_array)], axis=-1)  # C_i at alpha 0
        self._build()
        self.reset(None)

    # ----------------------------------------------------------------- model
    def _build(self):
        import pymunk

        p = self.params
        space = pymunk.Space()
        space.iterations = self.iterations
        space.gravity = (0.0, 0.0)
        self.space = space
        self.sliders, self.links2, self.links3 = [], [], []
        self.driver_z, self.driver_t, self._driver_joints = [], [], []
        self.platform = pymunk.Body(p.mN, p.IN)
        space.add(self.platform)
        half = 2.0 * p.zeta_max + 1.0
        for i in range(3):
            s = pymunk.Body(p.m1 + p.drive_mass_zeta, math.inf)
            b2 = pymunk.Body(p.m2, p.I2 + p.drive_inertia_theta)
            b3 = pymunk.Body(p.m3, p.I3)
            o, d, n = self.origins[i], self.dirs[i], self.normals[i]
            guide = pymunk.GrooveJoint(space.static_body, s, tuple(o - half * d), tuple(o + half * d), (0.0, 0.0))
            j_a = pymunk.PivotJoint(s, b2, (0.0, 0.0), (-p.s2, 0.0))
            j_b = pymunk.PivotJoint(b2, b3, (p.l2 - p.s2, 0.0), (-p.s3, 0.0))
            j_c = pymunk.PivotJoint(b3, self.platform, (p.l3 - p.s3, 0.0), tuple(self.c_local[i]))
            kz = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            kt = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            dz = pymunk.GrooveJoint(kz, s, tuple(-0.2 * n), tuple(0.2 * n), (0.0, 0.0))
            dt_ = pymunk.GearJoint(kt, b2, 0.0, 1.0)
            space.add(s, b2, b3, kz, kt, guide, j_a, j_b, j_c)
            self.sliders.append(s)
            self.links2.append(b2)
            self.links3.append(b3)
            self.driver_z.append(kz)
            self.driver_t.append(kt)
            self._driver_joints += [dt_, dz]
        self._drivers_on = False

    def _set_drivers(self, on: bool):
        if on and not self._drivers_on:
            self.space.add(*self._driver_joints)
        elif not on and self._drivers_on:
            self.space.remove(*self._driver_joints)
        self._drivers_on = on

    def reset(self, q0, qdot0=None) -> None:
        """Place every body at full coordinates ``q0`` (12,) with rates ``qdot0`` (12,) (default rest).

        ``q0 = None`` places the robot at zeta = 0, X = 0. The space is rebuilt (no warm-start memory).
        """
        if q0 is None:
            q0 = full_coordinates(self.params, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3),
                                  np.zeros(3))[0]
        q0 = np.asarray(q0, dtype=float)
        qd = np.zeros(12) if qdot0 is None else np.asarray(qdot0, dtype=float)
        if q0.shape != (12,) or qd.shape != (12,) or not (np.all(np.isfinite(q0)) and np.all(np.isfinite(qd))):
            raise InvalidInputError(f"q0, qdot0: expected finite arrays of shape (12,), got {q0.shape}, {qd.shape}")
        self._build()
        p = self.params
        for i in range(3):
            z, th, be = q0[3 * i:3 * i + 3]
            zd, thd, bed = qd[3 * i:3 * i + 3]
            A = self.origins[i] + z * self.dirs[i]
            vA = zd * self.dirs[i]
            s, b2, b3 = self.sliders[i], self.links2[i], self.links3[i]
            s.position, s.velocity, s.angle = tuple(A), tuple(vA), 0.0
            b2.position = tuple(A + p.s2 * _u(th))
            b2.velocity = tuple(vA + p.s2 * thd * _up(th))
            b2.angle, b2.angular_velocity = th, thd
            b3.position = tuple(A + p.l2 * _u(th) + p.s3 * _u(be))
            b3.velocity = tuple(vA + p.l2 * thd * _up(th) + p.s3 * bed * _up(be))
            b3.angle, b3.angular_velocity = be, bed
            self.driver_z[i].position, self.driver_z[i].velocity = tuple(A), tuple(vA)
            self.driver_t[i].angle, self.driver_t[i].angular_velocity = th, thd
        self.platform.position, self.platform.velocity = (q0[9], q0[10]), (qd[9], qd[10])
        self.platform.angle, self.platform.angular_velocity = q0[11], qd[11]

    def state(self):
        """The engine's ``(q, qdot)`` (12,) each in the project's full coordinates."""
        q, qd = np.zeros(12), np.zeros(12)
        for i in range(3):
            s, b2, b3 = self.sliders[i], self.links2[i], self.links3[i]
            q[3 * i] = float(np.dot(np.asarray(s.position) - self.origins[i], self.dirs[i]))
            qd[3 * i] = float(np.dot(np.asarray(s.velocity), self.dirs[i]))
            q[3 * i + 1], qd[3 * i + 1] = b2.angle, b2.angular_velocity
            q[3 * i + 2], qd[3 * i + 2] = b3.angle, b3.angular_velocity
        q[9], q[10], q[11] = *self.platform.position, self.platform.angle
        qd[9], qd[10], qd[11] = *self.platform.velocity, self.platform.angular_velocity
        return q, qd

    def _pose(self):
        return np.array([*self.platform.position, self.platform.angle])

    # ----------------------------------------------------------------- modes
    def drive(self, q_path, *, lookahead=None):
        """Prescribe the actuated coordinates along ``q_path`` and measure the efforts.

        Parameters
        ----------
        q_path : (K, 12) array_like
            Full coordinates at ``t_1 .. t_K`` = dt, 2 dt, ... after the current state (only the actuated
            entries are used; theta may be wrapped, it is unwrapped from the current angles; the last step
            extrapolates linearly).

        lookahead : (12,) array_like, optional
            Full coordinates at ``t_{K+1}``, used (instead of the linear extrapolation) for the driver
            velocity of the last step; the engine is not advanced to ``t_{K+1}``. Lets a caller drive a
            motion piece by piece with exact efforts at every piece's last sample.

        Returns
        -------
        efforts : (K, 6) ndarray [N m x3, N x3], Theta order, at ``t_1 .. t_K``
        X : (K, 3) ndarray [m, m, rad], the engine's end-effector pose at the same times

        Raises
        ------
        InvalidInputError
            If an effort reached half the bias: the unsigned impulse passes through zero where the effort
            crosses the bias and the result folds over; the 50 % band catches it within one step.

        """
        q_path = np.asarray(q_path, dtype=float)
        if q_path.ndim != 2 or q_path.shape[1] != 12 or q_path.shape[0] < 1 or not np.all(np.isfinite(q_path)):
            raise InvalidInputError(f"q_path: expected a finite (K, 12) array, got shape {q_path.shape}")
        K = q_path.shape[0]
        if lookahead is not None:
            lookahead = np.asarray(lookahead, dtype=float)
            if lookahead.shape != (12,) or not np.all(np.isfinite(lookahead)):
                raise InvalidInputError(f"lookahead: expected a finite (12,) array, got shape {lookahead.shape}")
            q_path = np.vstack([q_path, lookahead])
        Th = q_path[:, ACTUATED_IDX].copy()
        # the GearJoint compares unwrapped angles: make theta continuous from the bodies' current angles
        current = np.array([b.angle for b in self.links2])
        Th[:, :3] = np.unwrap(np.vstack([current, Th[:, :3]]), axis=0)[1:]
        if lookahead is None:
            Th = np.concatenate([Th, 2 * Th[-1:] - Th[-2:-1] if len(Th) > 1 else Th[-1:]], axis=0)
        cold = not self._drivers_on
        self._set_drivers(True)
        dt, bias = self.dt, self.bias
        dz = self.dirs
        efforts, X = np.zeros((K, 6)), np.zeros((K, 3))
        joints = self._driver_joints                       # [gear_0, groove_0, gear_1, groove_1, ...]
        for k in range(K):
            # accumulated impulses start from zero: converge the first steps hard (warm start does the rest)
            # (ramped down geometrically: an abrupt switch back leaves a one-step transient)
            self.space.iterations = max(self.iterations, int(_COLD_ITERATIONS * 0.8**k)) if cold else self.iterations
            v = (Th[k + 1] - Th[k]) / dt
            start = Th[k] - v * dt
            for i in range(3):
                kt, kz = self.driver_t[i], self.driver_z[i]
                kt.angle, kt.angular_velocity = start[i], v[i]
                kz.position = tuple(self.origins[i] + start[3 + i] * dz[i])
                kz.velocity = tuple(v[3 + i] * dz[i])
                self.links2[i].torque = bias[i]
                self.sliders[i].force = tuple(bias[3 + i] * dz[i])
            self.space.step(dt)
            imp = np.array([joints[2 * i].impulse for i in range(3)] + [joints[2 * i + 1].impulse for i in range(3)])
            if np.any(imp / dt < 0.5 * bias):
                raise InvalidInputError(f"pymunk drive: an effort reached 50 % of bias_effort at step {k}; "
                                        f"pass a larger bias_effort (now {bias.tolist()})")
            efforts[k] = bias - imp / dt
            X[k] = self._pose()
        return efforts, X

    def simulate(self, efforts):
        """Forward dynamics under ``efforts`` (K, 6) [N m x3, N x3] at ``t_1 .. t_K``; returns X (K, 3)."""
        efforts = np.asarray(efforts, dtype=float)
        if efforts.ndim != 2 or efforts.shape[1] != 6 or not np.all(np.isfinite(efforts)):
            raise InvalidInputError(f"efforts: expected a finite (K, 6) array, got shape {efforts.shape}")
        self._set_drivers(False)
        X = np.zeros((efforts.shape[0], 3))
        for k, u in enumerate(efforts):
            for i in range(3):
                self.links2[i].torque = u[i]
                self.sliders[i].force = (u[3 + i] * self.dirs[i, 0], u[3 + i] * self.dirs[i, 1])
            self.space.step(self.dt)
            X[k] = self._pose()
        return X

    def step(self, efforts, moment: float = 0.0) -> None:
        """One engine step under ``efforts`` (6,) [N m x3, N x3] and a moment [N m] on the end-effector.

        For feedback laws: read :meth:`state`, compute the efforts, call this (no input checks: speed).
        """
        self._set_drivers(False)
        for i in range(3):
            self.links2[i].torque = efforts[i]
            self.sliders[i].force = (efforts[3 + i] * self.dirs[i, 0], efforts[3 + i] * self.dirs[i, 1])
        self.platform.torque = moment
        self.space.step(self.dt)

    def loop_residual(self) -> float:
        """[m] the largest loop-closure error of the engine's current state."""
        return float(np.max(np.abs(constraints(self.params, self.state()[0]))))
