"""The control step of :class:`pkm_env.envs._core.Core` compiled with numba (optional ``fast`` extra).

The stages of ``_core.Core``'s numpy step (apply the action, evaluate the sub-samples, accumulate the
episode's running scores, reward), fused into loops over envs and sub-samples so that an env-step costs
well under a microsecond instead of a few hundred numpy calls. The robot at a sub-sample is the
evaluator's :func:`pkm_env.evaluator.numba_backend.sample` (inlined), the reward the very function of
:mod:`pkm_env.envs._reward` that the numpy step calls, compiled here. The sub-sample code has no
branches, so that LLVM vectorises the loop over a block of envs (:func:`step_nb`), and ``u(alpha)``
along a control step is rotated from its first sub-sample by a Taylor series
(:func:`~pkm_env.evaluator.numba_backend.rotate`), so a sub-sample needs no trigonometric call.
``tests/pkm_env/test_env_api.py`` and ``tests/pkm_env/test_evaluator.py`` check that both backends give
the same observations, rewards and infos. Import fails cleanly without numba; the core then uses numpy.

numba's cache of these kernels is kept fresh by :func:`pkm_env.evaluator.cache.guard` (called at the
end of this module): an edit of the evaluator or of ``_reward.py`` recompiles them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .. import limits as _limits
from ..evaluator import RobotConstants, cache
from ..evaluator.numba_backend import FM, make_unpacker, quintic_nb, rotate, sample, sgn, unpack_robot
from ..limits import LIMIT_FACTOR
from . import _reward

__all__ = ["step_nb", "rest_nb", "apply_action_nb", "reward_nb"]

#: the reward of :mod:`pkm_env.envs._reward`, compiled (inlined into :func:`step_nb`)
reward_nb = njit(cache=True, fastmath=FM, error_model="numpy", inline="always")(_reward.reward_terms)
#: ``unpack_step(np.array(sc))`` is the :class:`pkm_env.envs._reward.StepConstants` ``sc`` inside a kernel
unpack_step = make_unpacker(_reward.StepConstants)

#: envs per block: the sub-sample loop runs over the envs of a block with all per-env values in rows of
#: one scratch vector ``W[row * B + j]`` (compile-time offsets: LLVM proves the rows disjoint and vectorises).
#: 16 (W: 7.8 KiB) measured ~10 % faster than 32 at 1024 envs on a loaded 2-core machine (shared caches);
#: the per-env arithmetic does not depend on B (bit-identical results)
B = 16
#: rows of W. Per env for the whole step: zeta, zetadot and zetaddot of the step (3 each), the task's start
#: pose and its change (3 each), 6 effort-ratio maxima (RA0..RA0+5), then one row each (TS..SREACH: start
#: time, 1 / duration, duration, u(alpha_ref), alpha_ref and the running maxima/minima/flags); per sub-sample:
#: u(alpha) (PEX, PEY) and the last |rho_i|^2, zeta, pose, pose rate and acceleration (3 rows each)
ZE0, V00, ACC0, XS0, DX0 = 0, 3, 6, 9, 12
RA0 = 15
(TS, IT, TI, EX, EY, AREF, KMIN, CROSS, SEXIT, UNR, ZUSE, SUSE, PREV, LKAP, LDET, VPEAK, SKMIN, SKSUM, SCOUNT,
 SSTROKE, SSPEED, SCROSS, SREACH, PEX, PEY) = range(21, 46)
D20, LZ0, PX0, PXD0, PXDD0 = 46, 49, 52, 55, 58
NROWS = 61
#: position of ``inv_effort0`` (then the other 5) in ``np.array(kc)`` (from the named layout)
_INV_EFFORT0 = RobotConstants._fields.index("inv_effort0")


@njit(cache=True, fastmath=FM, error_model="numpy")
def rest_nb(kv, X, z, L0, reach, kappa, det, d2):
    """The envs at rest at poses ``X`` (m, 3) and zeta ``z`` (m, 3), as the numpy reset (for resets).

    ``kv``: ``np.array(kc)`` of the :class:`pkm_env.evaluator.RobotConstants` ``kc``.
    Fills ``L0`` (m, 6, 3) (efforts per unit zetaddot: NaN if unreachable, inf if singular), ``reach``
    (m,), ``kappa`` (m,) (0 if unreachable), ``det`` (m,) (NaN if unreachable) and ``d2`` (m, 3).
    """
    kc = unpack_robot(kv)
    for i in range(X.shape[0]):
        ex, ey = math.cos(X[i, 2]), math.sin(X[i, 2])
        for m in range(3):
            ok, kap, dr, singular, e0, e1, e2, e3, e4, e5, _t0, _t1, _t2, q0, q1, q2 = sample(
                kc, X[i, 0], X[i, 1], ex, ey, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, z[i, 0], z[i, 1], z[i, 2],
                0.0, 0.0, 0.0, 1.0 if m == 0 else 0.0, 1.0 if m == 1 else 0.0, 1.0 if m == 2 else 0.0)
            bad = np.nan if not ok else (np.inf if singular else 0.0)
            L0[i, 0, m], L0[i, 1, m], L0[i, 2, m] = (bad, bad, bad) if bad != 0.0 else (e0, e1, e2)
            L0[i, 3, m], L0[i, 4, m], L0[i, 5, m] = (bad, bad, bad) if bad != 0.0 else (e3, e4, e5)
        reach[i] = ok
        kappa[i] = kap if ok else 0.0
        det[i] = dr if ok else np.nan
        d2[i, 0], d2[i, 1], d2[i, 2] = q0, q1, q2


@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def apply_action_nb(sc, action, i, zeta, zd, X0, dX, W, j, acc_mode, acc_in):
    """Stage 1, apply the action of env ``i``: its zeta ramp over the step into row ``j`` of ``W``.

    The command ``v1 = clip(action) vmax`` is reached linearly from ``v0`` (constant zetaddot
    ``(v1 - v0) / dt``); with ``acc_mode`` (``action_mode="acceleration"``) the zetaddot is ``acc_in[i]``
    (from :func:`pkm_env.evaluator.interval_nb.interval_nb`).
    Writes zeta, v0 and zetaddot (ZE0, V00, ACC0) and the task's start pose and
    change (XS0, DX0). Returns the number of clipped action entries.
    """
    clipped = 0
    for m in range(3):
        a = action[i, m]
        ac = min(max(a, -1.0), 1.0)
        if ac != a:
            clipped += 1
        v0 = zd[i, m]
        W[(ZE0 + m) * B + j] = zeta[i, m]
        W[(V00 + m) * B + j] = v0
        W[(ACC0 + m) * B + j] = acc_in[i, m] if acc_mode else (ac * sc.vmax - v0) / sc.dt
        W[(XS0 + m) * B + j] = X0[i, m]
        W[(DX0 + m) * B + j] = dX[i, m]
    return clipped


@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def _begin_scores(sc, i, j, W, step_idx, T, dX, X0, offsets, det_s, L0, kv, s_kmin, s_ksum, s_stroke, s_speed,
                  s_cross, s_reach):
    """The rows of the step's running scores of env ``i`` in ``W`` (on a first step, the t = 0 sample's ratios).

    Returns True if the env turns by >= 0.1 rad in this step (the Taylor rotation then needs cos/sin).
    """
    K = offsets.shape[0]
    r0max = 0.0
    for jj in range(6):
        r = 0.0
        if step_idx[i] == 0:   # the t = 0 sample with this step's zetaddot (efforts at rest: linear)
            r = abs(L0[i, jj, 0] * W[ACC0 * B + j] + L0[i, jj, 1] * W[(ACC0 + 1) * B + j]
                    + L0[i, jj, 2] * W[(ACC0 + 2) * B + j]) * kv[_INV_EFFORT0 + jj]
        W[(RA0 + jj) * B + j] = r
        r0max = max(r0max, r)
    t0 = step_idx[i] * sc.dt
    iT = 1.0 / T[i]
    W[TS * B + j], W[IT * B + j], W[TI * B + j] = t0, iT, T[i]
    a_ref = X0[i, 2] + quintic_nb(min(max((t0 + offsets[0]) * iT, 0.0), 1.0))[0] * dX[i, 2]
    W[EX * B + j], W[EY * B + j], W[AREF * B + j] = math.cos(a_ref), math.sin(a_ref), a_ref
    big = abs(X0[i, 2] + quintic_nb(min(max((t0 + offsets[K - 1]) * iT, 0.0), 1.0))[0] * dX[i, 2] - a_ref) >= 0.099
    inf = np.inf
    W[KMIN * B + j], W[CROSS * B + j], W[SEXIT * B + j], W[UNR * B + j] = inf, 0.0, 0.0, 0.0
    W[ZUSE * B + j], W[SUSE * B + j], W[PREV * B + j] = 0.0, 0.0, sgn(det_s[i])
    W[VPEAK * B + j], W[SKMIN * B + j], W[SKSUM * B + j], W[SCOUNT * B + j] = r0max, s_kmin[i], s_ksum[i], 0.0
    W[SSTROKE * B + j] = 1.0 if s_stroke[i] else 0.0
    W[SSPEED * B + j] = 1.0 if s_speed[i] else 0.0
    W[SCROSS * B + j] = 1.0 if s_cross[i] else 0.0
    W[SREACH * B + j] = 1.0 if s_reach[i] else 0.0
    return big


@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def evaluate_substep_nb(kc, W, j, s, s22):
    """Stage 2, the robot at a sub-sample ``s`` [s] after the step's start (env row ``j`` of ``W``).

    Returns ``reach, kappa, det, r0..r5`` (effort ratios: inf if singular or unreachable), the theta
    rates, zeta, zetadot and the ``|rho_i|^2``.
    """
    z0 = W[ZE0 * B + j] + W[V00 * B + j] * s + W[ACC0 * B + j] * s22
    z1 = W[(ZE0 + 1) * B + j] + W[(V00 + 1) * B + j] * s + W[(ACC0 + 1) * B + j] * s22
    z2 = W[(ZE0 + 2) * B + j] + W[(V00 + 2) * B + j] * s + W[(ACC0 + 2) * B + j] * s22
    a0, a1, a2 = W[ACC0 * B + j], W[(ACC0 + 1) * B + j], W[(ACC0 + 2) * B + j]
    zd0, zd1, zd2 = W[V00 * B + j] + a0 * s, W[(V00 + 1) * B + j] + a1 * s, W[(V00 + 2) * B + j] + a2 * s
    reach, kap, det, singular, e0, e1, e2, e3, e4, e5, td0, td1, td2, q0, q1, q2 = sample(
        kc, W[PX0 * B + j], W[(PX0 + 1) * B + j], W[PEX * B + j], W[PEY * B + j],
        W[PXD0 * B + j], W[(PXD0 + 1) * B + j], W[(PXD0 + 2) * B + j],
        W[PXDD0 * B + j], W[(PXDD0 + 1) * B + j], W[(PXDD0 + 2) * B + j],
        z0, z1, z2, zd0, zd1, zd2, a0, a1, a2)
    inf = np.inf
    sing = singular and reach
    r0 = inf if sing or not reach else abs(e0) * kc.inv_effort0
    r1 = inf if sing or not reach else abs(e1) * kc.inv_effort1
    r2 = inf if sing or not reach else abs(e2) * kc.inv_effort2
    r3 = inf if sing or not reach else abs(e3) * kc.inv_effort3
    r4 = inf if sing or not reach else abs(e4) * kc.inv_effort4
    r5 = inf if sing or not reach else abs(e5) * kc.inv_effort5
    if not reach:
        kap, det, td0, td1, td2 = 0.0, np.nan, np.nan, np.nan, np.nan
    return reach, kap, det, r0, r1, r2, r3, r4, r5, td0, td1, td2, z0, z1, z2, zd0, zd1, zd2, q0, q1, q2


@njit(cache=True, fastmath=FM, error_model="numpy", inline="always")
def _finish_env(kc, sc, i, j, W, action, zeta, zd, step_idx, T, kappa_s, det_s, margin, ratio_s, clipped_total,
                s_peak, s_kmin, s_ksum, s_count, s_stroke, s_speed, s_cross, s_reach, record, zh, vh, O, acc_mode):
    """The new state of env ``i``, stage 4 (the reward, :data:`reward_nb`) and its outputs in ``O[:, i]``."""
    vmax, dt, cap = sc.vmax, sc.dt, sc.cap
    s_peak[i] = max(s_peak[i], W[VPEAK * B + j])
    kmin_drop = s_kmin[i] - W[SKMIN * B + j]
    kmin_drop = kmin_drop if abs(kmin_drop) < np.inf else 0.0     # NaN or inf: a running minimum still at inf
    s_kmin[i], s_ksum[i] = W[SKMIN * B + j], W[SKSUM * B + j]
    s_count[i] += int(W[SCOUNT * B + j])
    s_stroke[i], s_speed[i] = W[SSTROKE * B + j] != 0.0, W[SSPEED * B + j] != 0.0
    s_cross[i], s_reach[i] = W[SCROSS * B + j] != 0.0, W[SREACH * B + j] != 0.0
    det_s[i] = W[LDET * B + j]
    kappa_s[i] = W[LKAP * B + j]
    dv2, mmin = 0.0, np.inf
    for m in range(3):
        v0 = W[(V00 + m) * B + j]
        v1 = v0 + W[(ACC0 + m) * B + j] * dt if acc_mode else min(max(action[i, m], -1.0), 1.0) * vmax
        zeta[i, m] = W[(LZ0 + m) * B + j]
        zd[i, m] = v1
        dd = math.sqrt(W[(D20 + m) * B + j])
        margin[i, m] = min(dd - kc.reach_min, kc.reach_max - dd)
        mmin = min(mmin, margin[i, m])
        dvm = (v1 - v0) / vmax
        dv2 += dvm * dvm
    peak = 0.0
    for jj in range(6):
        ra = W[(RA0 + jj) * B + j]
        ratio_s[i, jj] = min(ra, cap)
        peak = max(peak, ra)
    peak = min(peak, cap)
    step_idx[i] += 1
    if record:
        jj = min(step_idx[i], zh.shape[1] - 1)
        for m in range(3):
            zh[i, jj, m] = zeta[i, m]
            vh[i, jj, m] = zd[i, m]
    stroke_exit, unreachable = W[SEXIT * B + j] != 0.0, W[UNR * B + j] != 0.0
    crossing = W[CROSS * B + j] != 0.0
    terminated = stroke_exit or unreachable
    truncated = (not terminated) and step_idx[i] * dt >= T[i] - 1e-9
    kmin = 0.0 if crossing else W[KMIN * B + j]
    rw, t0, t1, t2, t3, t4, t5, t6, t7, t8, t9, cost, excess, low = reward_nb(
        sc, kmin, peak, W[ZUSE * B + j], W[SUSE * B + j], dv2 / 3.0, 1.0 if terminated else 0.0, kmin_drop, mmin)
    O[0, i] = rw
    O[1, i], O[2, i], O[3, i], O[4, i] = terminated, truncated, stroke_exit, unreachable
    O[5, i], O[6, i], O[7, i], O[8, i] = t0, t1, t2, t3
    O[9, i], O[10, i], O[11, i], O[12, i], O[13, i], O[14, i] = t4, t5, t6, t7, t8, t9
    O[15, i], O[16, i], O[17, i] = cost, excess, low
    O[18, i], O[19, i], O[20, i] = peak, kmin, crossing
    O[22, i], O[23, i] = clipped_total[i], step_idx[i] * dt


@njit(cache=True, fastmath=FM, error_model="numpy")
def step_nb(kv, sv, offsets, action, zeta, zd, step_idx, X0, dX, T, kappa_s, det_s, margin, ratio_s, L0,
            clipped_total, s_peak, s_kmin, s_ksum, s_count, s_stroke, s_speed, s_cross, s_reach, record, zh, vh, O,
            acc_mode, acc_in):
    """Advance all envs; writes the state in place and the step's outputs in ``O`` (25, n), rows as ``STEP_KEYS``.

    ``acc_mode``: the zetaddot of the step is ``acc_in`` (n, 3) (``action_mode="acceleration"``, from
    :func:`pkm_env.evaluator.interval_nb.interval_nb`) instead of the velocity command's ramp; ``action``
    still counts the clipping.

    ``kv, sv``: ``np.array`` of the :class:`pkm_env.evaluator.RobotConstants` and of the
    :class:`pkm_env.envs._reward.StepConstants` (unpacked here into the named tuples ``kc, sc``).
    Per block of :data:`B` envs: a scalar loop over the envs applies the actions (stage 1) and sets up
    their rows of ``W``, then per sub-sample a vectorised loop computes the path, one the robot (stage 2,
    :func:`evaluate_substep_nb`) and the running maxima/minima (stage 3), and a scalar loop over the envs
    writes the state, the reward (stage 4) and the outputs. The code of the vectorised loops that writes
    ``W`` is written out in them: moved into an inlined function it keeps its arithmetic but loses the
    vectorisation (measured 2.5x slower at 1024 envs).
    """
    kc, sc = unpack_robot(kv), unpack_step(sv)
    zmax, vmax = kc.zeta_max, sc.vmax
    ztol, vtol = zmax * LIMIT_FACTOR, vmax * LIMIT_FACTOR
    izmax, ivmax = 1.0 / zmax, 1.0 / vmax
    it0, it1, it2 = kc.inv_theta_speed0, kc.inv_theta_speed1, kc.inv_theta_speed2
    n, K = action.shape[0], offsets.shape[0]
    W = np.empty(NROWS * B)
    for b0 in range(0, n, B):
        nb = min(B, n - b0)
        big = False                     # some env turns by >= 0.1 rad in this step: cos/sin needed
        for j in range(nb):             # stage 1, apply the actions; the step's rows of W (scalar)
            i = b0 + j
            clipped = apply_action_nb(sc, action, i, zeta, zd, X0, dX, W, j, acc_mode, acc_in)
            clipped_total[i] += clipped
            O[21, i] = clipped
            if _begin_scores(sc, i, j, W, step_idx, T, dX, X0, offsets, det_s, L0, kv, s_kmin, s_ksum, s_stroke,
                             s_speed, s_cross, s_reach):
                big = True
        for k in range(K):
            s = offsets[k]
            s22 = s * s * 0.5
            for j in range(nb):         # the task's path at the sub-sample (vectorised)
                iT = W[IT * B + j]
                sq, ds, dds = quintic_nb(min(max((W[TS * B + j] + s) * iT, 0.0), 1.0))
                dsT, ddsT = ds * iT, dds * (iT * iT)
                d0, d1, d2 = W[DX0 * B + j], W[(DX0 + 1) * B + j], W[(DX0 + 2) * B + j]
                W[PX0 * B + j] = W[XS0 * B + j] + sq * d0         # no inner loop: LLVM vectorises innermost loops
                W[(PX0 + 1) * B + j] = W[(XS0 + 1) * B + j] + sq * d1
                W[(PX0 + 2) * B + j] = W[(XS0 + 2) * B + j] + sq * d2
                W[PXD0 * B + j], W[(PXD0 + 1) * B + j], W[(PXD0 + 2) * B + j] = dsT * d0, dsT * d1, dsT * d2
                W[PXDD0 * B + j], W[(PXDD0 + 1) * B + j], W[(PXDD0 + 2) * B + j] = ddsT * d0, ddsT * d1, ddsT * d2
                W[PEX * B + j], W[PEY * B + j] = rotate(W[EX * B + j], W[EY * B + j],
                                                        W[(PX0 + 2) * B + j] - W[AREF * B + j])
            if big:
                for j in range(nb):
                    a = W[(PX0 + 2) * B + j]
                    if abs(a - W[AREF * B + j]) >= 0.1:
                        W[PEX * B + j], W[PEY * B + j] = math.cos(a), math.sin(a)
            for j in range(nb):         # stage 2, the robot at the sub-sample; stage 3, running scores (vectorised)
                (reach, kap, det, r0, r1, r2, r3, r4, r5, td0, td1, td2, z0, z1, z2, zd0, zd1, zd2,
                 q0, q1, q2) = evaluate_substep_nb(kc, W, j, s, s22)
                W[RA0 * B + j] = max(W[RA0 * B + j], r0)
                W[(RA0 + 1) * B + j] = max(W[(RA0 + 1) * B + j], r1)
                W[(RA0 + 2) * B + j] = max(W[(RA0 + 2) * B + j], r2)
                W[(RA0 + 3) * B + j] = max(W[(RA0 + 3) * B + j], r3)
                W[(RA0 + 4) * B + j] = max(W[(RA0 + 4) * B + j], r4)
                W[(RA0 + 5) * B + j] = max(W[(RA0 + 5) * B + j], r5)
                smax = max(max(max(max(max(max(0.0, r0), r1), r2), r3), r4), r5)
                valid = W[TS * B + j] + s <= W[TI * B + j] + 1e-9
                W[UNR * B + j] = 1.0 if valid and not reach else W[UNR * B + j]
                W[KMIN * B + j] = min(W[KMIN * B + j], kap)
                sd = sgn(det)
                cr = sd == 0.0 or sd * W[PREV * B + j] < 0.0
                W[CROSS * B + j] = 1.0 if cr else W[CROSS * B + j]
                W[PREV * B + j] = sd
                az0, az1, az2 = abs(z0), abs(z1), abs(z2)
                out = az0 > ztol or az1 > ztol or az2 > ztol
                W[SEXIT * B + j] = 1.0 if valid and out else W[SEXIT * B + j]   # the termination: as the score
                W[SSTROKE * B + j] = 0.0 if valid and out else W[SSTROKE * B + j]
                W[ZUSE * B + j] = max(W[ZUSE * B + j], max(max(az0, az1), az2) * izmax)
                tr0, tr1, tr2 = abs(td0) * it0, abs(td1) * it1, abs(td2) * it2
                az0, az1, az2 = abs(zd0), abs(zd1), abs(zd2)
                su = max(max(max(az0, az1), az2) * ivmax, max(max(tr0 if tr0 == tr0 else 1.0,
                                                                   tr1 if tr1 == tr1 else 1.0),
                                                               tr2 if tr2 == tr2 else 1.0))
                W[SUSE * B + j] = max(W[SUSE * B + j], su)
                sp_ok = (tr0 <= LIMIT_FACTOR and tr1 <= LIMIT_FACTOR and tr2 <= LIMIT_FACTOR
                         and az0 <= vtol and az1 <= vtol and az2 <= vtol)
                W[VPEAK * B + j] = max(W[VPEAK * B + j], smax) if valid else W[VPEAK * B + j]
                W[SKMIN * B + j] = min(W[SKMIN * B + j], kap) if valid else W[SKMIN * B + j]
                W[SKSUM * B + j] += kap if valid else 0.0
                W[SCOUNT * B + j] += 1.0 if valid else 0.0
                W[SSPEED * B + j] = 0.0 if valid and not sp_ok else W[SSPEED * B + j]
                W[SCROSS * B + j] = 1.0 if valid and cr else W[SCROSS * B + j]
                W[SREACH * B + j] = 0.0 if valid and not reach else W[SREACH * B + j]
                W[LKAP * B + j], W[LDET * B + j] = kap, det
                W[D20 * B + j], W[(D20 + 1) * B + j], W[(D20 + 2) * B + j] = q0, q1, q2
                W[LZ0 * B + j], W[(LZ0 + 1) * B + j], W[(LZ0 + 2) * B + j] = z0, z1, z2
        for j in range(nb):             # new state, stage 4 the reward, outputs (scalar)
            _finish_env(kc, sc, b0 + j, j, W, action, zeta, zd, step_idx, T, kappa_s, det_s, margin, ratio_s,
                        clipped_total, s_peak, s_kmin, s_ksum, s_count, s_stroke, s_speed, s_cross, s_reach,
                        record, zh, vh, O, acc_mode)


cache.guard(__name__.rsplit(".", 1)[-1], [rest_nb, step_nb], depends=[_reward.__file__, _limits.__file__])
