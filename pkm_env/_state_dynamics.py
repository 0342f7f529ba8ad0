"""Single-state terms of the saddle-point system, fast enough for the integrator's inner loop.

Used by :mod:`pkm_env.simulation`; the batched, validated reference is :mod:`pkm_env.dynamics` (a test
compares the two).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

from .dynamics import ACTUATED_IDX, friction_efforts
from .evaluator import kappa_det
from .params import RobotParams

__all__ = ["StateDynamics"]


class StateDynamics:
    """Fast single-state evaluation of the saddle-point system (no batch axes, no input checks).

    Builds the same ``M``, ``G``, ``b`` as :mod:`pkm_env.dynamics` (a test compares them) from one
    ``sin``/``cos`` call over every angle of a state and precomputed index arrays, because the integrator
    calls it four times per step. ``trig(q)`` returns that pair; the other methods take it.
    """

    def __init__(self, params: RobotParams):
        p = self.params = params
        mc = p.mass_constants
        self.c_zt, self.c_zb, self.c_tb = mc["c_zt"], mc["c_zb"], mc["c_tb"]
        self.gamma = p.gamma_array
        self.ug = p.guide_directions
        self.origins = p.guide_origins
        K0 = np.zeros((18, 18))
        for i in range(3):
            z, t, b = 3 * i, 3 * i + 1, 3 * i + 2
            K0[z, z], K0[t, t], K0[b, b] = mc["m_zz"], mc["m_tt"], mc["m_bb"]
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
        self.has_friction = bool(np.any(p.friction_coulomb) or np.any(p.friction_viscous))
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
            tau = efforts - friction_efforts(self.params, qdot[ACTUATED_IDX])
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
        """``(kappa_inv, det(A_hat), min_i |sin(beta_i - theta_i)|)`` at q (exact: the evaluator's ``kappa_det``)."""
        kappa, det = kappa_det(self.params, q[9:12], q[2:9:3])
        s, _ = self.trig(q)
        return float(kappa), float(det) * self.params.l3**3, float(np.min(np.abs(s[15:18])))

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
    dgesv = lapack.dgesv

    def solve(A, b):
        _, _, x, info = dgesv(A, b)
        if info != 0:
            raise np.linalg.LinAlgError(f"singular matrix (dgesv info {info})")
        return x

    return solve
