"""Forward dynamics of the constrained 3PRRR (paper eq. 19, SPEC section 4): index reduction + projection.

Method. The index-3 DAE ``M qddot + b + G^T lambda = tau_gen``, ``g(q) = 0`` is differentiated twice
(index 1): each evaluation solves the 18x18 saddle-point system

    [[M, G^T], [G, 0]] [qddot; lambda] = [tau_gen - b; -Gdot qdot]

(``Gdot qdot`` from the chain kinematics), the 24 states ``(q, qdot)`` are advanced by a fixed-step
classical Runge-Kutta scheme (RK4), and after every step the state is projected back onto the
manifold: ``q`` by Gauss-Newton ``dq = -G^T (G G^T)^-1 g`` (minimum-norm, well conditioned even at a
type II singularity, where ``G`` keeps full rank), ``qdot`` by the mass-weighted projection onto
``G qdot = 0`` (one more saddle-point solve; it changes the kinetic energy only to second order in the
drift). Why not the paper's BDF on the index-3 system: BDF needs a Newton solve with an 18x18 Jacobian
per step and is first/second order for the multipliers, while the motions here are smooth and
non-stiff at the controller's bandwidth (10 Hz, see :mod:`pkm_env.control`); explicit RK4 at 1 ms is
4th order, cheap (four linear solves per step) and, with projection, keeps ``|g| < 1e-12 m``.
See ``docs/simulation.md`` for the measured accuracy.

Singularities. The full-coordinate DAE stays regular at a type II singularity, but the actuators lose
control of the platform there, so the simulation stops when ``kappa_inv`` falls below
``singular_tol``, when ``det(A_hat)`` changes sign between two steps, at a serial singularity, or when a
solve fails / produces a non-finite state. The partial trajectory is kept; ``Trajectory.completed`` is
False and ``Trajectory.events`` says why. No NaN is ever returned.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, NamedTuple

import numpy as np

from ._validation import as_batch
from .dynamics import ACTUATED_IDX, X_IDX
from .errors import InvalidInputError
from .params import RobotParams

__all__ = ["SimulationEvent", "Trajectory", "StateDynamics", "consistent_state", "forward_dynamics"]

EffortFn = Callable[[float, np.ndarray, np.ndarray], np.ndarray]


class SimulationEvent(NamedTuple):
    """Something that happened during a simulation.

    ``kind`` is ``"singularity"`` (kappa_inv below the threshold or det(A_hat) changed sign; stops),
    ``"serial_singularity"`` (a chain fully stretched or folded; stops), ``"solver_failure"`` (a linear
    solve failed or the state became non-finite; stops) or ``"stroke_limit"`` (|zeta_i| > zeta_max for
    the first time; recorded, the simulation goes on).
    """

    t: float        #: [s] time of the last good sample when it happened
    kind: str
    message: str


STOPPING_EVENTS = ("singularity", "serial_singularity", "solver_failure")


@dataclass(frozen=True)
class Trajectory:
    """A simulated motion, sampled at the requested output times (possibly cut short by an event).

    Attributes
    ----------
    t : (K,) [s]
    q, qdot : (K, 12) full coordinates and their rates (SPEC section 1 order)
    efforts : (K, 6) [N m x3, N x3] actuator efforts applied at each sample, Theta order
    kinetic_energy : (K,) [J]
    residual : (K,) [m] Euclidean norm of the loop closure ``g(q)``
    rigidity : (K,) kappa_inv of SPEC section 2
    events : tuple of SimulationEvent
    completed : bool, False when a stopping event ended the run before ``t[-1]`` of the request

    """

    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    efforts: np.ndarray
    kinetic_energy: np.ndarray
    residual: np.ndarray
    rigidity: np.ndarray
    events: tuple
    completed: bool

    @property
    def X(self) -> np.ndarray:
        """(K, 3) [m, m, rad] end-effector pose."""
        return self.q[:, X_IDX]

    @property
    def Xdot(self) -> np.ndarray:
        """(K, 3) [m/s, m/s, rad/s] end-effector velocity."""
        return self.qdot[:, X_IDX]

    @property
    def Theta(self) -> np.ndarray:
        """(K, 6) [rad x3, m x3] actuator positions in Theta order."""
        return self.q[:, ACTUATED_IDX]

    @property
    def Theta_dot(self) -> np.ndarray:
        """(K, 6) [rad/s x3, m/s x3] actuator rates in Theta order."""
        return self.qdot[:, ACTUATED_IDX]

    @property
    def message(self) -> str:
        """One line: 'completed' or the stopping event."""
        stops = [e for e in self.events if e.kind in STOPPING_EVENTS]
        return "completed" if self.completed else f"stopped at t = {stops[-1].t:.4f} s: {stops[-1].message}"


class StateDynamics:
    """Fast single-state evaluation of the saddle-point system (no batch axes, no input checks).

    Builds the same ``M``, ``G``, ``b`` as :mod:`pkm_env.dynamics` (a test compares them) with
    precomputed index arrays, because the integrator calls it four times per step.
    """

    def __init__(self, params: RobotParams):
        p = self.params = params
        self.c_zt = p.m2 * p.s2 + p.m3 * p.l2
        self.c_zb = p.m3 * p.s3
        self.c_tb = p.m3 * p.l2 * p.s3
        self.gamma = p.gamma_array
        self.ug = p.guide_directions
        self.origins = p.guide_origins
        M0 = np.zeros((12, 12))
        for i in range(3):
            z, t, b = 3 * i, 3 * i + 1, 3 * i + 2
            M0[z, z] = p.m1 + p.m2 + p.m3 + p.drive_mass_zeta
            M0[t, t] = p.m2 * p.s2**2 + p.I2 + p.m3 * p.l2**2 + p.drive_inertia_theta
            M0[b, b] = p.m3 * p.s3**2 + p.I3
        M0[9, 9] = M0[10, 10] = p.mN
        M0[11, 11] = p.IN
        self.M0 = M0
        z, t, b = np.arange(3) * 3, np.arange(3) * 3 + 1, np.arange(3) * 3 + 2
        self._mr = np.concatenate([z, t, z, b, t, b])   # off-diagonal rows: zt, tz, zb, bz, tb, bt
        self._mc = np.concatenate([t, z, b, z, b, t])
        G0 = np.zeros((6, 12))
        for i in range(3):
            G0[2 * i:2 * i + 2, 3 * i] = self.ug[i]
            G0[2 * i, 9] = G0[2 * i + 1, 10] = -1.0
        self.G0 = G0
        rx, ry = np.arange(3) * 2, np.arange(3) * 2 + 1
        self._gr = np.concatenate([rx, ry, rx, ry, rx, ry])
        self._gc = np.concatenate([t, t, b, b, np.full(3, 11), np.full(3, 11)])
        self.K = np.zeros((18, 18))
        self.fc = np.asarray(p.friction_coulomb)
        self.fv = np.asarray(p.friction_viscous)
        self.has_friction = bool(np.any(self.fc) or np.any(self.fv))

    def constraints(self, q: np.ndarray) -> np.ndarray:
        """g(q) (6,) [m]."""
        th, be, ag = q[1:9:3], q[2:9:3], q[11] + self.gamma
        A = self.origins + q[0:9:3, None] * self.ug
        gx = A[:, 0] + self.params.l2 * np.cos(th) + self.params.l3 * np.cos(be) - q[9] + self.params.h * np.sin(ag)
        gy = A[:, 1] + self.params.l2 * np.sin(th) + self.params.l3 * np.sin(be) - q[10] - self.params.h * np.cos(ag)
        return np.stack([gx, gy], axis=-1).ravel()

    def mass_and_jacobian(self, q: np.ndarray):
        """``M`` (12, 12), ``G`` (6, 12) and the saddle-point matrix ``K`` (18, 18) at q."""
        p = self.params
        th, be, ag = q[1:9:3], q[2:9:3], q[11] + self.gamma
        M = self.M0.copy()
        m_zt = self.c_zt * np.sin(self.gamma - th)
        m_zb = self.c_zb * np.sin(self.gamma - be)
        m_tb = self.c_tb * np.cos(th - be)
        M[self._mr, self._mc] = np.concatenate([m_zt, m_zt, m_zb, m_zb, m_tb, m_tb])
        G = self.G0.copy()
        G[self._gr, self._gc] = np.concatenate([-p.l2 * np.sin(th), p.l2 * np.cos(th), -p.l3 * np.sin(be),
                                                p.l3 * np.cos(be), p.h * np.cos(ag), p.h * np.sin(ag)])
        K = np.zeros((18, 18))
        K[:12, :12] = M
        K[:12, 12:] = G.T
        K[12:, :12] = G
        return M, G, K

    def rhs(self, q: np.ndarray, qdot: np.ndarray, efforts: np.ndarray, wrench: np.ndarray) -> np.ndarray:
        """Right-hand side ``[tau_gen - b; -Gdot qdot]`` (18,)."""
        p = self.params
        th, be, ag = q[1:9:3], q[2:9:3], q[11] + self.gamma
        td, bd, ad = qdot[1:9:3], qdot[2:9:3], qdot[11]
        td2, bd2 = td * td, bd * bd
        ct, st, cb, sb = np.cos(th), np.sin(th), np.cos(be), np.sin(be)
        f = np.zeros(18)
        # b of eq. (17), as dynamics._chain_bias
        f[0:9:3] = self.c_zt * td2 * np.cos(th - self.gamma) + self.c_zb * bd2 * np.cos(be - self.gamma)
        f[1:9:3] = self.c_tb * bd2 * np.sin(be - th)
        f[2:9:3] = self.c_tb * td2 * np.sin(th - be)
        tau = efforts
        if self.has_friction:
            Thd = qdot[ACTUATED_IDX]
            tau = efforts - (self.fc * np.sign(Thd) + self.fv * Thd)
        f[ACTUATED_IDX] += tau
        f[9:12] = wrench
        # -Gdot qdot = l2 td^2 u(th) + l3 bd^2 u(be) - h ad^2 u'(ag)
        f[12:18:2] = p.l2 * td2 * ct + p.l3 * bd2 * cb + p.h * ad * ad * np.sin(ag)
        f[13:18:2] = p.l2 * td2 * st + p.l3 * bd2 * sb - p.h * ad * ad * np.cos(ag)
        return f

    def accelerations(self, q, qdot, efforts, wrench, K=None):
        """``qddot`` (12,) and ``lambda`` (6,) from the saddle-point system."""
        if K is None:
            K = self.mass_and_jacobian(q)[2]
        sol = np.linalg.solve(K, self.rhs(q, qdot, efforts, wrench))
        return sol[:12], sol[12:]

    def rigidity(self, q: np.ndarray):
        """``(kappa_inv, det(A_hat), min_i |sin(beta_i - theta_i)|)`` at q."""
        p = self.params
        th, be = q[1:9:3], q[2:9:3]
        A_hat = np.stack([p.l3 * np.cos(be), p.l3 * np.sin(be), -p.l3 * np.cos(be - self.gamma - q[11])], axis=-1)
        s = np.linalg.svd(A_hat, compute_uv=False)
        return s[-1] / s[0], np.linalg.det(A_hat), float(np.min(np.abs(np.sin(be - th))))

    def project(self, q: np.ndarray, qdot: np.ndarray, tol: float = 1e-13, max_iter: int = 6):
        """Project ``q`` onto g = 0 (Gauss-Newton, min-norm) and ``qdot`` onto G qdot = 0 (M-weighted).

        Returns ``(q, qdot, K)`` with K the saddle-point matrix at the projected q.
        """
        q = q.copy()
        for _ in range(max_iter):
            g = self.constraints(q)
            if np.max(np.abs(g)) < tol:
                break
            _, G, _ = self.mass_and_jacobian(q)
            q -= G.T @ np.linalg.solve(G @ G.T, g)
        _, G, K = self.mass_and_jacobian(q)
        r = np.zeros(18)
        r[12:] = -(G @ qdot)
        qdot = qdot + np.linalg.solve(K, r)[:12]
        return q, qdot, K


def consistent_state(params: RobotParams, X, zeta, Xdot=None, zetadot=None):
    """Full coordinates ``(q0, qdot0)`` (12,) each that satisfy g = 0 and G qdot = 0.

    X : (3,) [m, m, rad]; zeta : (3,) [m]; Xdot : (3,) [m/s, m/s, rad/s] (default 0); zetadot : (3,) [m/s].
    Raises :class:`UnreachableError` if the pose cannot be reached with this zeta.
    """
    from .kinematics import full_coordinates

    X = as_batch("X", X, (3,))
    zeta = as_batch("zeta", zeta, (3,))
    Xdot = np.zeros(3) if Xdot is None else as_batch("Xdot", Xdot, (3,))
    zetadot = np.zeros(3) if zetadot is None else as_batch("zetadot", zetadot, (3,))
    for name, v in [("X", X), ("zeta", zeta), ("Xdot", Xdot), ("zetadot", zetadot)]:
        if v.shape != (3,):
            raise InvalidInputError(f"{name}: expected shape (3,) for one state, got {v.shape}")
    q, qd, _ = full_coordinates(params, X, Xdot, np.zeros(3), zeta, zetadot, np.zeros(3))
    return q, qd


def _wrench_fn(wrench):
    if wrench is None:
        zero = np.zeros(3)
        return lambda t, q, qd: zero
    if callable(wrench):
        return wrench
    w = as_batch("wrench", wrench, (3,))
    if w.shape != (3,):
        raise InvalidInputError(f"wrench: expected shape (3,) or a callable, got {w.shape}")
    return lambda t, q, qd: w


def forward_dynamics(params: RobotParams, t, q0, qdot0, efforts: EffortFn, wrench=None, *,
                     max_step: float = 1e-3, singular_tol: float = 1e-3) -> Trajectory:
    """Integrate the constrained equations of motion under given efforts (RK4 + projection).

    Parameters
    ----------
    params : RobotParams
    t : (K,) array_like [s]
        Increasing output times; the state at ``t[0]`` is ``(q0, qdot0)``.
    q0, qdot0 : (12,) array_like
        Initial full coordinates and rates; projected onto g = 0 and G qdot = 0 first (use
        :func:`consistent_state`).
    efforts : callable ``efforts(t, q, qdot) -> (6,)`` [N m x3, N x3], Theta order
        Evaluated at every Runge-Kutta stage (a feedback law may use the state).
    wrench : None, (3,) array_like [N, N, N m], or callable ``wrench(t, q, qdot) -> (3,)``
        External force and moment on the end-effector.
    max_step : float [s]
        Largest RK4 step; each output interval is split into equal steps no longer than this.
    singular_tol : float
        The run stops when ``kappa_inv`` falls below this (see the module docstring).

    Returns
    -------
    Trajectory

    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise InvalidInputError(f"t: expected an increasing 1-D array of >= 2 finite times, got shape {t.shape}")
    if not (math.isfinite(max_step) and max_step > 0):
        raise InvalidInputError(f"max_step must be a finite number > 0 s, got {max_step!r}")
    if not (0 <= singular_tol < 1):
        raise InvalidInputError(f"singular_tol must lie in [0, 1), got {singular_tol!r}")
    q = as_batch("q0", q0, (12,)).copy()
    qd = as_batch("qdot0", qdot0, (12,)).copy()
    if q.shape != (12,) or qd.shape != (12,):
        raise InvalidInputError(f"q0, qdot0: expected shape (12,), got {q.shape} and {qd.shape}")
    sd = StateDynamics(params)
    wfn = _wrench_fn(wrench)
    return _integrate(sd, t, q, qd, efforts, wfn, max_step, singular_tol)


def _integrate(sd: StateDynamics, t, q, qd, efforts, wfn, max_step, singular_tol) -> Trajectory:
    """The RK4 + projection loop behind :func:`forward_dynamics` (inputs already validated)."""
    n = t.size
    out_q, out_qd = np.zeros((n, 12)), np.zeros((n, 12))
    out_e, out_T, out_r, out_k = np.zeros((n, 6)), np.zeros(n), np.zeros(n), np.zeros(n)
    events: list[SimulationEvent] = []
    zeta_max = sd.params.zeta_max
    stroke_flagged = False

    def deriv(tt, qq, qqd, K=None):
        e = np.asarray(efforts(tt, qq, qqd), dtype=float)
        qdd, _ = sd.accelerations(qq, qqd, e, np.asarray(wfn(tt, qq, qqd), dtype=float), K)
        return qdd, e

    q, qd, K = sd.project(q, qd)
    kappa, det0, ser = sd.rigidity(q)
    k_last = 0
    stop = None
    for k in range(n):
        if k > 0:
            h_out = t[k] - t[k - 1]
            m = max(1, int(math.ceil(h_out / max_step - 1e-9)))
            h = h_out / m
            tt = t[k - 1]
            try:
                for j in range(m):
                    a1, _ = deriv(tt, q, qd, K)
                    q2, qd2 = q + 0.5 * h * qd, qd + 0.5 * h * a1
                    a2, _ = deriv(tt + 0.5 * h, q2, qd2)
                    q3, qd3 = q + 0.5 * h * qd2, qd + 0.5 * h * a2
                    a3, _ = deriv(tt + 0.5 * h, q3, qd3)
                    q4, qd4 = q + h * qd3, qd + h * a3
                    a4, _ = deriv(tt + h, q4, qd4)
                    q_new = q + h / 6.0 * (qd + 2 * qd2 + 2 * qd3 + qd4)
                    qd_new = qd + h / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
                    if not (np.all(np.isfinite(q_new)) and np.all(np.isfinite(qd_new))):
                        raise np.linalg.LinAlgError("non-finite state")
                    q_new, qd_new, K_new = sd.project(q_new, qd_new)
                    kappa, det1, ser = sd.rigidity(q_new)
                    if not (np.all(np.isfinite(q_new)) and np.all(np.isfinite(qd_new))):
                        raise np.linalg.LinAlgError("non-finite state after projection")
                    if kappa < singular_tol or np.sign(det1) != np.sign(det0):
                        stop = SimulationEvent(float(tt), "singularity",
                                               f"type II singularity: kappa_inv = {kappa:.2e}, det(A_hat) "
                                               f"{det0:+.2e} -> {det1:+.2e}")
                        break
                    if ser < 1e-6:
                        stop = SimulationEvent(float(tt), "serial_singularity",
                                               f"serial singularity: min |sin(beta_i - theta_i)| = {ser:.2e}")
                        break
                    q, qd, K, det0 = q_new, qd_new, K_new, det1
                    tt = t[k - 1] + (j + 1) * h
            except np.linalg.LinAlgError as exc:
                stop = SimulationEvent(float(tt), "solver_failure", f"linear solve failed: {exc}")
            if stop is not None:
                events.append(stop)
                break
        e = np.asarray(efforts(t[k], q, qd), dtype=float)
        out_q[k], out_qd[k], out_e[k] = q, qd, e
        out_T[k] = 0.5 * qd @ (K[:12, :12] @ qd)
        out_r[k] = np.linalg.norm(sd.constraints(q))
        out_k[k] = kappa
        k_last = k
        if not stroke_flagged and np.any(np.abs(q[0:9:3]) > zeta_max):
            stroke_flagged = True
            events.append(SimulationEvent(float(t[k]), "stroke_limit",
                                          f"|zeta| = {np.max(np.abs(q[0:9:3])):.4f} m > zeta_max = {zeta_max} m"))
    s = slice(0, k_last + 1)
    return Trajectory(t[s].copy(), out_q[s], out_qd[s], out_e[s], out_T[s], out_r[s], out_k[s],
                      tuple(events), stop is None)
