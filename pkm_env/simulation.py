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
    solve failed, the projection did not converge or the state became non-finite; stops) or
    ``"stroke_limit"`` (|zeta_i| > zeta_max for the first time; recorded, the simulation goes on).
    """

    t: float        #: [s] time of the last good sample when it happened
    kind: str
    message: str


STOPPING_EVENTS = ("singularity", "serial_singularity", "solver_failure")
#: [m] a step whose projected state still has |g| above this is refused (solver_failure)
_PROJECTION_FAIL = 1e-10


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

    Builds the same ``M``, ``G``, ``b`` as :mod:`pkm_env.dynamics` (a test compares them) from one
    ``sin``/``cos`` call over every angle of a state and precomputed index arrays, because the integrator
    calls it four times per step. ``trig(q)`` returns that pair; the other methods take it.
    """

    def __init__(self, params: RobotParams):
        p = self.params = params
        self.c_zt = p.m2 * p.s2 + p.m3 * p.l2
        self.c_zb = p.m3 * p.s3
        self.c_tb = p.m3 * p.l2 * p.s3
        self.gamma = p.gamma_array
        self.ug = p.guide_directions
        self.origins = p.guide_origins
        K0 = np.zeros((18, 18))
        for i in range(3):
            z, t, b = 3 * i, 3 * i + 1, 3 * i + 2
            K0[z, z] = p.m1 + p.m2 + p.m3 + p.drive_mass_zeta
            K0[t, t] = p.m2 * p.s2**2 + p.I2 + p.m3 * p.l2**2 + p.drive_inertia_theta
            K0[b, b] = p.m3 * p.s3**2 + p.I3
            for r in (2 * i, 2 * i + 1):           # constant entries of G (zeta and x, y columns) and G^T
                K0[12 + r, z] = K0[z, 12 + r] = self.ug[i, r - 2 * i]
            K0[12 + 2 * i, 9] = K0[9, 12 + 2 * i] = -1.0
            K0[12 + 2 * i + 1, 10] = K0[10, 12 + 2 * i + 1] = -1.0
        K0[9, 9] = K0[10, 10] = p.mN
        K0[11, 11] = p.IN
        self.K0 = K0
        z, t, b = np.arange(3) * 3, np.arange(3) * 3 + 1, np.arange(3) * 3 + 2
        mr, mc = np.concatenate([z, z, t]), np.concatenate([t, b, b])        # m_zt, m_zb, m_tb
        rx, ry = 12 + np.arange(3) * 2, 13 + np.arange(3) * 2
        al = np.full(3, 11)
        gr = np.concatenate([rx, ry, rx, ry, rx, ry])
        gc = np.concatenate([t, t, b, b, al, al])
        self._flat = np.concatenate([mr, mc, gr, gc]) * 18 + np.concatenate([mc, mr, gc, gr])
        self.K0_flat = K0.ravel().copy()
        # entries of K that vary, as coefficient * (sin or cos of one angle): index into concat(s, c)
        sel = np.concatenate([9 + np.arange(3), 12 + np.arange(3), 18 + 15 + np.arange(3)])      # m_zt, m_zb, m_tb
        coef = np.concatenate([np.full(3, self.c_zt), np.full(3, self.c_zb), np.full(3, self.c_tb)])
        gsel = np.concatenate([np.arange(3), 18 + np.arange(3), 3 + np.arange(3), 21 + np.arange(3),
                               18 + 6 + np.arange(3), 6 + np.arange(3)])
        gcoef = np.repeat([-p.l2, p.l2, -p.l3, p.l3, p.h, p.h], 3)
        self._sel = np.concatenate([sel, sel, gsel, gsel])
        self._coef = np.concatenate([coef, coef, gcoef, gcoef])
        self.fc = np.asarray(p.friction_coulomb)
        self.fv = np.asarray(p.friction_viscous)
        self.has_friction = bool(np.any(self.fc) or np.any(self.fv))
        self._lapack_solve = _lapack_solver()

    def trig(self, q: np.ndarray):
        """Sines and cosines ``(s, c)``, (18,) each, of every angle the terms need.

        The angles are ``[theta, beta, alpha + gamma, gamma - theta, gamma - beta, theta - beta]``, three each.
        """
        th, be = q[1:9:3], q[2:9:3]
        a = np.concatenate((th, be, q[11] + self.gamma, self.gamma - th, self.gamma - be, th - be))
        return np.sin(a), np.cos(a)

    def saddle_matrix(self, sc) -> np.ndarray:
        """``K = [[M, G^T], [G, 0]]`` (18, 18); ``K[:12, :12]`` is M, ``K[12:, :12]`` is G."""
        K = self.K0_flat.copy()
        K[self._flat] = self._coef * np.concatenate(sc)[self._sel]
        return K.reshape(18, 18)

    def mass_and_jacobian(self, q: np.ndarray):
        """``M`` (12, 12), ``G`` (6, 12) and the saddle-point matrix ``K`` (18, 18) at q."""
        K = self.saddle_matrix(self.trig(q))
        return K[:12, :12].copy(), K[12:, :12].copy(), K

    def constraints(self, q: np.ndarray, sc=None) -> np.ndarray:
        """g(q) (6,) [m], ordered ``[g1x, g1y, g2x, ...]``."""
        s, c = self.trig(q) if sc is None else sc
        p = self.params
        A = self.origins + q[0:9:3, None] * self.ug
        g = np.empty(6)
        g[0::2] = A[:, 0] + p.l2 * c[0:3] + p.l3 * c[3:6] - q[9] + p.h * s[6:9]
        g[1::2] = A[:, 1] + p.l2 * s[0:3] + p.l3 * s[3:6] - q[10] - p.h * c[6:9]
        return g

    def rhs(self, sc, qdot: np.ndarray, efforts: np.ndarray, wrench: np.ndarray) -> np.ndarray:
        """Right-hand side ``[tau_gen - b; -Gdot qdot]`` (18,)."""
        s, c = sc
        p = self.params
        td, bd, ad = qdot[1:9:3], qdot[2:9:3], qdot[11]
        td2, bd2, ad2 = td * td, bd * bd, ad * ad
        f = np.zeros(18)
        # -b of eq. (17), as dynamics._chain_bias
        f[0:9:3] = self.c_zt * td2 * c[9:12] + self.c_zb * bd2 * c[12:15]
        f[1:9:3] = -self.c_tb * bd2 * s[15:18]
        f[2:9:3] = self.c_tb * td2 * s[15:18]
        tau = efforts
        if self.has_friction:
            Thd = qdot[ACTUATED_IDX]
            tau = efforts - (self.fc * np.sign(Thd) + self.fv * Thd)
        f[ACTUATED_IDX] += tau
        f[9:12] = wrench
        # -Gdot qdot = l2 td^2 u(th) + l3 bd^2 u(be) - h ad^2 u'(ag)
        f[12:18:2] = p.l2 * td2 * c[0:3] + p.l3 * bd2 * c[3:6] + p.h * ad2 * s[6:9]
        f[13:18:2] = p.l2 * td2 * s[0:3] + p.l3 * bd2 * s[3:6] - p.h * ad2 * c[6:9]
        return f

    def solve(self, K: np.ndarray, f: np.ndarray) -> np.ndarray:
        """Solve ``K x = f``; raises ``numpy.linalg.LinAlgError`` if K is singular."""
        return self._lapack_solve(K, f)

    def accelerations(self, q, qdot, efforts, wrench, K=None, sc=None):
        """``qddot`` (12,) and ``lambda`` (6,) from the saddle-point system."""
        sc = self.trig(q) if sc is None else sc
        K = self.saddle_matrix(sc) if K is None else K
        sol = self.solve(K, self.rhs(sc, qdot, efforts, wrench))
        return sol[:12], sol[12:]

    def rigidity_bound(self, sc):
        """``(lower bound of kappa_inv, det(A_hat), min_i |sin(beta_i - theta_i)|)`` from the trig pair.

        ``kappa_inv = s3/s1 >= |det| / s1^3 >= |det| / |A_hat|_F^3`` (cheap; exact value: :meth:`rigidity`).
        """
        s, c = sc
        l3 = self.params.l3
        a0, a1, a2 = (l3 * c[3:6]).tolist()
        b0, b1, b2 = (l3 * s[3:6]).tolist()
        e0, e1, e2 = (-l3 * (c[3:6] * c[6:9] + s[3:6] * s[6:9])).tolist()   # -l3 cos(beta - gamma - alpha)
        det = a0 * (b1 * e2 - b2 * e1) - b0 * (a1 * e2 - a2 * e1) + e0 * (a1 * b2 - a2 * b1)
        fro2 = a0 * a0 + a1 * a1 + a2 * a2 + b0 * b0 + b1 * b1 + b2 * b2 + e0 * e0 + e1 * e1 + e2 * e2
        return abs(det) / fro2**1.5, det, float(np.min(np.abs(s[15:18])))

    def rigidity(self, q: np.ndarray):
        """``(kappa_inv, det(A_hat), min_i |sin(beta_i - theta_i)|)`` at q (exact, by SVD)."""
        s, c = self.trig(q)
        l3 = self.params.l3
        A_hat = np.stack([l3 * c[3:6], l3 * s[3:6], -l3 * (c[3:6] * c[6:9] + s[3:6] * s[6:9])], axis=-1)
        sv = np.linalg.svd(A_hat, compute_uv=False)
        return sv[-1] / sv[0], np.linalg.det(A_hat), float(np.min(np.abs(s[15:18])))

    def project(self, q: np.ndarray, qdot: np.ndarray, tol: float = 1e-13, max_iter: int = 6):
        """Project ``q`` onto g = 0 (Gauss-Newton, min-norm) and ``qdot`` onto G qdot = 0 (M-weighted).

        Returns ``(q, qdot, K, sc, |g|)``: K and the trig pair at the projected q, and the final residual norm.
        """
        q = q.copy()
        sc = self.trig(q)
        g = self.constraints(q, sc)
        for _ in range(max_iter):
            if np.max(np.abs(g)) < tol:
                break
            G = self.saddle_matrix(sc)[12:, :12]
            q -= G.T @ self.solve(G @ G.T, g)
            sc = self.trig(q)
            g = self.constraints(q, sc)
        K = self.saddle_matrix(sc)
        r = np.zeros(18)
        r[12:] = -(K[12:, :12] @ qdot)
        qdot = qdot + self.solve(K, r)[:12]
        return q, qdot, K, sc, float(np.sqrt(g @ g))


def _lapack_solver():
    """``solve(A, b)`` by LAPACK ``dgesv`` without numpy.linalg's per-call overhead."""
    from scipy.linalg import lapack

    dgesv = lapack.dgesv

    def solve(A, b):
        _, _, x, info = dgesv(A, b)
        if info != 0:
            raise np.linalg.LinAlgError(f"singular matrix (dgesv info {info})")
        return x

    return solve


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
    out_e, out_T, out_r = np.zeros((n, 6)), np.zeros(n), np.zeros(n)
    events: list[SimulationEvent] = []
    zeta_max = sd.params.zeta_max
    stroke_flagged = False

    def deriv(tt, qq, qqd, K=None, sc=None):
        sc = sd.trig(qq) if sc is None else sc
        K = sd.saddle_matrix(sc) if K is None else K
        e = np.asarray(efforts(tt, qq, qqd), dtype=float)
        return sd.solve(K, sd.rhs(sc, qqd, e, np.asarray(wfn(tt, qq, qqd), dtype=float)))[:12]

    q, qd, K, sc, res = sd.project(q, qd)
    for name, fn in (("efforts", efforts), ("wrench", wfn)):
        v = np.asarray(fn(t[0], q, qd), dtype=float)
        if v.shape != ((6,) if name == "efforts" else (3,)):
            raise InvalidInputError(f"{name}(t, q, qdot) must return shape {(6,) if name == 'efforts' else (3,)}, "
                                    f"got {v.shape}")
    _, det0, _ = sd.rigidity_bound(sc)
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
                    a1 = deriv(tt, q, qd, K, sc)
                    q2, qd2 = q + 0.5 * h * qd, qd + 0.5 * h * a1
                    a2 = deriv(tt + 0.5 * h, q2, qd2)
                    q3, qd3 = q + 0.5 * h * qd2, qd + 0.5 * h * a2
                    a3 = deriv(tt + 0.5 * h, q3, qd3)
                    q4, qd4 = q + h * qd3, qd + h * a3
                    a4 = deriv(tt + h, q4, qd4)
                    q_new = q + h / 6.0 * (qd + 2 * qd2 + 2 * qd3 + qd4)
                    qd_new = qd + h / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
                    if not (np.all(np.isfinite(q_new)) and np.all(np.isfinite(qd_new))):
                        raise np.linalg.LinAlgError("non-finite state")
                    q_new, qd_new, K_new, sc_new, res_new = sd.project(q_new, qd_new)
                    if not (np.all(np.isfinite(q_new)) and np.all(np.isfinite(qd_new))):
                        raise np.linalg.LinAlgError("non-finite state after projection")
                    if res_new > _PROJECTION_FAIL:
                        raise np.linalg.LinAlgError(f"the position projection did not converge (|g| = {res_new:.1e} m)")
                    bound, det1, ser = sd.rigidity_bound(sc_new)
                    kappa = bound if bound >= singular_tol else sd.rigidity(q_new)[0]
                    if kappa < singular_tol or np.sign(det1) != np.sign(det0):
                        stop = SimulationEvent(float(tt), "singularity",
                                               f"type II singularity: kappa_inv = {kappa:.2e}, det(A_hat) "
                                               f"{det0:+.2e} -> {det1:+.2e}")
                        break
                    if ser < 1e-6:
                        stop = SimulationEvent(float(tt), "serial_singularity",
                                               f"serial singularity: min |sin(beta_i - theta_i)| = {ser:.2e}")
                        break
                    q, qd, K, sc, res, det0 = q_new, qd_new, K_new, sc_new, res_new, det1
                    tt = t[k - 1] + (j + 1) * h
            except np.linalg.LinAlgError as exc:
                stop = SimulationEvent(float(tt), "solver_failure", f"solver failure: {exc}")
            if stop is not None:
                events.append(stop)
                break
        e = np.asarray(efforts(t[k], q, qd), dtype=float)
        if not np.all(np.isfinite(e)):
            stop = SimulationEvent(float(t[k]), "solver_failure", f"efforts(t, q, qdot) returned {e.tolist()}")
            events.append(stop)
            break
        out_q[k], out_qd[k], out_e[k] = q, qd, e
        out_T[k] = 0.5 * qd @ (K[:12, :12] @ qd)
        out_r[k] = res
        k_last = k
        if not stroke_flagged and np.any(np.abs(q[0:9:3]) > zeta_max):
            stroke_flagged = True
            events.append(SimulationEvent(float(t[k]), "stroke_limit",
                                          f"|zeta| = {np.max(np.abs(q[0:9:3])):.4f} m > zeta_max = {zeta_max} m"))
    s = slice(0, k_last + 1)
    return Trajectory(t[s].copy(), out_q[s], out_qd[s], out_e[s], out_T[s], out_r[s], _rigidity_of(sd, out_q[s]),
                      tuple(events), stop is None)


def _rigidity_of(sd: StateDynamics, q: np.ndarray) -> np.ndarray:
    """kappa_inv (K,) of every sample, one batched SVD."""
    l3, be, ag = sd.params.l3, q[:, 2:9:3], q[:, 11:12] + sd.gamma
    A_hat = np.stack([l3 * np.cos(be), l3 * np.sin(be), -l3 * np.cos(be - ag)], axis=-1)
    sv = np.linalg.svd(A_hat, compute_uv=False)
    return sv[:, -1] / sv[:, 0]
