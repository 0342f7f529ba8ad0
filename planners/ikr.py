"""Inverse kinematic resolution (paper section 4.2): ``zetadot = k grad phi(zeta)`` along the path.

``phi(zeta; X)`` rewards rigidity and penalises the approach to the stroke ends and to the edge of reach:

``phi = kappa_inv(X, zeta) - w_stroke sum_i b((|zeta_i| - (zeta_max - d_stroke)) / d_stroke)
        - w_reach sum_i b((d_reach - margin_i(X, zeta)) / d_reach)``, with ``b(x) = max(x, 0)^2``,

the paper's three aspects (i) condition of the Jacobian, (ii) stroke of the linear actuators, (iii) the
workspace boundary. The stroke limit is enforced by projection (the gradient's outward component is
dropped at a stroke end, zeta is clipped to the stroke), so ``w_stroke`` defaults to 0: a barrier inside
the stroke would push the start (often at a stroke end, e.g. on ``line-singular``) away at once.
The gradient is a central finite difference (one batched evaluation of 6 points).
The ODE is integrated from ``task.start_zeta`` with Heun's method on ``substeps`` sub-steps per 1 ms;
the rate is limited so that no step leaves the stroke. The plan is the integrated ``zeta`` at 1 ms with
``zetadot`` and ``zetaddot`` from central differences of it (the motion the ODE describes, rate
discontinuities at the stroke ends included).

A high gain ``k`` makes zeta follow the instantaneous optimum of phi (the paper's reference for the
global optimisation) and demands large accelerations: with the 430 kg reflected drive mass, ~1000 N.
"""

from __future__ import annotations

import time

import numpy as np

from pkm_env.envs import numba_available
from pkm_env.evaluator import a_hat_columns, chain_angles

from . import _require_positive
from ._common import PLAN_DT

_nb = None            # the compiled flow (extra "fast"); PKM_ENV_BACKEND=numpy forces the numpy loop, as in the env
if numba_available():
    from . import _ikr_nb as _nb

__all__ = ["plan_ikr", "phi", "DEFAULTS"]

DEFAULTS = {"gain": 20.0, "w_stroke": 0.0, "d_stroke": 0.03, "w_reach": 1.0, "d_reach": 0.02,
            "fd_step": 1e-5, "substeps": 1, "ramp_s": 0.05,
            "max_rate": 1.0}
_OFFSETS = np.concatenate([np.eye(3), -np.eye(3)])


def phi(params, X, zeta, *, w_stroke=1.0, d_stroke=0.03, w_reach=1.0, d_reach=0.02):
    """Quality of the redundant joints ``zeta`` (G, 3) [m] at a pose ``X`` (3,) or (G, 3): (G,) dimensionless.

    The rigidity term is ``3 / cond_F(A_hat) = 3 |det A_hat| / (|A_hat|_F |adj A_hat|_F)`` in (0, 1] (1 at
    isotropy): the condition of the Jacobian in the Frobenius norm, smooth where kappa_inv has a kink at
    its maximum (which would make a gradient flow chatter). Unreachable zeta get the reach penalty only.
    """
    p = params
    X = np.asarray(X, dtype=float)
    zeta = np.asarray(zeta, dtype=float)
    ch = chain_angles(p, X, zeta)                                            # (G, 3) each
    margin = ch.margin
    # rows of A_hat / l3, one per chain: (cos b_i, sin b_i, w_i), w_i = -cos(b_i - alpha - gamma_i)
    cb, sb, w = a_hat_columns(p, X, ch.beta)
    a0, a1, a2 = cb[:, 0], sb[:, 0], w[:, 0]
    b0, b1, b2 = cb[:, 1], sb[:, 1], w[:, 1]
    c0, c1, c2 = cb[:, 2], sb[:, 2], w[:, 2]
    bc = (b1 * c2 - b2 * c1, b2 * c0 - b0 * c2, b0 * c1 - b1 * c0)          # columns of adj(A_hat / l3)
    ca = (c1 * a2 - c2 * a1, c2 * a0 - c0 * a2, c0 * a1 - c1 * a0)
    ab = (a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0)
    det = a0 * bc[0] + a1 * bc[1] + a2 * bc[2]
    adj2 = sum(v * v for v in bc + ca + ab)
    with np.errstate(invalid="ignore"):
        rigid = 3.0 * np.abs(det) / np.sqrt((3.0 + np.sum(w * w, axis=-1)) * adj2)
    rigid = np.where(ch.reachable & np.all(margin >= 0.0, axis=-1), rigid, 0.0)
    s = np.maximum((np.abs(zeta) - (p.zeta_max - d_stroke)) / d_stroke, 0.0)
    r = np.maximum((d_reach - margin) / d_reach, 0.0)
    return rigid - w_stroke * np.sum(s * s, axis=-1) - w_reach * np.sum(r * r, axis=-1)


def _grad(params, X, z, h, opts):
    """Projected grad phi (3,) [1/m]: components pushing out of the stroke at its ends are removed."""
    v = phi(params, X, z + h * _OFFSETS, **opts)
    g = (v[:3] - v[3:]) / (2.0 * h)
    return np.where((np.abs(z) >= params.zeta_max - 1e-12) & (g * z > 0), 0.0, g)


def _ramp(t, ramp_s):
    """Smooth gain ramp from 0 at t = 0 to 1 at ``ramp_s`` (1 everywhere if ramp_s is 0)."""
    if ramp_s <= 0 or t >= ramp_s:
        return 1.0
    return 0.5 * (1.0 - np.cos(np.pi * t / ramp_s))


def _flow(p, Xs, z, n, substeps, h, gain, ramp_s, fd_step, max_rate, opts) -> np.ndarray:
    """The reference flow (numpy): zeta (n, 3) [m] at the n samples (see :func:`plan_ikr`)."""
    zmax = p.zeta_max

    def rate(j, zz):
        # the projected gradient flow, limited so that a step of h cannot leave the stroke
        v = gain * _ramp(j * h, ramp_s) * _grad(p, Xs[j], zz, fd_step, opts)
        v = np.clip(v, -max_rate, max_rate)
        return np.clip(v, (-zmax - zz) / h, (zmax - zz) / h)

    zs = np.empty((n, 3))
    zs[0] = z
    j = 0
    for i in range(1, n):
        for _ in range(substeps):
            k1 = rate(j, z)
            k2 = rate(j + 1, np.clip(z + h * k1, -zmax, zmax))
            z = np.clip(z + 0.5 * h * (k1 + k2), -zmax, zmax)
            j += 1
        zs[i] = z
    return zs


def plan_ikr(robot, task, *, gain: float = DEFAULTS["gain"], w_stroke: float = DEFAULTS["w_stroke"],
             d_stroke: float = DEFAULTS["d_stroke"], w_reach: float = DEFAULTS["w_reach"],
             d_reach: float = DEFAULTS["d_reach"], fd_step: float = DEFAULTS["fd_step"],
             substeps: int = DEFAULTS["substeps"], ramp_s: float = DEFAULTS["ramp_s"],
             max_rate: float = DEFAULTS["max_rate"], zeta0=None, t_start: float = 0.0):
    """Integrate ``zetadot = gain * grad phi`` along ``task``; returns a dict of the plan's fields.

    Parameters
    ----------
    gain : float
        [m^2/s] the gain k of eq. (23).
    w_stroke, d_stroke, w_reach, d_reach : float
        Weights (dimensionless) and widths [m] of the stroke and reach penalty terms of phi.
    fd_step : float
        [m] step of the central difference for grad phi.
    substeps : int
        Heun sub-steps per 1 ms sample interval.
    ramp_s : float
        [s] the gain rises smoothly from 0 over this time, so that the motion starts at rest.
    max_rate : float
        [m/s] cap on each |zetadot_i| of the flow (a numerical safeguard against the reach barrier's steep
        gradient times a high gain; 1 m/s is ~6 times the speed limit, so the reference still exceeds it).
    zeta0 : (3,) array_like, optional
        [m] start; default ``task.start_zeta``.
    t_start : float
        [s] where the flow starts (0: the whole path; later: the rest of the path from ``zeta0`` there,
        sampled at the task's 1 ms samples from ``t_start``).

    """
    _require_positive(gain=gain, d_stroke=d_stroke, d_reach=d_reach, fd_step=fd_step, max_rate=max_rate)
    if int(substeps) < 1:
        raise ValueError(f"substeps must be an integer >= 1, got {substeps!r}")
    t0 = time.perf_counter()
    p = robot.params
    opts = dict(w_stroke=w_stroke, d_stroke=d_stroke, w_reach=w_reach, d_reach=d_reach)
    t = task.sample_times(PLAN_DT)
    t = t[t >= float(t_start) - 1e-9]
    n = t.size
    h = (t[1] - t[0]) / int(substeps)
    z = np.array(task.start_zeta if zeta0 is None else zeta0, dtype=float)
    Xs = task.pose(t[0] + np.arange((n - 1) * int(substeps) + 1) * h)[0]
    if _nb is not None:    # one compiled call; `_flow` (numpy) is the reference and the fallback
        zs = _nb.flow_nb(_nb.constants(p), np.ascontiguousarray(Xs, dtype=float), z, n, int(substeps), h,
                         float(gain), float(ramp_s), float(fd_step), float(max_rate),
                         np.array([w_stroke, d_stroke, w_reach, d_reach], dtype=float))
    else:
        zs = _flow(p, Xs, z, n, int(substeps), h, gain, ramp_s, fd_step, max_rate, opts)
    # the plan: the integrated positions, their rates and accelerations by central differences
    zeta = zs
    zetadot = np.gradient(zs, t, axis=0)
    zetaddot = np.gradient(zetadot, t, axis=0)
    return dict(t=t, zeta=zeta, zetadot=zetadot, zetaddot=zetaddot, nit=(n - 1) * int(substeps),
                success=True, message="integrated", planning_time_s=time.perf_counter() - t0,
                settings=dict(gain=gain, substeps=int(substeps), fd_step=fd_step, ramp_s=ramp_s, max_rate=max_rate,
                              **opts),
                diagnostics={"final_rate_m_s": np.abs(zetadot[-1]).tolist()})
