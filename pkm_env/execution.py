"""What the environment executes: the zeta motion of a sequence of velocity-mode commands, and back.

The env (``action_mode="velocity"``, :mod:`pkm_env.envs._core`) takes at each control step ``k`` of ``dt``
an action ``a_k`` in [-1, 1]^3 (float32, its action space) and reaches ``zetadot = clip(a_k) v_max`` linearly
over the step from the previous command: a constant ``zetaddot = (v_{k+1} - v_k) / dt``. This module is that
rule, written once and used by the env's own record (:meth:`Core.motion`) and by every planner, so that a
plan is a sequence of env actions and the motion the planner certifies is, to round-off, the motion the
env executes and scores (one judge, SPEC section 7):

- :func:`step_ends`: zeta and zetadot at the step ends of a command sequence (the env's arithmetic);
- :func:`record_motion`: the 1 ms record between them (the env's ``motion()``);
- :func:`execute`: both, from a state, for actions;
- :func:`actions_for`: the actions that replay a planned motion of zetadot, chosen among the float32
  neighbours of ``zetadot(t_{k+1}) / v_max`` so that the executed zeta stays on the plan's at every step end;
- :class:`State` and :func:`check_state`: a state reached mid-episode, from which a plan can start.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ._validation import as_batch
from .errors import InvalidInputError, UnreachableError
from .limits import LIMIT_FACTOR

__all__ = ["Motion", "State", "step_ends", "record_motion", "execute", "actions_for", "n_steps", "check_state",
           "check_dt", "T_EPS"]

#: [s] slack of the step count and of "t <= duration" (the env's)
T_EPS = 1e-9


class Motion(NamedTuple):
    """A zeta motion sampled at ``t``: each (N, 3) [m], [m/s], [m/s^2] (``t`` (N,) [s])."""

    t: np.ndarray
    zeta: np.ndarray
    zetadot: np.ndarray
    zetaddot: np.ndarray


class State(NamedTuple):
    """The redundant joints' state at a control-step boundary of an episode.

    ``t`` [s] (a multiple of the env's ``dt``), ``zeta`` (3,) [m], ``zetadot`` (3,) [m/s] (the last command).
    """

    t: float
    zeta: np.ndarray
    zetadot: np.ndarray


def check_state(robot, task, state, dt: float) -> State:
    """``state`` (a :class:`State`, or None for rest at ``task.start_zeta``) validated for ``task`` at ``dt``.

    Raises :class:`InvalidInputError` naming the entry when ``t`` is not a step boundary before the end
    of the path, ``zeta`` is outside the stroke or ``zetadot`` over the zeta speed limit (each with the
    tolerance of :mod:`pkm_env.limits`), and :class:`UnreachableError` when a chain cannot close at ``zeta``
    on the path's pose at ``t``.
    """
    if state is None:
        return State(0.0, np.array(task.start_zeta, float), np.zeros(3))
    if not isinstance(state, State):
        try:
            state = State(*state)
        except TypeError:
            raise InvalidInputError(f"start must be a State(t, zeta, zetadot) or None, got {state!r}") from None
    try:
        t = float(state.t)
    except (TypeError, ValueError):
        raise InvalidInputError(f"start.t must be a number of seconds, got {state.t!r}") from None
    k = round(t / dt) if math.isfinite(t) else -1
    last = n_steps(task.duration, dt)
    if not (0 <= k < last and abs(k * dt - t) <= 1e-9):
        raise InvalidInputError(f"start.t must be a control-step boundary k * dt (dt = {dt} s) in "
                                f"[0, {(last - 1) * dt:.6g}] s, got {state.t!r}")
    zeta = as_batch("start.zeta", state.zeta, (3,))
    zetadot = as_batch("start.zetadot", state.zetadot, (3,))
    if zeta.shape != (3,) or zetadot.shape != (3,):
        raise InvalidInputError(f"start.zeta and start.zetadot must have shape (3,), got {zeta.shape} and "
                                f"{zetadot.shape}")
    p = robot.params
    if np.any(np.abs(zeta) > p.zeta_max * LIMIT_FACTOR):
        raise InvalidInputError(f"start.zeta = {zeta.tolist()} m is outside the stroke +-{p.zeta_max} m")
    if np.any(np.abs(zetadot) > p.zeta_speed_limit * LIMIT_FACTOR):
        raise InvalidInputError(f"start.zetadot = {zetadot.tolist()} m/s is over the zeta speed limit "
                                f"+-{p.zeta_speed_limit} m/s")
    X = task.pose(np.array([k * dt]))[0][0]
    if np.any(robot.reachability_margin(X, zeta) < 0.0):
        raise UnreachableError(f"start.zeta = {zeta.tolist()} m: a chain cannot close at the path's pose "
                               f"{np.round(X, 4).tolist()} at t = {k * dt:.6g} s")
    return State(k * dt, zeta, zetadot)


def check_dt(dt) -> tuple[float, int]:
    """Validate the control period: a multiple of 1 ms in [1 ms, 0.1 s]. Returns ``(dt, K)`` (K sub-samples)."""
    try:
        dt = float(dt)
    except (TypeError, ValueError):
        raise InvalidInputError(f"dt must be a number of seconds, got {dt!r}") from None
    K = int(round(dt / 1e-3)) if math.isfinite(dt) else 0
    if not (1 <= K <= 100 and abs(K * 1e-3 - dt) <= 1e-12):
        raise InvalidInputError(f"dt must be a multiple of 0.001 s in [0.001, 0.1] s, got {dt!r}")
    return dt, K


def n_steps(duration: float, dt: float) -> int:
    """Control steps of an episode of ``duration`` [s] at ``dt`` [s]: ``ceil(duration / dt)`` (the env's)."""
    return int(math.ceil(float(duration) / float(dt) - T_EPS))


def step_ends(zeta0, zetadot0, v, dt: float):
    """Zeta and zetadot (S + 1, 3) at the ends of ``S`` steps of the commands ``v`` (S, 3) [m/s].

    From ``zeta0``, ``zetadot0`` (3,) [m], [m/s]; one step at a time, with the env's arithmetic
    (``zeta + v0 dt + a dt^2 / 2``, ``a = (v1 - v0) / dt``), so the ends equal the env's states.
    """
    v = np.asarray(v, dtype=float)
    z = np.empty((v.shape[0] + 1, 3))
    zd = np.empty_like(z)
    z[0], zd[0] = zeta0, zetadot0
    half = float(dt) ** 2 * 0.5
    for k in range(v.shape[0]):
        acc = (v[k] - zd[k]) / dt
        z[k + 1] = z[k] + zd[k] * dt + acc * half
        zd[k + 1] = v[k]
    return z, zd


def record_motion(t, t0: float, dt: float, zeta_ends, zetadot_ends) -> Motion:
    """The motion at times ``t`` (N,) [s] (>= ``t0``) between step ends (S + 1, 3) that start at ``t0`` [s].

    Within step ``k`` (``t0 + k dt < t <= t0 + (k + 1) dt``) the acceleration is constant; a time past
    the last step end extrapolates the last step (the env after a termination).
    """
    t = np.asarray(t, dtype=float)
    zh, vh = np.asarray(zeta_ends, float), np.asarray(zetadot_ends, float)
    S = zh.shape[0] - 1
    kk = np.clip(np.ceil((t - t0) / dt - T_EPS).astype(int) - 1, 0, S - 1)
    acc = (vh[kk + 1] - vh[kk]) / dt
    tau = (t - t0 - kk * dt)[:, None]
    zeta = zh[kk] + vh[kk] * tau + 0.5 * acc * tau * tau
    return Motion(t, zeta, vh[kk] + acc * tau, acc)


def execute(task, actions, dt: float, v_max: float, *, t0: float = 0.0, zeta0=None, zetadot0=None,
            sample_dt: float = 1e-3) -> Motion:
    """The 1 ms motion the env executes for velocity-mode ``actions`` (S, 3) from a state at ``t0`` [s].

    ``zeta0`` (3,) [m] defaults to ``task.start_zeta`` and ``zetadot0`` (3,) [m/s] to rest. Returns the
    :class:`Motion` at the task's 1 ms samples from ``t0`` to its end (``task.sample_times`` at or after
    ``t0``). The actions are clipped to [-1, 1] as the env clips them.
    """
    a = np.clip(np.asarray(actions, dtype=np.float64), -1.0, 1.0)
    zeta0 = task.start_zeta if zeta0 is None else zeta0
    zetadot0 = np.zeros(3) if zetadot0 is None else zetadot0
    zh, vh = step_ends(zeta0, zetadot0, a * v_max, dt)
    t = task.sample_times(sample_dt)
    return record_motion(t[t >= t0 - T_EPS], t0, dt, zh, vh)


def actions_for(t, zeta, zetadot, dt: float, v_max: float, *, t0: float = 0.0, zeta0=None, zetadot0=None,
                steps: int | None = None) -> np.ndarray:
    """float32 velocity-mode actions (S, 3) that replay a planned motion from its state at ``t0`` [s].

    t : (N,) [s]; zeta, zetadot : (N, 3) [m], [m/s], the plan (interpolated linearly between samples;
    exact at the step ends for a plan whose zetaddot is constant over each control step). ``zeta0``,
    ``zetadot0``: the executed state at ``t0`` (default: the plan's there). ``steps``: the number of
    steps (default: until the plan's last sample).

    Step ``k`` commands the plan's ``zetadot(t0 + (k + 1) dt) / v_max``, rounded to float32 (the env's
    action type) towards the neighbour that keeps the executed zeta nearest to the plan's at the step's
    end, so the float32 round-off does not accumulate along the path.
    """
    t = np.asarray(t, float)
    zeta, zetadot = np.asarray(zeta, float), np.asarray(zetadot, float)
    if steps is None:
        steps = n_steps(t[-1] - t0, dt)
    tk = np.minimum(t0 + dt * np.arange(1, steps + 1), t[-1])
    zp = np.stack([np.interp(tk, t, zeta[:, i]) for i in range(3)], axis=1)
    vp = np.stack([np.interp(tk, t, zetadot[:, i]) for i in range(3)], axis=1)
    z = np.array([np.interp(t0, t, zeta[:, i]) for i in range(3)]) if zeta0 is None else np.array(zeta0, float)
    v0 = np.array([np.interp(t0, t, zetadot[:, i]) for i in range(3)]) if zetadot0 is None \
        else np.array(zetadot0, float)
    if not (np.all(np.isfinite(zp)) and np.all(np.isfinite(vp))):
        raise InvalidInputError("actions_for: the planned motion must be finite")
    half = float(dt) ** 2 * 0.5
    out = np.empty((steps, 3), np.float32)
    nearest = np.clip(vp / v_max, -1.0, 1.0).astype(np.float32)
    for k in range(steps):
        a = nearest[k]
        cand = np.stack([np.nextafter(a, np.float32(-2.0)), a, np.nextafter(a, np.float32(2.0))])   # (3, 3)
        cand = np.clip(cand, np.float32(-1.0), np.float32(1.0))
        v1 = cand.astype(np.float64) * v_max
        z1 = z + v0 * dt + (v1 - v0) / dt * half
        best = np.argmin(np.abs(z1 - zp[k]), axis=0)
        j = np.arange(3)
        out[k] = cand[best, j]
        z, v0 = z1[best, j], v1[best, j]
    return out
