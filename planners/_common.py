"""Helpers shared by the planners: the piecewise-constant-acceleration motion and batched efforts.

Every plan is a motion of zeta with a constant ``zetaddot`` over each sample interval (the environment's
convention, interfaces point 7): ``zetadot`` is continuous and piecewise linear, ``zeta`` piecewise
quadratic, so the samples are exactly consistent with each other.
"""

from __future__ import annotations

import numpy as np

__all__ = ["zoh_rollout", "upsample_zoh", "efforts_along", "PLAN_DT"]

#: [s] spacing of every plan's samples (SPEC section 6 scores at 1 ms)
PLAN_DT = 1e-3


def zoh_rollout(zeta0, zetadot0, u, dt):
    """States of the double integrator under piecewise-constant accelerations (exact, vectorised).

    zeta0, zetadot0 : (3,) [m], [m/s]; u : (N, 3) [m/s^2], held over ``[t_k, t_k + dt)``; dt [s].
    Returns ``zeta, zetadot`` (N + 1, 3) at ``t_0 .. t_N``.
    """
    u = np.asarray(u, dtype=float)
    zd = np.concatenate([np.zeros((1, 3)), np.cumsum(u * dt, axis=0)]) + zetadot0
    step = dt * zd[:-1] + 0.5 * dt * dt * u
    z = np.concatenate([np.zeros((1, 3)), np.cumsum(step, axis=0)]) + zeta0
    return z, zd


def upsample_zoh(zeta0, zetadot0, u, dt, factor: int):
    """Samples every ``dt / factor`` of the motion with ``u`` (N, 3) held over intervals of ``dt``.

    Returns ``zeta, zetadot, zetaddot`` (N factor + 1, 3); the last ``zetaddot`` repeats the last interval's.
    """
    uf = np.repeat(np.asarray(u, dtype=float), factor, axis=0)
    z, zd = zoh_rollout(zeta0, zetadot0, uf, dt / factor)
    zdd = np.concatenate([uf, uf[-1:]], axis=0)
    return z, zd, zdd


def efforts_along(robot, task, t, zeta, zetadot, zetaddot):
    """Efforts (N, 6) in Theta order along a motion; ``inf`` rows where a chain cannot close."""
    X, Xd, Xdd = task.pose(t)
    ok = np.all(robot.reachability_margin(X, zeta) >= 0.0, axis=-1)
    out = np.full(np.shape(zeta)[:-1] + (6,), np.inf)
    if np.any(ok):
        out[ok] = robot.inverse_dynamics(X[ok], Xd[ok], Xdd[ok], zeta[ok], zetadot[ok], zetaddot[ok])
    return out
