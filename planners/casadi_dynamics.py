"""The CasADi pieces shared by the IPOPT reference and the ``optimal`` planner (extra ``bench``).

:func:`casadi_inverse_dynamics` writes the efforts again, independently of eq. 18: from the kinetic energy
of the bodies with the 6 independent coordinates ``p = (zeta, X)`` (chain angles from eq. (4)),
``Q = d/dt dT/dpdot - dT/dp`` by automatic differentiation, and the efforts solve
``(dTheta/dp)^T tau = Q - [0, wrench]`` (virtual work). :func:`require_casadi` imports casadi with the
install hint.
"""

from __future__ import annotations

import functools

import numpy as np

__all__ = ["require_casadi", "casadi_inverse_dynamics"]


def require_casadi():
    """The ``casadi`` module, or an ImportError naming the extra ``bench``.

    CasADi's own OpenBLAS (under IPOPT's linear solver, MUMPS) is set to one thread on first use: its
    round-off, and so the plans, then do not depend on the machine's core count or on ``OMP_NUM_THREADS``,
    and two planning processes on two cores do not oversubscribe them.
    """
    try:
        import casadi
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError('the IPOPT reference needs casadi: pip install "pkm-env[bench]" (or pip install casadi)'
                          ) from exc
    _single_threaded_blas(casadi)
    return casadi


@functools.lru_cache(maxsize=1)
def _single_threaded_blas(casadi) -> bool:
    """Set the OpenBLAS that CasADi ships (``libcasadi-tp-openblas``) to one thread; False if none is found."""
    import ctypes
    from pathlib import Path

    for lib in sorted(Path(casadi.__file__).parent.glob("libcasadi-tp-openblas.so*")):
        try:
            ctypes.CDLL(str(lib)).openblas_set_num_threads(1)
        except (OSError, AttributeError):  # pragma: no cover - another build of casadi
            continue
        return True
    return False


def casadi_inverse_dynamics(params):
    """A CasADi Function ``tau = f(zeta, zetadot, zetaddot, X, Xdot, Xddot)`` (each 3-vector) -> (6,).

    Efforts in Theta order [N m x3, N x3], from the kinetic energy (see the module docstring); no
    friction (raises ``ValueError`` for a robot with friction).
    """
    ca = require_casadi()
    if any(params.friction_coulomb) or any(params.friction_viscous):
        raise ValueError("casadi_inverse_dynamics models no friction; use a preset without friction")
    p = params
    zeta, zd, zdd = (ca.SX.sym(n, 3) for n in ("zeta", "zd", "zdd"))
    X, Xd, Xdd = (ca.SX.sym(n, 3) for n in ("X", "Xd", "Xdd"))
    q = ca.vertcat(zeta, X)
    qd = ca.vertcat(zd, Xd)
    qdd = ca.vertcat(zdd, Xdd)
    x, y, alpha = X[0], X[1], X[2]
    T = 0
    thetas = []
    for i in range(3):
        g = p.gamma[i]
        Ax = p.a * np.cos(g + np.pi / 2) + zeta[i] * np.cos(g)
        Ay = p.a * np.sin(g + np.pi / 2) + zeta[i] * np.sin(g)
        Cx = x + p.h * ca.cos(alpha + g + np.pi / 2)
        Cy = y + p.h * ca.sin(alpha + g + np.pi / 2)
        rx, ry = Cx - Ax, Cy - Ay
        d2 = rx * rx + ry * ry
        e3 = d2 + p.l2**2 - p.l3**2
        theta = ca.atan2(ry, rx) + p.sigma[i] * ca.atan2(ca.sqrt(4 * p.l2**2 * d2 - e3 * e3), e3)
        Bx, By = Ax + p.l2 * ca.cos(theta), Ay + p.l2 * ca.sin(theta)
        beta = ca.atan2(Cy - By, Cx - Bx)
        thetas.append(theta)
        bodies = [  # (position (2,), angle or None, mass, inertia)
            (ca.vertcat(Ax, Ay), None, p.m1, 0.0),
            (ca.vertcat(Ax + p.s2 * ca.cos(theta), Ay + p.s2 * ca.sin(theta)), theta, p.m2, p.I2),
            (ca.vertcat(Bx + p.s3 * ca.cos(beta), By + p.s3 * ca.sin(beta)), beta, p.m3, p.I3),
        ]
        for pos, ang, m, inertia in bodies:
            v = ca.jtimes(pos, q, qd)
            T += 0.5 * m * ca.dot(v, v)
            if ang is not None:
                T += 0.5 * inertia * ca.jtimes(ang, q, qd) ** 2
        T += 0.5 * p.drive_mass_zeta * zd[i] ** 2
        T += 0.5 * p.drive_inertia_theta * ca.jtimes(theta, q, qd) ** 2
    T += 0.5 * p.mN * (Xd[0] ** 2 + Xd[1] ** 2) + 0.5 * p.IN * Xd[2] ** 2
    dT_dqd = ca.gradient(T, qd)
    Q = ca.jtimes(dT_dqd, q, qd) + ca.jtimes(dT_dqd, qd, qdd) - ca.gradient(T, q)
    Theta = ca.vertcat(*thetas, zeta)                     # Theta order
    J = ca.jacobian(Theta, q)                             # (6, 6) dTheta/dp
    tau = ca.solve(J.T, Q)                                # no wrench: the planning problem has none
    return ca.Function("inverse_dynamics", [zeta, zd, zdd, X, Xd, Xdd], [tau])
