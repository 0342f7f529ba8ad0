"""The admissible zeta-acceleration interval of ``action_mode="acceleration"``, compiled (optional ``fast`` extra).

The numpy reference is :class:`pkm_env.envs.action_modes.AccelerationMode` (its docstring has the rule):
stroke, then speed, then the acceleration box, then the zeta force limit at the step's start and its K
sub-samples, the forces an affine map of the step's constant zetaddot (``F0`` at zero zetaddot at every
sample, ``L`` from the three unit zetaddots at the first and the last sample, linear in between).

:func:`interval_nb` evaluates the robot (:func:`~pkm_env.evaluator.numba_backend.sample`, inlined) at the
same K + 7 samples per env as the reference, organised as the env step (``pkm_env.envs._numba_step``):
per block of :data:`B` envs, every per-env quantity in a row of one scratch vector ``W[row * B + j]``,
the path and ``u(alpha)`` computed once per sample (shared by its zero and unit zetaddots) and each
evaluation a loop over the block's envs without branches, which LLVM vectorises; then a scalar loop per
env intersects the intervals. ``tests/pkm_env/test_action_modes.py`` checks it against the numpy code.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import cache
from .numba_backend import FM, quintic_nb, rotate, sample, unpack_robot

__all__ = ["interval_nb", "AM_FIELDS", "B"]

#: the layout of ``am``, the constants of :func:`interval_nb`
AM_FIELDS = ("dt", "vmax", "decel", "amax", "zmax", "fmax1", "fmax2", "fmax3", "viscous1", "viscous2", "viscous3",
             "reach_guard", "kappa_guard")
#: envs per block (see the module docstring)
B = 16
#: rows of W per env: the start state (zeta, zetadot: 3 each), the task (X0, dX: 3 each), start time,
#: 1 / duration, u(alpha_ref) and alpha_ref, the guard flags (GD: all samples guarded, LOK: the unit
#: evaluations valid), the sample's path (position, u(alpha), rates, accelerations)
ZE0, ZD0, XS0, DX0 = 0, 3, 6, 9
TS, IT, EX, EY, AREF, GD, LOK = 12, 13, 14, 15, 16, 17, 18
PX, PY, PEX, PEY, PXD0, PXDD0 = 19, 20, 21, 22, 23, 26
#: the current sample's zero-zetaddot forces and validity (CF..CF+3), and its force changes per unit
#: zetaddot e (UF + 3 e + i, i the force): compile-time rows, so that LLVM proves the loops' stores
#: disjoint from their loads and vectorises them; copied per sample into the arrays Fs and Ls
CF, UF = 29, 33
NROWS = 42
#: ``action_modes.TURN_FACTOR`` (the strongest braking of the stroke rule in units of its deceleration; tested equal)
TURN_FACTOR = 4.0
#: ``action_modes.TURN_GAP`` and ``TURN_FLOOR`` (the turning point beyond zmax, and the least gap to it; tested equal)
TURN_GAP = 0.5e-9
TURN_FLOOR = 1e-15


@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def _upper_stroke(z, v, dt, zmax, decel):
    """``action_modes._upper_stroke`` for one axis."""
    r = zmax - z - 0.5 * v * dt
    if r >= 0.0:
        half = 0.5 * decel * dt
        return (-half + math.sqrt(half * half + 2.0 * decel * r) - v) / dt
    return max(-v * v / (2.0 * max(zmax * (1.0 + TURN_GAP) - z, TURN_FLOOR * zmax)), -TURN_FACTOR * decel)


@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def _combine(plo, phi, slo, shi):
    """``action_modes.combine`` for one axis."""
    if slo > shi:
        slo = shi = 0.5 * (slo + shi)
    return min(max(slo, plo), phi), min(max(shi, plo), phi)


@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def _forces(kc, W, j, s, hs, u0, u1, u2, rg, kg):
    """The zeta forces of block env ``j`` at ``s`` [s] after the step's start, zetaddot ``(u0, u1, u2)``.

    The path at the sample is in W's rows PX..PXDD0 (:func:`interval_nb`), the state moves with the
    zetaddot (``zeta + zetadot s + u s^2 / 2``, ``zetadot + u s``; ``hs = s^2 / 2``). Returns ``valid,
    guarded, F1, F2, F3`` (valid: reachable and not singular; guarded: also above the reach and
    rigidity guards ``rg`` [m], ``kg``).
    """
    reach, kap, _det, singular, _e0, _e1, _e2, f0, f1, f2, _t0, _t1, _t2, q0, q1, q2 = sample(
        kc, W[PX * B + j], W[PY * B + j], W[PEX * B + j], W[PEY * B + j],
        W[PXD0 * B + j], W[(PXD0 + 1) * B + j], W[(PXD0 + 2) * B + j],
        W[PXDD0 * B + j], W[(PXDD0 + 1) * B + j], W[(PXDD0 + 2) * B + j],
        W[ZE0 * B + j] + W[ZD0 * B + j] * s + u0 * hs, W[(ZE0 + 1) * B + j] + W[(ZD0 + 1) * B + j] * s + u1 * hs,
        W[(ZE0 + 2) * B + j] + W[(ZD0 + 2) * B + j] * s + u2 * hs,
        W[ZD0 * B + j] + u0 * s, W[(ZD0 + 1) * B + j] + u1 * s, W[(ZD0 + 2) * B + j] + u2 * s, u0, u1, u2)
    valid = reach & (not singular)      # no short-circuit: no branches in the vectorised loops
    rmin, rmax = kc.reach_min, kc.reach_max
    d0, d1, d2 = math.sqrt(q0), math.sqrt(q1), math.sqrt(q2)
    mg = min(min(min(d0 - rmin, rmax - d0), min(d1 - rmin, rmax - d1)), min(d2 - rmin, rmax - d2))
    return valid, valid & (mg >= rg) & (kap >= kg), f0, f1, f2


@njit(cache=True, fastmath=FM, error_model="numpy")
def interval_nb(kv, offsets, action, zeta, zd, step_idx, X0, dX, T, am, acc, infeasible):
    """``AccelerationMode.accelerations`` of every env: the zetaddot that ``action`` selects, and the flag.

    kv : ``np.array(kc)`` of the :class:`pkm_env.evaluator.RobotConstants` of the robot without friction
    (``action_modes.without_friction``: the friction enters through ``am``); offsets : (K,) [s] the
    sub-samples after the step's start; action : (n, 3) in [-1, 1] (clipped here); zeta, zd : (n, 3)
    [m], [m/s] the state; step_idx : (n,) int; X0, dX : (n, 3) [m, m, rad] the task's start pose and its
    change; T : (n,) [s] its duration; am : the constants of :data:`AM_FIELDS`. Writes ``acc`` (n, 3)
    [m/s^2] and ``infeasible`` (n,) bool (the force limit not guaranteed).
    """
    kc = unpack_robot(kv)
    n, K = action.shape[0], offsets.shape[0]
    P = K + 1
    dt, vmax, decel, amax, zmax, rg, kg = am[0], am[1], am[2], am[3], am[4], am[11], am[12]
    inf = np.inf
    W = np.empty(NROWS * B)
    Fs = np.empty((P, 4, B))            # per sample: zero-zetaddot forces and validity
    Ls = np.empty((2, 3, 3, B))         # [first/last sample, force i, unit m]: dF_i per unit zetaddot_m
    klo, khi, flo, fhi, Lr = np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    for b0 in range(0, n, B):
        nb = min(B, n - b0)
        big = False             # some env turns by >= 0.1 rad within the step: cos/sin needed
        for j in range(nb):     # the state and the task (scalar)
            i = b0 + j
            t0, iT = step_idx[i] * dt, 1.0 / T[i]
            for m in range(3):
                W[(ZE0 + m) * B + j], W[(ZD0 + m) * B + j] = zeta[i, m], zd[i, m]
                W[(XS0 + m) * B + j], W[(DX0 + m) * B + j] = X0[i, m], dX[i, m]
            a_ref = X0[i, 2] + quintic_nb(min(max(t0 * iT, 0.0), 1.0))[0] * dX[i, 2]
            end = X0[i, 2] + quintic_nb(min(max((t0 + offsets[K - 1]) * iT, 0.0), 1.0))[0] * dX[i, 2]
            big = big or abs(end - a_ref) >= 0.099
            W[TS * B + j], W[IT * B + j], W[AREF * B + j] = t0, iT, a_ref
            W[EX * B + j], W[EY * B + j] = math.cos(a_ref), math.sin(a_ref)
            W[GD * B + j], W[LOK * B + j] = 1.0, 1.0
        for p in range(P):
            s = 0.0 if p == 0 else offsets[p - 1]
            hs = 0.5 * s * s
            for j in range(nb):         # the path at the sample (vectorised)
                iT = W[IT * B + j]
                sq, ds, dds = quintic_nb(min(max((W[TS * B + j] + s) * iT, 0.0), 1.0))
                dsT, ddsT = ds * iT, dds * (iT * iT)
                d0, d1, d2 = W[DX0 * B + j], W[(DX0 + 1) * B + j], W[(DX0 + 2) * B + j]
                W[PX * B + j] = W[XS0 * B + j] + sq * d0
                W[PY * B + j] = W[(XS0 + 1) * B + j] + sq * d1
                W[PXD0 * B + j], W[(PXD0 + 1) * B + j], W[(PXD0 + 2) * B + j] = dsT * d0, dsT * d1, dsT * d2
                W[PXDD0 * B + j], W[(PXDD0 + 1) * B + j], W[(PXDD0 + 2) * B + j] = ddsT * d0, ddsT * d1, ddsT * d2
                W[PEX * B + j], W[PEY * B + j] = rotate(W[EX * B + j], W[EY * B + j],
                                                        W[(XS0 + 2) * B + j] + sq * d2 - W[AREF * B + j])
            if big:
                for j in range(nb):
                    al = W[(XS0 + 2) * B + j] + quintic_nb(min(max((W[TS * B + j] + s) * W[IT * B + j], 0.0),
                                                               1.0))[0] * W[(DX0 + 2) * B + j]
                    if abs(al - W[AREF * B + j]) >= 0.1:
                        W[PEX * B + j], W[PEY * B + j] = math.cos(al), math.sin(al)
            for j in range(nb):         # zero zetaddot (vectorised)
                ok, gi, f0, f1, f2 = _forces(kc, W, j, s, hs, 0.0, 0.0, 0.0, rg, kg)
                W[CF * B + j], W[(CF + 1) * B + j], W[(CF + 2) * B + j] = f0, f1, f2
                W[(CF + 3) * B + j] = 1.0 if ok else 0.0
                W[GD * B + j] = W[GD * B + j] if gi else 0.0
            for r in range(4):
                for j in range(nb):
                    Fs[p, r, j] = W[(CF + r) * B + j]
            if p == 0 or p == K:        # the unit zetaddots
                for j in range(nb):     # unit zetaddot 0 (the stores written out here: vectorised)
                    ok, gi, f0, f1, f2 = _forces(kc, W, j, s, hs, 1.0, 0.0, 0.0, rg, kg)
                    W[GD * B + j] = W[GD * B + j] if gi else 0.0
                    W[LOK * B + j] = W[LOK * B + j] if ok & (W[(CF + 3) * B + j] != 0.0) else 0.0
                    W[(UF + 0) * B + j] = f0 - W[CF * B + j]
                    W[(UF + 1) * B + j] = f1 - W[(CF + 1) * B + j]
                    W[(UF + 2) * B + j] = f2 - W[(CF + 2) * B + j]
                for j in range(nb):     # unit zetaddot 1 (the stores written out here: vectorised)
                    ok, gi, f0, f1, f2 = _forces(kc, W, j, s, hs, 0.0, 1.0, 0.0, rg, kg)
                    W[GD * B + j] = W[GD * B + j] if gi else 0.0
                    W[LOK * B + j] = W[LOK * B + j] if ok & (W[(CF + 3) * B + j] != 0.0) else 0.0
                    W[(UF + 3) * B + j] = f0 - W[CF * B + j]
                    W[(UF + 4) * B + j] = f1 - W[(CF + 1) * B + j]
                    W[(UF + 5) * B + j] = f2 - W[(CF + 2) * B + j]
                for j in range(nb):     # unit zetaddot 2 (the stores written out here: vectorised)
                    ok, gi, f0, f1, f2 = _forces(kc, W, j, s, hs, 0.0, 0.0, 1.0, rg, kg)
                    W[GD * B + j] = W[GD * B + j] if gi else 0.0
                    W[LOK * B + j] = W[LOK * B + j] if ok & (W[(CF + 3) * B + j] != 0.0) else 0.0
                    W[(UF + 6) * B + j] = f0 - W[CF * B + j]
                    W[(UF + 7) * B + j] = f1 - W[(CF + 1) * B + j]
                    W[(UF + 8) * B + j] = f2 - W[(CF + 2) * B + j]
                q = 0 if p == 0 else 1
                for e in range(3):
                    for r in range(3):
                        for j in range(nb):
                            Ls[q, r, e, j] = W[(UF + 3 * e + r) * B + j]
        for j in range(nb):             # the intervals (scalar)
            i = b0 + j
            for m in range(3):
                z, v = zeta[i, m], zd[i, m]
                lo, hi = -_upper_stroke(-z, -v, dt, zmax, decel), _upper_stroke(z, v, dt, zmax, decel)
                lo, hi = _combine(lo, hi, (-vmax - v) / dt, (vmax - v) / dt)
                klo[m], khi[m] = _combine(lo, hi, -amax, amax)
                flo[m], fhi[m] = -inf, inf
            lok = W[LOK * B + j] != 0.0
            for p in range(P):
                if not (lok and Fs[p, 3, j] != 0.0):
                    continue            # a singular or unreachable sample constrains nothing (numpy: non-finite)
                s = 0.0 if p == 0 else offsets[p - 1]
                w = s / offsets[K - 1]
                for rr in range(3):
                    for jj in range(3):
                        Lr[jj] = Ls[0, rr, jj, j] + w * (Ls[1, rr, jj, j] - Ls[0, rr, jj, j])
                    Lr[rr] += am[8 + rr] * s
                    f_0 = Fs[p, rr, j] + am[8 + rr] * zd[i, rr]
                    dhi, dlo = 0.0, 0.0
                    for jj in range(3):
                        if jj != rr:
                            x, y = Lr[jj] * klo[jj], Lr[jj] * khi[jj]
                            dhi += max(x, y)
                            dlo += min(x, y)
                    d = Lr[rr]
                    clo, chi = -am[5 + rr] - f_0 - dlo, am[5 + rr] - f_0 - dhi
                    lo, hi = (clo / d, chi / d) if d > 0.0 else (chi / d, clo / d)
                    if d != 0.0 and abs(lo) < inf and abs(hi) < inf:
                        flo[rr], fhi[rr] = max(flo[rr], lo), min(fhi[rr], hi)
            meets = True
            for rr in range(3):
                if not (flo[rr] <= fhi[rr] and flo[rr] <= khi[rr] and fhi[rr] >= klo[rr]):
                    meets = False
                lo, hi = _combine(klo[rr], khi[rr], flo[rr], fhi[rr])
                a = min(max(action[i, rr], -1.0), 1.0)
                pv = min(max(0.0, lo), hi)
                acc[i, rr] = pv + a * (hi - pv) if a >= 0.0 else pv + a * (pv - lo)
            infeasible[i] = not (W[GD * B + j] != 0.0 and meets)


cache.guard(__name__.rsplit(".", 1)[-1], [interval_nb])
