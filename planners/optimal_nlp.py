"""The max-min rigidity problem as a CasADi NLP (shared by :mod:`planners.optimal` and its IPOPT reference).

Direct multiple shooting of the exact double integrator: states ``x_k = (zeta_k, zetadot_k)`` at the nodes
``k = 0..N``, accelerations ``u_k`` held over interval k (lengths ``dt_k``, whole milliseconds, so the plan
is exact at 1 ms). Decision variables ``w = (x_0..x_N, u_0..u_{N-1}, lam_0..lam_{P-1}, tau)``.

Rigidity by an epigraph that is smooth where kappa_inv is not: with the rows ``a_i = (cos b_i, sin b_i,
-cos(b_i - alpha - gamma_i))`` of ``A_hat / l3`` and ``M = A^T A`` (3x3), ``kappa_inv^2 = e_min(M) / e_max(M)``
and ``kappa_inv^2 >= tau`` exactly when some ``lam`` has ``lam I - M >= 0`` and ``M - tau lam I >= 0``
(positive semi-definite). A symmetric 3x3 matrix is PSD exactly when the three coefficients of its
characteristic polynomial (trace, sum of principal 2x2 minors, determinant) are >= 0 (its roots are real),
so each condition is three polynomial inequalities. The objective is ``-tau + w_acc sum dt |u|^2`` (the
small acceleration term picks one of the many max-min motions, the smoothest).

The other limits, at the check points (rigidity points: every node and every interval's midpoint, ``P = 2 N
+ 1``; effort points: both ends and the middle of every interval with that interval's acceleration,
``3 N``): ``|tau_j| / limit_j <= rho_effort`` (efforts exact from
:func:`planners.ipopt_reference.casadi_inverse_dynamics`, or a first-order model passed per solve), the
chain spans ``|l2 - l3| + margin <= d_i <= l2 + l3 - margin`` (on ``d_i^2``), ``sign det(A_hat) >= 0`` on
the task's branch, ``|zeta| <= rho_stroke zeta_max`` at the rigidity points and ``|zetadot| <= rho_speed
v_max`` at the nodes (zetadot is piecewise linear: exact). Revolute joint speeds are left to the 1 ms check
(their limit, 107 rad/s, is far from binding).

The solver is built once per ``(robot parameters, N, options)`` and cached for the process (:func:`build`;
a cold and a warm-start IPOPT instance); each task only passes parameters (interval lengths, the poses at
the check points, the branch, the effort model) and bounds (start, limit fractions, margin).
"""

from __future__ import annotations

import functools
import time

import numpy as np

from .casadi_dynamics import casadi_inverse_dynamics, require_casadi

__all__ = ["build", "MaxMinNLP", "kinematics_function", "psd_coefficients", "shifted_psd_conditions",
           "point_constraints", "effort_constraints"]


#: iterations of a warm re-solve at most (after it fails, the caller solves cold)
_WARM_MAX_ITER = 60


def _deadline_callback(n_x: int, n_g: int, n_p: int):
    """An IPOPT iteration callback that stops the solve after ``max_iter`` iterations or at a ``deadline``.

    IPOPT's own ``max_iter`` and ``max_wall_time`` are fixed when the solver is built; these are set per
    call (the attributes ``max_iter``, ``deadline`` [s], ``inf`` for none, and ``clock``,
    ``time.perf_counter`` for wall time or ``time.process_time`` for CPU time; ``calls`` counts the
    iterations of the current solve). A stopped solve returns the status ``User_Requested_Stop`` and its
    last iterate.
    """
    ca = require_casadi()

    class Deadline(ca.Callback):
        def __init__(self):
            ca.Callback.__init__(self)
            self.deadline = float("inf")
            self.max_iter = float("inf")
            self.calls = 0
            self.clock = time.perf_counter
            self.construct("deadline", {})

        def get_n_in(self):
            return ca.nlpsol_n_out()

        def get_n_out(self):
            return 1

        def get_name_in(self, i):
            return ca.nlpsol_out(i)

        def get_name_out(self, i):
            return "stop"

        def get_sparsity_in(self, i):
            n = {"f": 1, "x": n_x, "lam_x": n_x, "g": n_g, "lam_g": n_g, "lam_p": n_p}.get(ca.nlpsol_out(i))
            return ca.Sparsity(0, 0) if n is None else ca.Sparsity.dense(n)

        def eval(self, arg):
            self.calls += 1
            return [1 if self.calls > self.max_iter or self.clock() > self.deadline else 0]

    return Deadline()


def kinematics_function(params):
    """CasADi Function ``(zeta, X) -> (rows (3, 3), d2 (3,))``: rows of ``A_hat / l3`` and squared chain spans.

    Algebraic (no atan2): ``theta = atan2(r) + sigma acos-form``, ``B = A + l2 u(theta)``,
    ``u(beta) = (C - B) / l3``. NaN where a chain cannot close: IPOPT then cuts its step back (a barrier
    at the reach limit), so every start must be reachable at the rigidity points.
    """
    ca = require_casadi()
    p = params
    zeta, X = ca.SX.sym("zeta", 3), ca.SX.sym("X", 3)
    org, dirs, gam, sig = p.guide_origins, p.guide_directions, p.gamma_array, p.sigma_array
    rows, d2s = [], []
    for i in range(3):
        ag = X[2] + gam[i]
        Cx, Cy = X[0] - p.h * ca.sin(ag), X[1] + p.h * ca.cos(ag)
        Ax, Ay = org[i, 0] + zeta[i] * dirs[i, 0], org[i, 1] + zeta[i] * dirs[i, 1]
        rx, ry = Cx - Ax, Cy - Ay
        d2 = rx * rx + ry * ry
        d = ca.sqrt(d2)
        e3 = d2 + p.l2**2 - p.l3**2
        s = ca.sqrt(4.0 * p.l2**2 * d2 - e3 * e3)             # 2 l2 d sin(psi); NaN where out of reach
        cphi, sphi = rx / d, ry / d
        cpsi, spsi = e3 / (2 * p.l2 * d), sig[i] * s / (2 * p.l2 * d)
        ct, st = cphi * cpsi - sphi * spsi, sphi * cpsi + cphi * spsi
        Bx, By = Ax + p.l2 * ct, Ay + p.l2 * st
        cb, sb = (Cx - Bx) / p.l3, (Cy - By) / p.l3
        w = -(cb * ca.cos(ag) + sb * ca.sin(ag))
        rows.append(ca.horzcat(cb, sb, w))
        d2s.append(d2)
    return ca.Function("kinematics", [zeta, X], [ca.vertcat(*rows), ca.vertcat(*d2s)])


def psd_coefficients(S):
    """``(trace, sum of principal 2x2 minors, det)`` of a symmetric 3x3 CasADi matrix: all >= 0 iff PSD."""
    ca = require_casadi()
    e1 = S[0, 0] + S[1, 1] + S[2, 2]
    e2 = (S[0, 0] * S[1, 1] - S[0, 1] ** 2) + (S[0, 0] * S[2, 2] - S[0, 2] ** 2) + (S[1, 1] * S[2, 2] - S[1, 2] ** 2)
    return ca.vertcat(e1, e2, ca.det(S))


def shifted_psd_conditions(c1, c2, c3, lam, mu):
    """The PSD conditions of ``lam I - M`` and ``M - mu I`` (6) from the invariants of a symmetric 3x3 ``M``.

    ``c1 = tr M``, ``c2`` the sum of its principal 2x2 minors, ``c3 = det M``: for ``S = M - s I`` the
    trace, minors and determinant are ``c1 - 3 s``, ``c2 - 2 s c1 + 3 s^2`` and ``c3 - s c2 + s^2 c1 - s^3``
    (the characteristic polynomial), so both matrices cost a few products once the invariants are known.
    Same values as :func:`psd_coefficients` of the two matrices.
    """
    ca = require_casadi()
    return ca.vertcat(3 * lam - c1, 3 * lam * lam - 2 * lam * c1 + c2, ((lam - c1) * lam + c2) * lam - c3,
                      c1 - 3 * mu, c2 - 2 * mu * c1 + 3 * mu * mu, c3 - mu * c2 + mu * mu * c1 - mu * mu * mu)


def point_constraints(params):
    """CasADi Function ``(zeta (3), lam, tau, X (3), sign) -> (10,)`` of one rigidity point.

    Outputs: the two PSD conditions (6, each >= 0: :func:`psd_coefficients` of ``lam I - M`` and of
    ``M - tau lam I``, ``M = R^T R`` with ``R`` the rows of ``A_hat / l3``), the squared chain spans ``d^2``
    (3, kept within the reach annulus less a margin by the bounds on g) and ``sign det(R)`` (1, >= 0).
    The invariants of ``M`` come from ``R`` directly (fewer operations for IPOPT's derivatives):
    ``tr M = |R|_F^2``, the principal minors' sum = the sum of the squared 2x2 minors of ``R``
    (Cauchy-Binet), ``det M = det(R)^2``; see :func:`shifted_psd_conditions`.
    """
    ca = require_casadi()
    p = params
    kin = kinematics_function(p)
    z, X = ca.SX.sym("zeta", 3), ca.SX.sym("X", 3)
    lam, tau, sign = (ca.SX.sym(n) for n in ("lam", "tau", "sign"))
    R, d2 = kin(z, X)
    c1 = ca.sumsqr(R)
    c2 = 0
    for a, b in ((0, 1), (0, 2), (1, 2)):           # rows a, b and columns j, k
        for j, k in ((0, 1), (0, 2), (1, 2)):
            c2 += (R[a, j] * R[b, k] - R[a, k] * R[b, j]) ** 2
    det_r = (R[0, 0] * (R[1, 1] * R[2, 2] - R[1, 2] * R[2, 1]) - R[0, 1] * (R[1, 0] * R[2, 2] - R[1, 2] * R[2, 0])
             + R[0, 2] * (R[1, 0] * R[2, 1] - R[1, 1] * R[2, 0]))
    out = ca.vertcat(shifted_psd_conditions(c1, c2, det_r * det_r, lam, tau * lam), d2, sign * det_r)
    return ca.Function("point_constraints", [z, lam, tau, X, sign], [out])


def effort_constraints(params, model: str):
    """Function of one effort check point -> (6,) the ratios ``r = tau / limits`` (bounded by +-rho on g).

    ``model="exact"``: inputs ``(zeta, zetadot, u, pose (9))``, efforts from
    :func:`planners.ipopt_reference.casadi_inverse_dynamics`. ``model="linear"``: inputs
    ``(zeta, zetadot, u, ref (9), r0 (6), J (54: 6 x 9 column-major))``, the first-order model
    ``r = r0 + J ((zeta, zetadot, u) - ref)`` of the ratios (see :mod:`planners.optimal`).
    """
    ca = require_casadi()
    z, zd, u = (ca.SX.sym(n, 3) for n in ("zeta", "zetadot", "u"))
    if model == "exact":
        pose = ca.SX.sym("pose", 9)
        r = casadi_inverse_dynamics(params)(z, zd, u, pose[0:3], pose[3:6], pose[6:9]) / params.effort_limit_array
        ins = [z, zd, u, pose]
    else:
        ref, r0, J = ca.SX.sym("ref", 9), ca.SX.sym("r0", 6), ca.SX.sym("J", 54)     # J (6, 9) column-major
        r = r0 + ca.mtimes(ca.reshape(J, 6, 9), ca.vertcat(z, zd, u) - ref)
        ins = [z, zd, u, ref, r0, J]
    return ca.Function("effort_constraints", ins, [r])


class MaxMinNLP:
    """A built solver for ``N`` intervals; call :meth:`solve` per task.

    Check points: ``P = 2 N + 1`` rigidity points (node k is point ``2 k``, the midpoint of interval k is
    ``2 k + 1``) and ``3 N`` effort points (:attr:`effort_points`: node k with ``u_k``, node ``k + 1`` with
    ``u_k``, the midpoint of interval k with ``u_k``).

    Attributes
    ----------
    N : int
    n_points : int
    effort_model : str
        ``"exact"`` (CasADi inverse dynamics) or ``"linear"`` (first-order model passed per solve).
    setup_time_s : float
        Wall time to build the expressions and the solver (paid once per process).

    """

    def __init__(self, params, N: int, *, effort_model: str = "linear", solver: str = "ipopt", w_acc: float = 1e-4,
                 tol: float = 1e-6, max_iter: int = 300, print_level: int = 0, options=(), deadline: bool = False,
                 elastic: bool = False):
        ca = require_casadi()
        t0 = time.perf_counter()
        self.params, self.N, self.solver_name, self.effort_model = params, int(N), solver, effort_model
        self.elastic = bool(elastic)
        N = self.N
        P = 2 * N + 1
        self.n_points = P
        E = 3 * N
        # parameters
        dt = ca.MX.sym("dt", N)
        poses = ca.MX.sym("poses", 9, P)
        sign = ca.MX.sym("sign")
        pars = [dt, ca.reshape(poses, -1, 1), sign]
        if effort_model == "linear":
            lin_ref, lin_r0, lin_J = ca.MX.sym("ref", 9, E), ca.MX.sym("r0", 6, E), ca.MX.sym("J", 6 * 9, E)
            pars += [ca.reshape(lin_ref, -1, 1), ca.reshape(lin_r0, -1, 1), ca.reshape(lin_J, -1, 1)]
        penalty = ca.MX.sym("penalty")
        if self.elastic:
            pars.append(penalty)
        par = ca.vertcat(*pars)
        xs = ca.MX.sym("x", 6, N + 1)
        us = ca.MX.sym("u", 3, N)
        lam = ca.MX.sym("lam", P)
        tau = ca.MX.sym("tau")
        slack = ca.MX.sym("slack", E if self.elastic else 0)
        w = ca.vertcat(ca.reshape(xs, -1, 1), ca.reshape(us, -1, 1), lam, tau, slack)
        h = ca.repmat(ca.reshape(dt, 1, -1), 3, 1)
        z, zd = xs[:3, :N], xs[3:, :N]
        g_dyn = ca.vertcat(xs[:3, 1:] - (z + h * zd + 0.5 * h * h * us), xs[3:, 1:] - (zd + h * us))
        zm = z + 0.5 * h * zd + 0.125 * h * h * us
        zdm = zd + 0.5 * h * us
        zp = ca.MX.zeros(3, P)
        zp[:, 0::2] = xs[:3, :]
        zp[:, 1::2] = zm
        g_pt = point_constraints(params).map(P)(zp, ca.reshape(lam, 1, -1), ca.repmat(tau, 1, P), poses[0:3, :],
                                                ca.repmat(sign, 1, P))
        # effort points: node k with u_k (pose 2k), node k+1 with u_k (pose 2k+2), midpoint (pose 2k+1)
        ze = ca.horzcat(z, xs[:3, 1:], zm)
        zde = ca.horzcat(zd, xs[3:, 1:], zdm)
        ue = ca.horzcat(us, us, us)
        self.effort_pose_index = np.concatenate([2 * np.arange(N), 2 * np.arange(N) + 2, 2 * np.arange(N) + 1])
        fe = effort_constraints(params, effort_model).map(E)
        if effort_model == "exact":
            pe = ca.horzcat(*[poses[:, int(j)] for j in self.effort_pose_index])
            g_eff = fe(ze, zde, ue, pe)
        else:
            g_eff = fe(ze, zde, ue, lin_ref, lin_r0, lin_J)
        f = -tau + w_acc * ca.sum1(ca.sum2(h * us**2))
        groups = [("dyn", ca.reshape(g_dyn, -1, 1)), ("point", ca.reshape(g_pt, -1, 1))]
        if self.elastic:      # |r| <= rho + s per effort point (s >= 0, one per point), s priced in the objective
            srow = ca.repmat(ca.reshape(slack, 1, -1), 6, 1)
            groups += [("effort", ca.reshape(g_eff - srow, -1, 1)), ("effort_lo", ca.reshape(g_eff + srow, -1, 1))]
            f = f + penalty * ca.sum1(slack)
        else:
            groups += [("effort", ca.reshape(g_eff, -1, 1))]
        groups += [("mid_stroke", ca.reshape(zm, -1, 1))]
        self._slices, g, start = {}, [], 0
        for name, v in groups:
            self._slices[name] = slice(start, start + v.shape[0])
            start += v.shape[0]
            g.append(v)
        g = ca.vertcat(*g)
        self.n_w, self.n_g = w.shape[0], g.shape[0]
        nlp = {"x": w, "f": f, "g": g, "p": par}
        expand = effort_model == "linear"
        if solver == "ipopt":
            opts = {"ipopt.tol": tol, "ipopt.print_level": print_level, "print_time": False, "expand": expand,
                    "show_eval_warnings": False,            # NaN out of reach: IPOPT cuts the step back
                    "ipopt.max_iter": int(max_iter), "ipopt.acceptable_tol": 10 * tol, "ipopt.acceptable_iter": 5,
                    "ipopt.mu_strategy": "adaptive", "ipopt.sb": "yes"}
        else:
            opts = {"print_time": False, "expand": expand, "structure_detection": "auto", "show_eval_warnings": False,
                    "fatrop.print_level": print_level, "fatrop.tol": tol, "fatrop.max_iter": int(max_iter)}
        opts.update(dict(options))
        # a per-call wall-time limit (solve(..., deadline=...)); built only when asked (a Python call per iteration)
        self._deadline = _deadline_callback(self.n_w, self.n_g, par.shape[0]) if deadline else None
        if self._deadline is not None:
            opts["iteration_callback"] = self._deadline
        self._nlp, self._opts = nlp, opts
        self._solver = ca.nlpsol("maxmin", solver, nlp, opts)
        self._warm_solver = None
        if solver == "ipopt":                  # re-solves from a nearby solution and its multipliers
            wopts = dict(opts, **{"ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-5,
                                  "ipopt.warm_start_bound_push": 1e-6, "ipopt.warm_start_mult_bound_push": 1e-6,
                                  "ipopt.warm_start_slack_bound_push": 1e-6, "ipopt.mu_strategy": "monotone",
                                  "ipopt.max_iter": min(int(max_iter), _WARM_MAX_ITER)})
            wopts.update(dict(options))
            self._warm_solver = ca.nlpsol("maxmin_warm", solver, nlp, wopts)
        self.setup_time_s = time.perf_counter() - t0

    # ------------------------------------------------------------------ layout
    @property
    def n_slack(self) -> int:
        """Elastic slacks of the effort points (``3 N``; 0 for a solver built without ``elastic``)."""
        return 3 * self.N if self.elastic else 0

    def pack(self, xs, us, lam, tau, slack=None):
        """Flat ``w`` from states (N + 1, 6), controls (N, 3), lam (P,), tau (and the slacks, default 0)."""
        s = np.zeros(self.n_slack) if slack is None else np.asarray(slack, float).ravel()
        return np.concatenate([np.asarray(xs, float).ravel(), np.asarray(us, float).ravel(),
                               np.asarray(lam, float).ravel(), [float(tau)], s])

    def unpack(self, w):
        """States (N + 1, 6), controls (N, 3), lam (P,) and tau from a flat ``w``."""
        N = self.N
        w = np.asarray(w, float).ravel()
        a, b = 6 * (N + 1), 6 * (N + 1) + 3 * N
        return (w[:a].reshape(N + 1, 6), w[a:b].reshape(N, 3), w[b:b + self.n_points],
                float(w[b + self.n_points]))

    def slack(self, w) -> np.ndarray:
        """The elastic slacks (3 N,) of a flat ``w`` (effort points in :attr:`effort_pose_index` order)."""
        w = np.asarray(w, float).ravel()
        return w[w.size - self.n_slack:]

    def bounds(self, x0, *, rho_effort, rho_speed, rho_stroke, margin, terminal_rest):
        """``lbx, ubx, lbg, ubg`` for a start ``x0`` (6,); the fractions ``rho_*`` must be in (0, 1].

        ``margin`` [m]: the reach margin, one for all rigidity points or one per point (P,).
        """
        for name, rho in (("rho_effort", rho_effort), ("rho_speed", rho_speed), ("rho_stroke", rho_stroke)):
            if not 0.0 < rho <= 1.0:
                raise ValueError(f"{name} = {rho!r}: the fraction of the limit must be in (0, 1]")
        N, P = self.N, self.n_points
        p = self.params
        zeta_max, v_max = p.zeta_max, p.zeta_speed_limit
        zb = np.r_[np.full(3, rho_stroke * zeta_max), np.full(3, rho_speed * v_max)]
        xl = np.tile(-zb, (N + 1, 1))
        xu = np.tile(zb, (N + 1, 1))
        xl[0] = xu[0] = x0
        if terminal_rest:
            xl[N, 3:] = xu[N, 3:] = 0.0
        ns = self.n_slack
        lbx = np.concatenate([xl.ravel(), np.full(3 * N, -np.inf), np.full(P, 1e-6), [0.0], np.zeros(ns)])
        ubx = np.concatenate([xu.ravel(), np.full(3 * N, np.inf), np.full(P, np.inf), [1.0], np.full(ns, np.inf)])
        lbg = np.zeros(self.n_g)
        ubg = np.full(self.n_g, np.inf)
        lbg[self._slices["dyn"]] = 0.0
        ubg[self._slices["dyn"]] = 0.0
        s = self._slices["mid_stroke"]
        lbg[s], ubg[s] = -rho_stroke * zeta_max, rho_stroke * zeta_max
        s = self._slices["effort"]
        lbg[s], ubg[s] = (-np.inf if self.elastic else -rho_effort), rho_effort
        if self.elastic:
            lbg[self._slices["effort_lo"]] = -rho_effort
        pt = np.zeros((P, 10), dtype=bool)
        pt[:, 6:9] = True
        idx = np.arange(self._slices["point"].start, self._slices["point"].stop).reshape(P, 10)[pt]
        m = np.repeat(np.broadcast_to(np.asarray(margin, float), (P,)), 3)       # per point, its 3 chains
        lbg[idx] = (abs(p.l2 - p.l3) + m) ** 2
        ubg[idx] = (p.l2 + p.l3 - m) ** 2
        return lbx, ubx, lbg, ubg

    def solve(self, w0, dt, poses, x0, sign, *, rho_effort, rho_speed, rho_stroke, margin, terminal_rest,
              linear=None, lam_g0=None, lam_x0=None, deadline=None, clock=time.perf_counter, penalty: float = 10.0,
              max_iter=None, box=None):
        """Solve from ``w0``; returns ``(w, info)`` with the solver's status, iterations and times.

        dt : (N,) [s]; poses : (P, 9) ``X, Xdot, Xddot`` at the rigidity points; x0 : (6,) the start;
        sign : +1 or -1, the branch; ``linear = (ref (E, 9), r0 (E, 6), J (E, 6, 9))`` for the linear
        effort model; ``deadline`` [s on ``clock``, wall time by default]: stop IPOPT there (the solver must
        be built with ``deadline=True``; the status is then ``User_Requested_Stop``); ``penalty``: the price of
        a unit of elastic slack in the objective (a solver built with ``elastic=True``); ``max_iter``: stop
        after that many iterations (below the built cap; needs ``deadline=True`` too); ``box``: further
        bounds ``(lo, hi)`` on the states (N + 1, 6) and controls (N, 3) (a trust region, an acceleration
        box), intersected with the limits (the start state stays fixed).
        """
        if (deadline is not None or max_iter is not None) and self._deadline is None:
            raise ValueError("deadline and max_iter need a solver built with deadline=True")
        parts = [np.asarray(dt, float), np.asarray(poses, float).ravel(), [float(sign)]]
        if self.effort_model == "linear":
            ref, r0, J = (np.asarray(a, float) for a in linear)
            # CasADi reshapes column-major: J (6, 9) per point flattens column by column
            parts += [ref.ravel(), r0.ravel(), np.transpose(J, (0, 2, 1)).ravel()]
        if self.elastic:
            parts.append([float(penalty)])
        par = np.concatenate(parts)
        lbx, ubx, lbg, ubg = self.bounds(np.asarray(x0, float), rho_effort=rho_effort, rho_speed=rho_speed,
                                         rho_stroke=rho_stroke, margin=margin, terminal_rest=terminal_rest)
        if box is not None:
            n_xu = 6 * (self.N + 1) + 3 * self.N
            lo, hi = (np.concatenate([np.asarray(a[0], float).ravel(), np.asarray(a[1], float).ravel()]) for a in box)
            lo[:6], hi[:6] = lbx[:6], ubx[:6]
            lbx[:n_xu], ubx[:n_xu] = np.maximum(lbx[:n_xu], lo), np.minimum(ubx[:n_xu], hi)
            ubx[:n_xu] = np.maximum(ubx[:n_xu], lbx[:n_xu])
        w0 = np.clip(np.asarray(w0, float), lbx, ubx)
        kw = dict(x0=w0, p=par, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        if lam_g0 is not None:
            kw["lam_g0"] = lam_g0
        if lam_x0 is not None:
            kw["lam_x0"] = lam_x0
        warm = lam_g0 is not None and lam_x0 is not None and self._warm_solver is not None
        solver = self._warm_solver if warm else self._solver
        if self._deadline is not None:
            self._deadline.deadline = float("inf") if deadline is None else float(deadline)
            self._deadline.max_iter = float("inf") if max_iter is None else int(max_iter)
            self._deadline.calls = 0
            self._deadline.clock = clock
        t0 = time.perf_counter()
        sol = solver(**kw)
        wall = time.perf_counter() - t0
        st = solver.stats()
        status = str(st.get("return_status"))
        if status == "User_Requested_Stop" and self._deadline is not None and self._deadline.calls > \
                self._deadline.max_iter:
            status = "Iteration_Cap"          # stopped by max_iter (not by the deadline)
        info = dict(status=status, success=bool(st.get("success")),
                    iterations=int(st.get("iter_count", -1)), solve_time_s=wall, objective=float(sol["f"]),
                    lam_g=np.asarray(sol["lam_g"]).ravel(), lam_x=np.asarray(sol["lam_x"]).ravel())
        return np.asarray(sol["x"]).ravel(), info


@functools.lru_cache(maxsize=32)
def build(params, N: int, effort_model: str = "linear", solver: str = "ipopt", w_acc: float = 1e-4,
          tol: float = 1e-6, max_iter: int = 300, options: tuple = (), deadline: bool = False,
          elastic: bool = False) -> MaxMinNLP:
    """The cached :class:`MaxMinNLP` for these parameters (built on first use in the process).

    ``options``: extra solver options as a tuple of ``(name, value)`` pairs (hashable, for the cache);
    ``deadline``: build the per-call wall-time limit (see :meth:`MaxMinNLP.solve`).
    """
    return MaxMinNLP(params, N, effort_model=effort_model, solver=solver, w_acc=w_acc, tol=tol, max_iter=max_iter,
                     options=options, deadline=deadline, elastic=elastic)
