"""Test-side helpers: geometry written independently of the model (body positions from the SPEC's
definitions), finite differences, random motions, and one env episode's 1 ms record."""

import numpy as np


def u(phi):
    return np.stack([np.cos(phi), np.sin(phi)], axis=-1)


def body_poses(params, X, zeta, theta, beta):
    """CoM positions (..., 10, 2) and angles (..., 10) of: 3 carriages, 3 links A-B, 3 links B-C, end-effector.

    Built from SPEC section 2 alone: A_i = a u(g+pi/2) + zeta u(g); link 2 CoM = A + s2 u(theta);
    B = A + l2 u(theta); link 3 CoM = B + s3 u(beta). Carriages do not rotate (angle 0).
    """
    g = np.asarray(params.gamma)
    A = params.a * u(g + np.pi / 2) + zeta[..., None] * u(g)
    B = A + params.l2 * u(theta)
    P2 = A + params.s2 * u(theta)
    P3 = B + params.s3 * u(beta)
    pos = np.concatenate([A, P2, P3, X[..., None, :2]], axis=-2)
    ang = np.concatenate([np.zeros_like(theta), theta, beta, X[..., 2:3]], axis=-1)
    return pos, ang


def masses(params):
    """(10,) masses and (10,) moments matching body_poses."""
    m = np.array([params.m1] * 3 + [params.m2] * 3 + [params.m3] * 3 + [params.mN])
    inertia = np.array([0.0] * 3 + [params.I2] * 3 + [params.I3] * 3 + [params.IN])
    return m, inertia


def quintic(t, T):
    """Rest-to-rest quintic s(t) in [0, 1] and its two derivatives."""
    s = np.clip(t / T, 0.0, 1.0)
    return (10 * s**3 - 15 * s**4 + 6 * s**5, (30 * s**2 - 60 * s**3 + 30 * s**4) / T,
            (60 * s - 180 * s**2 + 120 * s**3) / T**2)


def random_motion(rng, T=1.0):
    """A random reachable quintic motion of X and zeta around a well-conditioned configuration.

    Returns a function t -> (X, Xd, Xdd, zeta, zd, zdd) for t of shape (N,).
    """
    X0 = np.array([rng.uniform(-0.03, 0.03), rng.uniform(-0.03, 0.03), rng.uniform(-0.3, 0.3)])
    X1 = X0 + np.array([rng.uniform(-0.04, 0.04), rng.uniform(-0.04, 0.04), rng.uniform(-0.3, 0.3)])
    z0 = rng.uniform(-0.05, 0.05, 3)
    z1 = z0 + rng.uniform(-0.05, 0.05, 3)

    def at(t):
        s, sd, sdd = quintic(np.asarray(t, dtype=float), T)
        s, sd, sdd = s[..., None], sd[..., None], sdd[..., None]
        return (X0 + s * (X1 - X0), sd * (X1 - X0), sdd * (X1 - X0),
                z0 + s * (z1 - z0), sd * (z1 - z0), sdd * (z1 - z0))

    return at


# 8th-order central difference weights for the first derivative
FD8 = (np.array([1 / 280, -4 / 105, 1 / 5, -4 / 5, 0.0, 4 / 5, -1 / 5, 4 / 105, -1 / 280]), np.arange(-4, 5))


def fd_derivative(f, x, h):
    """8th-order central difference of f (array-valued) at x with step h."""
    w, k = FD8
    return sum(wi * f(x + ki * h) for wi, ki in zip(w, k) if wi != 0.0) / h


def episode_record(env, action, seed):
    """One episode of the acceleration-mode ``env`` (``episode_scores="exact"``) from ``reset(seed=seed)``.

    ``action()`` gives each step's action. Returns ``(info, rec)``: the reset's info and the 1 ms record, a
    dict of ``t, X, Xd, Xdd, zeta, zd, zdd`` (the path's pose and the executed zeta), ``keep`` (samples of the
    steps the env did not flag ``action_infeasible``) and ``done`` (samples of the steps executed; past a
    termination the record is extrapolated).
    """
    _, info = env.reset(seed=seed)
    flags = []
    while True:
        *_, te, tr, step_info = env.step(action())
        flags.append(step_info["action_infeasible"])
        if te or tr:
            break
    t, zeta, zd, zdd = env.motion()
    step = np.clip(np.ceil(t / env.dt - 1e-9).astype(int) - 1, 0, None)
    done = step < len(flags)
    keep = done & ~np.asarray(flags)[np.minimum(step, len(flags) - 1)]
    X, Xd, Xdd = env.task.pose(t)
    return info, dict(t=t, X=X, Xd=Xd, Xdd=Xdd, zeta=zeta, zd=zd, zdd=zdd, keep=keep, done=done)
