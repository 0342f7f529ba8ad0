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

from ._state_dynamics import StateDynamics
from ._validation import as_batch
from .dynamics import ACTUATED_IDX, BETA_IDX, X_IDX
from .errors import InvalidInputError
from .evaluator import kappa_det
from .kinematics import full_coordinates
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


def consistent_state(params: RobotParams, X, zeta, Xdot=None, zetadot=None):
    """Full coordinates ``(q0, qdot0)`` (12,) each that satisfy g = 0 and G qdot = 0.

    X : (3,) [m, m, rad]; zeta : (3,) [m]; Xdot : (3,) [m/s, m/s, rad/s] (default 0); zetadot : (3,) [m/s].
    Raises :class:`UnreachableError` if the pose cannot be reached with this zeta.
    """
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
    """kappa_inv (K,) of every sample (:func:`pkm_env.evaluator.kappa_det`, batched)."""
    return kappa_det(sd.params, q[:, X_IDX], q[:, BETA_IDX])[0]
