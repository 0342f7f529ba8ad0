"""Global optimisation by DDP / iLQR (paper section 4.3; Tassa, Erez and Todorov 2012).

State ``x = (zeta, zetadot)`` (6,), control ``u = zetaddot`` (3,) held over each interval (exact
double integrator, so iLQR equals DDP here: no second derivatives of the dynamics). The cost tracks the
high-gain IKR reference ``zeta_r`` while penalising accelerations (the paper):

``J = sum_k dt_k (w_track |zeta_k - zeta_r,k|^2 + w_acc |u_k|^2) + w_terminal |zeta_N - zeta_r,N|^2
      + w_terminal_speed |zetadot_N|^2``

and, for ``ddp-effort``, penalties ``dt_k w_effort sum_j max(|tau_j| / limit_j - rho, 0)^2`` on the
efforts of inverse dynamics, plus the same dead-zone squares on zeta speed and stroke
(:class:`StageModel`, Crocoddyl-style: constants in the model, buffers in :meth:`StageModel.create_data`,
``calc`` / ``calc_diff``). The stage model is vectorised over the horizon.

Solver (:func:`solve`): Tassa's regularisation ``Quu + mu * s I`` with ``s`` the scale of ``Luu`` (unit
free) and the adaptive ``mu`` schedule, a backtracking line search accepting an actual/expected
decrease ratio above 0.1, and a unit-free stop on the expected decrease relative to the cost.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ._common import efforts_along
from .ikr import phi

__all__ = ["StageModel", "StageData", "solve", "rollout", "DDPResult"]


@dataclass
class StageData:
    """Buffers of one evaluation over the horizon (N stages, terminal at N)."""

    cost: float
    Fx: np.ndarray    #: (N, 6, 6)
    Fu: np.ndarray    #: (N, 6, 3)
    Lx: np.ndarray    #: (N + 1, 6)
    Lu: np.ndarray    #: (N, 3)
    Lxx: np.ndarray   #: (N + 1, 6, 6)
    Luu: np.ndarray   #: (N, 3, 3)
    Lux: np.ndarray   #: (N, 3, 6)


class StageModel:
    """The stages of the zeta planning problem (constants only), vectorised over the horizon.

    Parameters
    ----------
    dt : (N,) array_like [s]
        Interval lengths; node k is at ``t[k] = t0 + sum(dt[:k])``.
    reference : (N + 1, 3) array_like [m]
        The reference ``zeta_r`` at the nodes.
    w_track, w_acc, w_terminal, w_terminal_speed : float
        Weights [1/(m^2 s)], [s^3/m^2], [1/m^2], [s^2/m^2].
    robot, task : optional
        Needed only when an effort penalty is on (inverse dynamics along ``task.pose``).
    w_effort, w_speed, w_stroke : float
        Penalty weights [1/s] of the dead-zone squares on effort, zeta speed and stroke ratios.
    rho : float
        Fraction of each limit where the penalties start (slightly below 1 leaves a margin for the
        1 ms check between nodes).
    w_rigidity, rigidity_floor : float
        Weight [1/s] of ``max(floor - r, 0)^2`` with ``r = 3 / cond_F(A_hat)`` (the IKR's smooth
        rigidity, >= kappa_inv) at the nodes: keeps the plan away from singularities.
    t0 : float
        [s] the time of node 0 (0 for a whole task; later for the rest of a task from a mid-episode state).

    """

    nx, nu = 6, 3

    def __init__(self, dt, reference, *, w_track=1e4, w_acc=1.0, w_terminal=1e3, w_terminal_speed=1e2,
                 robot=None, task=None, w_effort=0.0, w_speed=0.0, w_stroke=0.0, rho=0.98,
                 w_rigidity=0.0, rigidity_floor=0.0, t0=0.0):
        self.dt = np.asarray(dt, dtype=float)
        self.reference = np.asarray(reference, dtype=float)
        self.N = self.dt.size
        self.t0 = float(t0)
        self.t = self.t0 + np.concatenate([[0.0], np.cumsum(self.dt)])
        self.w_track, self.w_acc = float(w_track), float(w_acc)
        self.w_terminal, self.w_terminal_speed = float(w_terminal), float(w_terminal_speed)
        self.robot, self.task = robot, task
        self.w_effort, self.w_speed, self.w_stroke, self.rho = float(w_effort), float(w_speed), float(w_stroke), rho
        self.w_rigidity, self.rigidity_floor = float(w_rigidity), float(rigidity_floor)
        if robot is not None:
            p = robot.params
            self.effort_limits = p.effort_limit_array
            self.speed_limits = p.speed_limit_array[3:]
            self.zeta_max = p.zeta_max
        if (self.w_effort > 0 or self.w_rigidity > 0) and (robot is None or task is None):
            raise ValueError("StageModel: w_effort > 0 or w_rigidity > 0 needs robot and task")
        dt3 = self.dt[:, None, None]
        eye = np.eye(3)
        self._Fx = np.tile(np.eye(6), (self.N, 1, 1))
        self._Fx[:, :3, 3:] = dt3 * eye
        self._Fu = np.concatenate([0.5 * dt3**2 * eye, dt3 * eye], axis=1)

    # ------------------------------------------------------------------ dynamics
    def step(self, k, x, u):
        """Next state (6,) from state x (6,) and control u (3,) over interval k."""
        return self._Fx[k] @ x + self._Fu[k] @ u

    def create_data(self) -> StageData:
        """Fresh buffers for this model."""
        N = self.N
        return StageData(0.0, self._Fx, self._Fu, np.zeros((N + 1, 6)), np.zeros((N, 3)),
                         np.zeros((N + 1, 6, 6)), np.zeros((N, 3, 3)), np.zeros((N, 3, 6)))

    # ---------------------------------------------------------------------- cost
    def _efforts(self, xs, us):
        """Efforts (N, 6) at the nodes 0..N-1 (inf where a chain cannot close)."""
        if not hasattr(self, "_poses"):
            self._poses = self.task.pose(self.t[:-1])
        X, Xd, Xdd = self._poses
        z = xs[:-1, :3]
        if np.all(self.robot.reachability_margin(X, z) >= 0.0):
            return self.robot.inverse_dynamics(X, Xd, Xdd, z, xs[:-1, 3:], us)
        return efforts_along(self.robot, self.task, self.t[:-1], z, xs[:-1, 3:], us)

    def calc(self, data: StageData, xs, us) -> float:
        """Total cost of the trajectory ``xs`` (N + 1, 6), ``us`` (N, 3); stored in ``data.cost``."""
        e = xs[:, :3] - self.reference
        dt = self.dt
        J = np.sum(dt * (self.w_track * np.sum(e[:-1] ** 2, -1) + self.w_acc * np.sum(us**2, -1)))
        J += self.w_terminal * np.sum(e[-1] ** 2) + self.w_terminal_speed * np.sum(xs[-1, 3:] ** 2)
        if self.w_speed > 0:
            J += self.w_speed * np.sum(dt[:, None] * _dz(np.abs(xs[:-1, 3:]) / self.speed_limits, self.rho) ** 2)
        if self.w_stroke > 0:
            J += self.w_stroke * np.sum(dt[:, None] * _dz(np.abs(xs[:-1, :3]) / self.zeta_max, self.rho) ** 2)
        if self.w_effort > 0:
            r = self._efforts(xs, us) / self.effort_limits
            if not np.all(np.isfinite(r)):
                data.cost = np.inf
                return np.inf
            J += self.w_effort * np.sum(dt[:, None] * _dz(np.abs(r), self.rho) ** 2)
        if self.w_rigidity > 0:
            J += self.w_rigidity * np.sum(dt * _dz(self.rigidity_floor - self._rigidity(xs[:-1, :3]), 0.0) ** 2)
        data.cost = float(J)
        return data.cost

    def calc_diff(self, data: StageData, xs, us) -> None:
        """First derivatives and Gauss-Newton second derivatives of the cost, into ``data``."""
        dt = self.dt
        e = xs[:, :3] - self.reference
        data.Lx[:] = 0.0
        data.Lxx[:] = 0.0
        data.Lux[:] = 0.0
        data.Lx[:-1, :3] = 2 * self.w_track * dt[:, None] * e[:-1]
        data.Lu[:] = 2 * self.w_acc * dt[:, None] * us
        idx = np.arange(3)
        data.Lxx[:-1, idx, idx] = 2 * self.w_track * dt[:, None]
        data.Luu[:] = 0.0
        data.Luu[:, idx, idx] = 2 * self.w_acc * dt[:, None]
        data.Lx[-1, :3] = 2 * self.w_terminal * e[-1]
        data.Lx[-1, 3:] = 2 * self.w_terminal_speed * xs[-1, 3:]
        data.Lxx[-1, idx, idx] = 2 * self.w_terminal
        data.Lxx[-1, idx + 3, idx + 3] = 2 * self.w_terminal_speed
        for w, col, lim in ((self.w_speed, 3, getattr(self, "speed_limits", None)),
                            (self.w_stroke, 0, getattr(self, "zeta_max", None))):
            if w > 0:
                v = xs[:-1, col:col + 3]
                ex = _dz(np.abs(v) / lim, self.rho)
                data.Lx[:-1, col:col + 3] += 2 * w * dt[:, None] * ex * np.sign(v) / lim
                data.Lxx[:-1, col + idx, col + idx] += 2 * w * dt[:, None] * (ex > 0) / lim**2
        if self.w_effort > 0:
            r = self._efforts(xs, us) / self.effort_limits              # (N, 6)
            Jx, Ju = self._effort_jacobians(xs, us)                      # (N, 6, 6), (N, 6, 3) of r
            ex = _dz(np.abs(r), self.rho)
            g = 2 * self.w_effort * dt[:, None] * ex * np.sign(r)        # d cost / d r
            act = 2 * self.w_effort * dt[:, None] * (ex > 0)             # Gauss-Newton weights
            data.Lx[:-1] += np.einsum("kj,kjx->kx", g, Jx)
            data.Lu += np.einsum("kj,kju->ku", g, Ju)
            data.Lxx[:-1] += np.einsum("kj,kjx,kjy->kxy", act, Jx, Jx)
            data.Luu += np.einsum("kj,kju,kjv->kuv", act, Ju, Ju)
            data.Lux += np.einsum("kj,kju,kjx->kux", act, Ju, Jx)
        if self.w_rigidity > 0:
            z = xs[:-1, :3]
            r0 = self._rigidity(z)
            h = 1e-7
            gr = np.stack([(self._rigidity(z + h * e) - r0) / h for e in np.eye(3)], axis=-1)   # (N, 3)
            ex = _dz(self.rigidity_floor - r0, 0.0)
            data.Lx[:-1, :3] += -2 * self.w_rigidity * dt[:, None] * ex[:, None] * gr
            gn = 2 * self.w_rigidity * (dt * (ex > 0))[:, None, None]
            data.Lxx[:-1, :3, :3] += gn * gr[:, :, None] * gr[:, None, :]

    def _rigidity(self, z):
        """Smooth rigidity 3 / cond_F(A_hat) (N,) at the nodes 0..N-1 for zeta ``z`` (N, 3)."""
        if not hasattr(self, "_poses"):
            self._poses = self.task.pose(self.t[:-1])
        return phi(self.robot.params, self._poses[0], z, w_stroke=0.0, w_reach=0.0)

    def _effort_jacobians(self, xs, us, hx=1e-7, hu=1e-2):
        """Effort-ratio Jacobians w.r.t. x (forward differences) and u (exact: efforts are affine in u)."""
        x0, u0 = xs[:-1], us
        f0 = self._efforts(xs, u0)
        Jx = np.empty((self.N, 6, 6))
        Ju = np.empty((self.N, 6, 3))
        for i in range(6):
            d = np.zeros(6)
            d[i] = hx
            Jx[:, :, i] = (self._efforts(np.vstack([x0 + d, xs[-1:]]), u0) - f0) / hx
        for i in range(3):
            d = np.zeros(3)
            d[i] = hu
            Ju[:, :, i] = (self._efforts(xs, u0 + d) - f0) / hu
        return Jx / self.effort_limits[:, None], Ju / self.effort_limits[:, None]

    # ------------------------------------------------------------ gradient of J(u)
    def cost_gradient(self, x0, us) -> np.ndarray:
        """dJ/du (N, 3) of the rolled-out cost, by the adjoint recursion (for tests and diagnostics)."""
        xs = rollout(self, x0, us)
        data = self.create_data()
        self.calc_diff(data, xs, us)
        lam = data.Lx[-1].copy()
        g = np.empty_like(us)
        for k in range(self.N - 1, -1, -1):
            g[k] = data.Lu[k] + data.Fu[k].T @ lam
            lam = data.Lx[k] + data.Fx[k].T @ lam
        return g


def _dz(r, rho):
    """Dead zone: ``max(r - rho, 0)``."""
    return np.maximum(r - rho, 0.0)


def rollout(model: StageModel, x0, us) -> np.ndarray:
    """States (N + 1, 6) from x0 (6,) under controls ``us`` (N, 3) (vectorised: exact double integrator)."""
    dt = model.dt[:, None]
    zd = np.concatenate([[x0[3:]], x0[3:] + np.cumsum(dt * us, axis=0)])
    z = np.concatenate([[x0[:3]], x0[:3] + np.cumsum(dt * zd[:-1] + 0.5 * dt**2 * us, axis=0)])
    return np.concatenate([z, zd], axis=1)


@dataclass
class DDPResult:
    """Outcome of :func:`solve`."""

    xs: np.ndarray
    us: np.ndarray
    cost: float
    initial_cost: float
    nit: int
    converged: bool
    message: str
    mu: float
    history: list
    solve_time_s: float


def _backward(model, data, mu, scale):
    """Riccati backward pass; returns gains ``k`` (N, 3), ``K`` (N, 3, 6), expected-decrease terms, or None."""
    N = model.N
    Vx, Vxx = data.Lx[-1].copy(), data.Lxx[-1].copy()
    k_ff = np.empty((N, 3))
    K_fb = np.empty((N, 3, 6))
    d1 = d2 = 0.0
    eye = np.eye(3)
    for k in range(N - 1, -1, -1):
        Fx, Fu = data.Fx[k], data.Fu[k]
        Qx = data.Lx[k] + Fx.T @ Vx
        Qu = data.Lu[k] + Fu.T @ Vx
        VF = Vxx @ Fu
        Qxx = data.Lxx[k] + Fx.T @ Vxx @ Fx
        Quu = data.Luu[k] + Fu.T @ VF
        Qux = data.Lux[k] + VF.T @ Fx
        Quu_r = Quu + mu * scale * eye
        try:
            np.linalg.cholesky(Quu_r)                 # positive definiteness test
        except np.linalg.LinAlgError:
            return None
        Qinv = np.linalg.inv(Quu_r)
        kk = -Qinv @ Qu
        KK = -Qinv @ Qux
        k_ff[k], K_fb[k] = kk, KK
        d1 += kk @ Qu
        d2 += 0.5 * kk @ Quu @ kk
        Vx = Qx + KK.T @ Quu @ kk + KK.T @ Qu + Qux.T @ kk
        Vxx = Qxx + KK.T @ Quu @ KK + KK.T @ Qux + Qux.T @ KK
        Vxx = 0.5 * (Vxx + Vxx.T)
    return k_ff, K_fb, d1, d2


def _forward(model, xs, us, k_ff, K_fb, alpha):
    N = model.N
    xn = np.empty_like(xs)
    un = np.empty_like(us)
    xn[0] = xs[0]
    for k in range(N):
        un[k] = us[k] + alpha * k_ff[k] + K_fb[k] @ (xn[k] - xs[k])
        xn[k + 1] = model.step(k, xn[k], un[k])
    return xn, un


def solve(model: StageModel, x0, us0, *, max_iter: int = 100, tol: float = 1e-9, mu0: float = 1e-6,
          mu_min: float = 1e-8, mu_max: float = 1e10, delta0: float = 1.6) -> DDPResult:
    """Minimise the model's cost from ``x0`` (6,) with the warm start ``us0`` (N, 3).

    Stops when the expected decrease of a full step is below ``tol * max(J, 1e-12)`` (unit free), or after
    ``max_iter`` iterations, or when the regularisation exceeds ``mu_max``.
    """
    t0 = time.perf_counter()
    us = np.array(us0, dtype=float)
    xs = rollout(model, np.asarray(x0, float), us)
    data = model.create_data()
    J = model.calc(data, xs, us)
    J_init = J
    mu, delta = mu0, 1.0
    alphas = 2.0 ** -np.arange(10)
    history = [J]
    converged, message, it = False, "max_iter reached", 0
    if not np.isfinite(J):
        return DDPResult(xs, us, J, J, 0, False, "initial guess has non-finite cost", mu, history,
                         time.perf_counter() - t0)
    for it in range(1, max_iter + 1):
        model.calc_diff(data, xs, us)
        scale = float(np.mean(np.einsum("kii->k", data.Luu))) / 3.0
        while True:
            bw = _backward(model, data, mu, scale)
            if bw is not None:
                break
            delta = max(delta0, delta * delta0)
            mu = max(mu_min, mu * delta)
            if mu > mu_max:
                return DDPResult(xs, us, J, J_init, it, False, "regularisation exceeded mu_max", mu, history,
                                 time.perf_counter() - t0)
        k_ff, K_fb, d1, d2 = bw
        if -(d1 + d2) < tol * max(abs(J), 1e-12):
            converged, message = True, "expected decrease below tolerance"
            break
        accepted = False
        tmp = model.create_data()
        for a in alphas:
            xn, un = _forward(model, xs, us, k_ff, K_fb, a)
            if not (np.all(np.isfinite(xn)) and np.all(np.isfinite(un))):
                continue                # a diverged trial (overflow in the rollout): a shorter step, unscored
            Jn = model.calc(tmp, xn, un)
            expected = -(a * d1 + a * a * d2)
            if np.isfinite(Jn) and (J - Jn) > 0.1 * expected:
                accepted = True
                break
        if accepted:
            rel = (J - Jn) / max(abs(J), 1e-300)
            xs, us, J = xn, un, Jn
            data.cost = J
            history.append(J)
            delta = min(1.0 / delta0, delta / delta0)
            mu = mu * delta if mu * delta > mu_min else 0.0
            if rel < 1e-12:
                converged, message = True, "relative cost change below 1e-12"
                break
        else:
            delta = max(delta0, delta * delta0)
            mu = max(mu_min, mu * delta)
            if mu > mu_max:
                message = "line search failed and regularisation exceeded mu_max"
                break
    return DDPResult(xs, us, J, J_init, it, converged, message, mu, history, time.perf_counter() - t0)
