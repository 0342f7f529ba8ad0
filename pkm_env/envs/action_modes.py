"""Action modes of the env: ``"velocity"`` (the paper's command) and ``"acceleration"`` (limit-aware).

``"acceleration"`` follows Kiemel et al. (2020, "Learning robot trajectories subject to kinematic joint
constraints"): the action in ``[-1, 1]^3`` picks each zeta's acceleration inside an interval computed from
the current state, so that the motion of the step keeps

(a) the zeta drive forces within their limit at the step's start and at each of its 1 ms sub-samples
    (the samples the env checks), with :data:`FORCE_MARGIN`, unless the path itself demands more (the
    step is then flagged, see :meth:`AccelerationMode.interval`),
(b) the zeta speeds within their limit (the speed is linear in time within a step: its end is the extreme),
(c) each carriage able to stop before its stroke end at the deceleration :attr:`AccelerationMode.decel`,
    reserved from the force budget (so a stroke termination cannot happen; proof in
    :func:`stroke_interval`).

Within a step the acceleration is constant (velocity piecewise linear, as in ``"velocity"`` mode, where
it is ``(v_command - v_previous) / dt``). The intervals are combined by priority, stroke > speed >
acceleration box > force (:func:`combine`): when the force interval is empty or disjoint from the
kinematic one (the path itself demands more than the drive can give), the acceleration is the value
nearest to the force interval (the midpoint of an empty one) that keeps stroke and speed.

The force is affine in the accelerations at a fixed state (inverse dynamics is linear in them):
:func:`zeta_force_map` evaluates it at zero acceleration at every sample and at the three unit
accelerations at the step's first and last sample, the state moving with the acceleration (a secant).
The coupling of the axes (``dF_i / dzetaddot_j``, j != i, a few kg against ~433 kg on the diagonal) is
bounded over the acceleration box of the other axes (interval arithmetic), so every axis gets its own
interval and the three choices can be made independently. Cost: K + 7 robot evaluations per env-step
on top of the step's K. The compiled copy of this module's rule (same order of operations, checked
against it) is :func:`pkm_env.evaluator.interval_nb.interval_nb`.

Shapes: every function broadcasts over leading batch axes ``(...)`` (the envs); chain quantities have a
trailing axis of 3 (zeta_1..3).
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np

from ..errors import InvalidInputError
from ..evaluator import evaluate
from ..params import RobotParams

__all__ = ["ACTION_MODES", "DEFAULT_ACTION_MODE", "check_action_mode", "AccelerationMode", "Interval",
           "ForceMap", "without_friction", "stroke_interval", "speed_interval", "combine", "zeta_force_map",
           "force_interval", "map_action", "FORCE_MARGIN", "BRAKE_FRACTION", "ACCEL_BOX_FACTOR", "REACH_GUARD",
           "KAPPA_GUARD", "TURN_FACTOR", "TURN_GAP", "TURN_FLOOR",
           "check_force_margin"]

ACTION_MODES = ("velocity", "acceleration")
DEFAULT_ACTION_MODE = "velocity"
#: relative margin below the zeta force limit: covers the interpolation between the step's start and end
#: and the state's dependence on the chosen acceleration (the prediction coasts)
FORCE_MARGIN = 0.02
#: the braking deceleration reserved for the stroke: this fraction of ``F_max / m_zz``
BRAKE_FRACTION = 0.5
#: the acceleration box of every axis: +- this factor times ``F_max / m_zz``
ACCEL_BOX_FACTOR = 2.0
#: [m] reach margin and [1] kappa_inv below which the force prediction is not trusted (the link speeds
#: grow like 1 / sqrt(margin) at the reach limit, the efforts like 1 / kappa_inv at a type II singularity)
REACH_GUARD = 1e-3
KAPPA_GUARD = 1e-3
#: the strongest braking the stroke rule asks for, in units of its deceleration D: the acceleration box
TURN_FACTOR = ACCEL_BOX_FACTOR / BRAKE_FRACTION
#: where the stroke rule's turning bound puts the turning point, beyond its zmax (relative): a carriage that
#: round-off left at the end with a tiny outward speed turns there (see :func:`stroke_interval`) ...
TURN_GAP = 0.5e-9
#: ... and the least gap to it the bound assumes (relative to zmax: ~5 ulps of a 0.3 m stroke)
TURN_FLOOR = 1e-15


def check_force_margin(force_margin, action_mode: str) -> float:
    """Validate ``force_margin`` (None: :data:`FORCE_MARGIN`) and return it as a float in ``[0, 0.5]``.

    A margin other than the default needs ``action_mode="acceleration"`` (the velocity mode has no interval).
    """
    if force_margin is None:
        return FORCE_MARGIN
    if isinstance(force_margin, bool) or not isinstance(force_margin, (int, float, np.integer, np.floating)) \
            or not 0.0 <= float(force_margin) <= 0.5:
        raise InvalidInputError(f"force_margin: the acceleration mode's relative force margin must be a number in "
                                f"[0, 0.5] (None: {FORCE_MARGIN}), got {force_margin!r}")
    if action_mode != "acceleration" and float(force_margin) != FORCE_MARGIN:
        raise InvalidInputError(f"force_margin applies to action_mode='acceleration' only, got action_mode="
                                f"{action_mode!r} with force_margin={force_margin!r}")
    return float(force_margin)


def check_action_mode(action_mode) -> str:
    """Validate ``action_mode``; an unknown one raises :class:`InvalidInputError` listing the valid ones."""
    if not isinstance(action_mode, str) or action_mode not in ACTION_MODES:
        raise InvalidInputError(f"action_mode: unknown mode {action_mode!r}; valid: "
                                f"{', '.join(repr(m) for m in ACTION_MODES)}")
    return action_mode


class Interval(NamedTuple):
    """Per-axis acceleration bounds ``lo <= hi``, (..., 3) each [m/s^2]."""

    lo: np.ndarray
    hi: np.ndarray


def _upper_stroke(zeta, zd, dt, zmax, decel):
    """Largest acceleration that keeps ``zeta <= zmax`` now and a stop at ``decel`` possible later."""
    with np.errstate(all="ignore"):
        r = zmax - zeta - 0.5 * zd * dt                  # room left after a step ending at rest
        half = 0.5 * decel * dt
        u = -half + np.sqrt(half * half + 2.0 * decel * np.maximum(r, 0.0))  # largest end speed (>= 0)
        a_end = (u - zd) / dt                            # end speed u: z1 + u^2 / (2 D) = zmax
        # turning within the step. Round-off can leave a carriage at (or a few 1e-12 m beyond) zmax with a
        # speed of ~1e-9 m/s outward, where a turning point at zmax asks for ~1e280 m/s^2 (and the box, its
        # cap, for twice the force limit). So the turning point is TURN_GAP * zmax beyond zmax (within the
        # judge's stroke: the env's zmax is 1e-9 inside it, LIMIT_FACTOR 1e-9 outside): there that asks
        # v^2 / (2 TURN_GAP zmax) ~ 1e-7 m/s^2, and at most D wherever z + v^2 / (2 D) is within it. The gap is
        # at least TURN_FLOOR * zmax (a few ulps), for the last bit of round-off. At most the acceleration box.
        gap = np.maximum(zmax * (1.0 + TURN_GAP) - zeta, TURN_FLOOR * zmax)
        a_turn = np.maximum(-zd * zd / (2.0 * gap), -TURN_FACTOR * decel)
    return np.where(r >= 0.0, a_end, a_turn)


def stroke_interval(zeta, zd, dt: float, zmax: float, decel: float) -> Interval:
    """Accelerations of one step that keep each carriage able to stop inside ``[-zmax, zmax]``.

    zeta, zd : (..., 3) [m], [m/s]; dt [s]; zmax [m]; decel : the braking deceleration D [m/s^2].
    Returns :class:`Interval` (..., 3) [m/s^2].

    Upper end (the lower one by symmetry): with ``E = zeta + max(zetadot, 0)^2 / (2 D)``, the invariant
    ``E <= zmax`` holds at rest at the start. A constant acceleration ``a >= -D`` makes ``E`` grow while
    zetadot > 0 (``dE/dt = zetadot (1 + a / D)``), so the step is safe iff ``E <= zmax`` where the positive
    speed ends: at the step's end (``zeta1 + v1^2 / (2D) = zmax`` solved for ``v1 >= 0``) or, if the
    carriage turns within the step, at the turning point (``zeta + zetadot^2 / (2 |a|) <= zmax``). Both
    conditions are monotone in ``a``, so they give an upper bound; ``a = -D`` always satisfies them when
    the invariant holds (the bound is ``>= -D``), and the end state satisfies the invariant again.
    Round-off can break the invariant by ~1e-17 m at the end itself, where a turning point at zmax would ask
    for any acceleration; so the turning bound puts it :data:`TURN_GAP` ``* zmax`` beyond zmax (a carriage
    left there at ~1e-9 m/s outward then needs ~1e-7 m/s^2, not the acceleration box), still inside the
    judge's stroke (:data:`pkm_env.limits.LIMIT_FACTOR`).
    """
    hi = _upper_stroke(zeta, zd, dt, zmax, decel)
    lo = -_upper_stroke(-zeta, -zd, dt, zmax, decel)
    return Interval(lo, hi)


def speed_interval(zd, dt: float, vmax: float) -> Interval:
    """Accelerations that keep ``abs(zetadot) <= vmax`` over the step (its end is the extreme).

    zd : (..., 3) [m/s]; dt [s]; vmax [m/s]. Returns :class:`Interval` (..., 3) [m/s^2].
    """
    zd = np.asarray(zd, dtype=float)
    return Interval((-vmax - zd) / dt, (vmax - zd) / dt)


def combine(primary: Interval, secondary: Interval) -> Interval:
    """``primary`` narrowed to ``secondary`` where they overlap, else to ``primary``'s point nearest to it.

    An empty ``secondary`` (``lo > hi``) is first shrunk to the midpoint of its bounds (the value that
    violates both of them least). The result always lies in ``primary``, so constraints combined in
    order of priority are never traded against a later one. (..., 3) arrays [m/s^2].
    """
    slo, shi = secondary
    empty = slo > shi
    with np.errstate(invalid="ignore"):
        mid = 0.5 * (slo + shi)                     # NaN only for (-inf, inf), which is not empty
    slo, shi = np.where(empty, mid, slo), np.where(empty, mid, shi)
    plo, phi = primary
    return Interval(np.clip(slo, plo, phi), np.clip(shi, plo, phi))


class ForceMap(NamedTuple):
    """The zeta forces along a step as a map of its acceleration (see :func:`zeta_force_map`)."""

    F0: np.ndarray            #: (..., P, 3) [N] at zero acceleration
    L: np.ndarray             #: (..., P, 3, 3) [kg] ``L[..., i, j]``: change of F_i per unit zetaddot_j
    guarded: np.ndarray       #: (...) bool: every evaluation finite, reach margin and kappa_inv above the guards


def without_friction(params: RobotParams) -> RobotParams:
    """``params`` with the friction of every actuated joint set to zero (for :func:`zeta_force_map`)."""
    return dataclasses.replace(params, friction_coulomb=(0.0,) * 6, friction_viscous=(0.0,) * 6)


def zeta_force_map(params: RobotParams, X, Xd, Xdd, zeta, zd, s) -> ForceMap:
    """The zeta forces at the times ``s`` of a step as an affine map of its constant acceleration.

    ``F0`` is evaluated at every sample at zero acceleration; ``L`` at the first and the last sample at
    the three unit accelerations ``e_m``, the state moving with them (``zeta + zd s + a s^2 / 2``,
    ``zd + a s``), and linearly interpolated in ``s`` in between. Inverse dynamics is linear in the
    accelerations at a fixed state, and the state's change within a step (< 0.1 mm, < 0.02 m/s) enters as
    a secant, exact at ``a = e_m``. By the evaluator's numpy backend (:func:`pkm_env.evaluator.evaluate`);
    pass ``params`` through :func:`without_friction` (the caller adds the friction).

    X, Xd, Xdd : (..., P, 3) the path at the times s [m, m, rad] and rates; zeta, zd : (..., 3) [m], [m/s]
    at the step's start; s : (P,) [s] after the start, increasing. Returns :class:`ForceMap`.
    """
    s = np.asarray(s, dtype=float)
    zeta, zd = np.asarray(zeta, dtype=float), np.asarray(zd, dtype=float)
    X, Xd, Xdd = (np.asarray(a, dtype=float) for a in (X, Xd, Xdd))
    z0 = zeta[..., None, :] + zd[..., None, :] * s[:, None]                   # (..., P, 3) coasting
    v0 = np.broadcast_to(zd[..., None, :], z0.shape)
    shape = np.broadcast_shapes(z0.shape, X.shape)
    ev0 = evaluate(params, *(np.broadcast_to(a, shape) for a in (X, Xd, Xdd, z0, v0)), np.zeros(shape))
    F0 = ev0.efforts[..., 3:]
    ends = [0, len(s) - 1]
    se = s[ends][:, None, None]                                                # (2, 1, 1)
    eye = np.eye(3)
    z1 = zeta[..., None, None, :] + zd[..., None, None, :] * se + eye * (0.5 * se * se)   # (..., 2, 3, 3)
    v1 = zd[..., None, None, :] + eye * se
    shape1 = shape[:-2] + (2, 3, 3)
    ev1 = evaluate(params, *(np.broadcast_to(a[..., ends, None, :], shape1) for a in (X, Xd, Xdd)),
                   *(np.broadcast_to(a, shape1) for a in (z1, v1, eye)))
    with np.errstate(invalid="ignore"):
        Le = np.swapaxes(ev1.efforts[..., 3:] - F0[..., ends, None, :], -1, -2)   # (..., 2, 3, 3) [i, m]
        w = ((s - s[0]) / (s[-1] - s[0]) if len(s) > 1 else np.zeros(1))[:, None, None]
        L = Le[..., :1, :, :] + w * (Le[..., 1:, :, :] - Le[..., :1, :, :])
        guarded = _guarded(ev0, F0).all(-1) & _guarded(ev1, ev1.efforts[..., 3:]).all((-1, -2))
    return ForceMap(F0, L, guarded)


def _guarded(ev, F):
    """Samples (...) with finite forces, reach margin >= REACH_GUARD and kappa_inv >= KAPPA_GUARD."""
    return np.isfinite(F).all(-1) & (ev.margin.min(-1) >= REACH_GUARD) & (ev.kappa >= KAPPA_GUARD)


def force_interval(F0, L, box: Interval, fmax) -> Interval:
    """Accelerations that keep ``abs(F0 + L a) <= fmax`` on every axis, the other axes anywhere in ``box``.

    F0 : (..., P, 3) [N] and L : (..., P, 3, 3) [kg] at P points of the step (see :func:`zeta_force_map`);
    box : :class:`Interval` (..., 3) [m/s^2] holding the accelerations the other axes may take; fmax : (3,)
    or (..., 3) [N]. Row i: ``F0_i + L_ii a_i + sum_{j != i} L_ij a_j``, the sum bounded over ``box``.
    Points with non-finite terms (singular or unreachable) constrain nothing. Returns the intersection
    over the points, (..., 3); empty (``lo > hi``) where the limits cannot be met.
    """
    lo_b, hi_b = (np.asarray(b)[..., None, None, :] for b in box)             # (..., 1, 1, 3) over j
    diag = np.diagonal(L, axis1=-2, axis2=-1)                                 # (..., P, 3)
    with np.errstate(invalid="ignore", over="ignore"):
        off = L - diag[..., None] * np.eye(3)
        d_hi = np.maximum(off * lo_b, off * hi_b).sum(-1)                     # (..., P, 3)
        d_lo = np.minimum(off * lo_b, off * hi_b).sum(-1)
        fmax = np.asarray(fmax, dtype=float)[..., None, :]
        c_lo, c_hi = -fmax - F0 - d_lo, fmax - F0 - d_hi                       # c_lo <= diag a <= c_hi
        pos = diag > 0.0
        lo = np.where(pos, c_lo / diag, c_hi / diag)
        hi = np.where(pos, c_hi / diag, c_lo / diag)
        ok = np.isfinite(lo) & np.isfinite(hi) & (diag != 0.0) & np.isfinite(F0) & np.isfinite(L).all(-1)
    lo = np.where(ok, lo, -np.inf).max(axis=-2)
    hi = np.where(ok, hi, np.inf).min(axis=-2)
    return Interval(lo, hi)


def map_action(action, interval: Interval) -> np.ndarray:
    """The acceleration that ``action`` in [-1, 1] selects: -1 lower bound, +1 upper bound, 0 no change.

    0 maps to zero acceleration (the speed held) where the interval contains it, else to the bound
    nearest to zero; the map is linear on each side of that pivot. action : (..., 3) in [-1, 1];
    interval : (..., 3) each [m/s^2]. Returns (..., 3) [m/s^2].
    """
    lo, hi = interval
    pivot = np.clip(0.0, lo, hi)
    return np.where(action >= 0.0, pivot + action * (hi - pivot), pivot + action * (pivot - lo))


class AccelerationMode:
    """The admissible interval of one robot at one control period (constants built once per env).

    Parameters
    ----------
    params : RobotParams
        The robot (its zeta force limits, reflected inertia and friction).
    dt : float
        Control period [s].
    force_margin : float
        Relative margin below the zeta force limit (default :data:`FORCE_MARGIN`); a larger one keeps room
        for a model error of the true robot (the env's ``force_margin``, :func:`check_force_margin`).

    Attributes
    ----------
    decel : float
        [m/s^2] braking deceleration of the stroke rule: ``BRAKE_FRACTION * F_max / m_zz`` (0.58 for the
        prototype: 25 mm to stop from full speed), at most ``vmax / dt``.
    amax : float
        [m/s^2] the acceleration box ``+- ACCEL_BOX_FACTOR * F_max / m_zz`` (2.3 for the prototype).
    fmax : (3,) ndarray
        [N] the force bound used: ``(1 - force_margin) * limit - Coulomb friction``.

    """

    def __init__(self, params: RobotParams, dt: float, force_margin: float = FORCE_MARGIN):
        p = params
        self.force_margin = check_force_margin(force_margin, "acceleration")
        self.params, self.dt = without_friction(p), float(dt)
        m_zz = p.m1 + p.m2 + p.m3 + p.drive_mass_zeta
        self.vmax, self.zmax = p.zeta_speed_limit, p.zeta_max * (1.0 - 1e-9)
        limit = p.effort_limit_array[3:]
        a_f = float(np.min(limit)) / m_zz if m_zz > 0 else math.inf
        self.decel = min(BRAKE_FRACTION * a_f, self.vmax / self.dt)
        self.amax = max(ACCEL_BOX_FACTOR * a_f, self.decel)
        self.fmax = (1.0 - self.force_margin) * limit - np.asarray(p.friction_coulomb)[3:]
        self.viscous = np.asarray(p.friction_viscous)[3:]
        if not math.isfinite(self.decel) or self.decel <= 0.0:
            raise InvalidInputError(f"action_mode='acceleration' needs a finite zeta force limit and mass, "
                                    f"got limit {limit} N and m_zz {m_zz} kg")

    def kinematic_interval(self, zeta, zd) -> Interval:
        """Stroke, then speed, then the acceleration box (by priority), (..., 3) [m/s^2]."""
        box = Interval(np.full(np.shape(zd), -self.amax), np.full(np.shape(zd), self.amax))
        kin = combine(stroke_interval(zeta, zd, self.dt, self.zmax, self.decel), speed_interval(zd, self.dt, self.vmax))
        return combine(kin, box)

    def interval(self, zeta, zd, X, Xd, Xdd, s):
        """The admissible interval of every axis for the next step, and whether its force bound holds.

        zeta, zd : (..., 3) [m], [m/s], the state at the step's start; X, Xd, Xdd : (..., P, 3) the path at
        the times ``s`` (P,) [s] after the step's start (the env: 0 and its 1 ms sub-samples) [m, m, rad]
        and rates. Returns ``(interval, guaranteed)``: :class:`Interval` (..., 3) [m/s^2] and (...) bool,
        False where the force interval was empty on some axis or the prediction not guarded
        (:class:`ForceMap`): the acceleration then keeps stroke and speed and is the least force-violating.
        """
        zeta, zd = np.asarray(zeta, dtype=float), np.asarray(zd, dtype=float)
        kin = self.kinematic_interval(zeta, zd)
        fm = zeta_force_map(self.params, X, Xd, Xdd, zeta, zd, s)
        s = np.asarray(s, dtype=float)[:, None]                                # (P, 1)
        F0 = fm.F0 + self.viscous * (zd[..., None, :] + 0.0 * s)               # viscous: fv (zd + a s)
        L = fm.L + (self.viscous * s)[..., None] * np.eye(3)
        force = force_interval(F0, L, kin, self.fmax)
        meets = (force.lo <= force.hi) & (force.lo <= kin.hi) & (force.hi >= kin.lo)
        return combine(kin, force), fm.guarded & meets.all(-1)

    def accelerations(self, action, zeta, zd, X, Xd, Xdd, s):
        """The zetaddot (..., 3) [m/s^2] that ``action`` (..., 3, in [-1, 1]) selects, and the guarantee flag.

        See :meth:`interval` for the arguments and the flag.
        """
        interval, guaranteed = self.interval(zeta, zd, X, Xd, Xdd, s)
        return map_action(np.asarray(action, dtype=float), interval), guaranteed
