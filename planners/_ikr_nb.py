"""The IKR gradient flow compiled (numba): the loop of :func:`planners.ikr.plan_ikr` in one call.

The same operations as the numpy reference (:func:`planners.ikr.phi` at the six central-difference points,
the projected gradient, the rate limits, Heun's method), written per scalar so that a plan costs one
compiled call instead of two numpy evaluations per 1 ms sub-step. Not bitwise the reference (another
order of floating-point operations): ``tests/planners/test_ikr.py`` checks the two plans agree to 1e-9 m.

``consts`` (:func:`constants`): ``ox, oy, dx, dy, gamma, sigma`` (3 each: the guide origins and
directions [m], the guide angles [rad], the working modes), then ``h, l2, l3, zeta_max`` [m].
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["constants", "flow_nb"]


def constants(params) -> np.ndarray:
    """(22,) float64: the robot's geometry in the layout the kernels read (see the module docstring)."""
    o, d = params.guide_origins, params.guide_directions
    return np.concatenate([o[:, 0], o[:, 1], d[:, 0], d[:, 1], params.gamma_array, params.sigma_array,
                           [params.h, params.l2, params.l3, params.zeta_max]]).astype(np.float64)


@njit(cache=True)
def _phi(c, X0, X1, X2, z0, z1, z2, w_stroke, d_stroke, w_reach, d_reach):
    """The value of phi (dimensionless) at the pose (X0, X1, X2) [m, m, rad] and zeta (z0, z1, z2) [m]."""
    h, l2, l3, zmax = c[18], c[19], c[20], c[21]
    z = (z0, z1, z2)
    cb = np.empty(3)
    sb = np.empty(3)
    w = np.empty(3)
    reach = True
    pen_r = 0.0
    pen_s = 0.0
    for i in range(3):
        ag = X2 + c[12 + i]
        rx = X0 - h * math.sin(ag) - (c[i] + z[i] * c[6 + i])
        ry = X1 + h * math.cos(ag) - (c[3 + i] + z[i] * c[9 + i])
        d2 = rx * rx + ry * ry
        e3 = d2 + l2 * l2 - l3 * l3
        disc = 4.0 * l2 * l2 * d2 - e3 * e3
        d = math.sqrt(d2)
        margin = min(d - abs(l2 - l3), l2 + l3 - d)
        if disc < 0.0 or margin < 0.0:
            reach = False
        if disc >= 0.0:
            theta = math.atan2(ry, rx) + c[15 + i] * math.atan2(math.sqrt(disc), e3)
            beta = math.atan2(ry - l2 * math.sin(theta), rx - l2 * math.cos(theta))
        else:
            beta = 0.0
        cb[i], sb[i], w[i] = math.cos(beta), math.sin(beta), -math.cos(beta - ag)
        s = max((abs(z[i]) - (zmax - d_stroke)) / d_stroke, 0.0)
        r = max((d_reach - margin) / d_reach, 0.0)
        pen_s += s * s
        pen_r += r * r
    rigid = 0.0
    if reach:
        a0, a1, a2 = cb[0], sb[0], w[0]
        b0, b1, b2 = cb[1], sb[1], w[1]
        e0, e1, e2 = cb[2], sb[2], w[2]
        bc0, bc1, bc2 = b1 * e2 - b2 * e1, b2 * e0 - b0 * e2, b0 * e1 - b1 * e0
        ca0, ca1, ca2 = e1 * a2 - e2 * a1, e2 * a0 - e0 * a2, e0 * a1 - e1 * a0
        ab0, ab1, ab2 = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
        det = a0 * bc0 + a1 * bc1 + a2 * bc2
        adj2 = (bc0 * bc0 + bc1 * bc1 + bc2 * bc2 + ca0 * ca0 + ca1 * ca1 + ca2 * ca2
                + ab0 * ab0 + ab1 * ab1 + ab2 * ab2)
        den = math.sqrt((3.0 + w[0] * w[0] + w[1] * w[1] + w[2] * w[2]) * adj2)
        rigid = 3.0 * abs(det) / den if den > 0.0 else math.nan
    return rigid - w_stroke * pen_s - w_reach * pen_r


@njit(cache=True)
def _rate(c, X, j, z, h_step, gain, ramp_s, fd, max_rate, opts, out):
    """The rate (3,) [m/s] of the projected, limited gradient flow at sample ``j`` from ``z`` (into ``out``)."""
    t = j * h_step
    ramp = 1.0 if (ramp_s <= 0.0 or t >= ramp_s) else 0.5 * (1.0 - math.cos(math.pi * t / ramp_s))
    zmax = c[21]
    X0, X1, X2 = X[j, 0], X[j, 1], X[j, 2]
    ws, ds, wr, dr = opts[0], opts[1], opts[2], opts[3]
    for i in range(3):
        zp = z.copy()
        zm = z.copy()
        zp[i] += fd
        zm[i] -= fd
        g = (_phi(c, X0, X1, X2, zp[0], zp[1], zp[2], ws, ds, wr, dr)
             - _phi(c, X0, X1, X2, zm[0], zm[1], zm[2], ws, ds, wr, dr)) / (2.0 * fd)
        if abs(z[i]) >= zmax - 1e-12 and g * z[i] > 0.0:
            g = 0.0
        v = min(max(gain * ramp * g, -max_rate), max_rate)
        out[i] = min(max(v, (-zmax - z[i]) / h_step), (zmax - z[i]) / h_step)


@njit(cache=True)
def flow_nb(c, X, z0, n, substeps, h_step, gain, ramp_s, fd, max_rate, opts):
    """Heun's method on ``substeps`` sub-steps per sample: zeta (n, 3) [m] at the n samples.

    X : ((n - 1) * substeps + 1, 3) the poses at the sub-steps; z0 (3,) [m] the start; opts (4,):
    w_stroke, d_stroke, w_reach, d_reach.
    """
    zmax = c[21]
    zs = np.empty((n, 3))
    z = z0.copy()
    zs[0] = z
    k1 = np.empty(3)
    k2 = np.empty(3)
    trial = np.empty(3)
    j = 0
    for i in range(1, n):
        for _ in range(substeps):
            _rate(c, X, j, z, h_step, gain, ramp_s, fd, max_rate, opts, k1)
            for a in range(3):
                trial[a] = min(max(z[a] + h_step * k1[a], -zmax), zmax)
            _rate(c, X, j + 1, trial, h_step, gain, ramp_s, fd, max_rate, opts, k2)
            for a in range(3):
                z[a] = min(max(z[a] + 0.5 * h_step * (k1[a] + k2[a]), -zmax), zmax)
            j += 1
        zs[i] = z
    return zs
