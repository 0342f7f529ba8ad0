"""Expert labels for ``action_mode="acceleration"``: the action that reproduces a wanted zeta acceleration.

In the acceleration mode (:mod:`pkm_env.envs.action_modes`) the action ``a`` in [-1, 1]^3 selects each zeta's
acceleration, constant over the step, inside the admissible interval ``[lo, hi]`` of the state at the
step's start: ``map_action`` is linear on each side of the pivot ``p = clip(0, lo, hi)``,
``acc = p + a (hi - p)`` for ``a >= 0`` and ``acc = p + a (p - lo)`` for ``a < 0``. Its inverse,

``a = (acc - p) / (hi - p)`` for ``acc >= p``, ``a = (acc - p) / (p - lo)`` for ``acc < p``,

clipped to [-1, 1], is the label that makes the env execute ``acc`` wherever ``acc`` lies inside the
interval; outside it, the label is the bound nearest to ``acc`` (``clipped``). A degenerate side
(``hi == p`` or ``lo == p``) maps any ``acc`` beyond ``p`` to that side's bound (clipped unless ``acc = p``).

:class:`AccelerationLabeler` computes the interval as the env does (the step's start and its 1 ms
sub-samples along the task's path, :meth:`pkm_env.envs.action_modes.AccelerationMode.interval`) from the
state ``(zeta, zetadot)`` and the step index, so a planner or a tracking law that knows the wanted
acceleration gets the acceleration-mode action without access to the env's internals.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from pkm_env.envs.action_modes import FORCE_MARGIN, AccelerationMode, Interval
from pkm_env.evaluator import quintic_path

__all__ = ["inverse_map_action", "AccelerationLabeler", "Label", "SUB_DT"]

#: [s] the env's sub-sample period (the force checks of the interval)
SUB_DT = 1e-3


class Label(NamedTuple):
    """An acceleration-mode label: ``action`` (..., 3) in [-1, 1] and ``clipped`` (..., 3) bool."""

    action: np.ndarray
    clipped: np.ndarray


def inverse_map_action(acc, interval: Interval, *, tol: float = 1e-9) -> Label:
    """The action (..., 3) in [-1, 1] whose :func:`~pkm_env.envs.action_modes.map_action` is ``acc``.

    Parameters
    ----------
    acc : (..., 3) array_like, [m/s^2]
        The wanted zeta accelerations.
    interval : Interval
        ``lo, hi`` (..., 3) [m/s^2], ``lo <= hi``.
    tol : float
        Relative tolerance (of the interval's width) before an action beyond +-1 counts as clipped.

    Returns
    -------
    Label
        ``action`` float64 (..., 3) and ``clipped`` (..., 3) bool: True where ``acc`` lies outside the
        interval (the action is then the nearest bound's, -1 or +1).

    """
    acc = np.asarray(acc, dtype=float)
    lo, hi = (np.asarray(b, dtype=float) for b in interval)
    pivot = np.clip(0.0, lo, hi)
    up, down = hi - pivot, pivot - lo
    d = acc - pivot
    with np.errstate(divide="ignore", invalid="ignore"):
        raw = np.where(d >= 0.0, np.where(up > 0.0, d / up, np.sign(d) * np.inf),
                       np.where(down > 0.0, d / down, -np.inf))
    raw = np.where(d == 0.0, 0.0, raw)
    width = np.maximum(hi - lo, 1e-300)
    clipped = (acc > hi + tol * width) | (acc < lo - tol * width)
    return Label(np.clip(raw, -1.0, 1.0), clipped)


class AccelerationLabeler:
    """Acceleration-mode labels along one env's tasks (the env's robot and control period).

    Parameters
    ----------
    params : RobotParams
        The env's robot (``env.unwrapped.robot.params``).
    dt : float
        [s] the env's control period (a multiple of 1 ms).
    force_margin : float
        The env's ``force_margin`` (``env.unwrapped.force_margin``; default the env's default).

    """

    def __init__(self, params, dt: float, force_margin: float = FORCE_MARGIN):
        self.mode = AccelerationMode(params, dt, force_margin)
        self.dt = float(dt)
        K = int(round(self.dt / SUB_DT))
        s = np.arange(0, K + 1) * SUB_DT
        s[-1] = self.dt
        self.s = s                                   # (K+1,) [s] the step's start and its sub-samples

    def interval(self, task, k, zeta, zetadot) -> Interval:
        """The admissible interval of step(s) ``k`` of ``task`` from the state(s) ``zeta, zetadot``.

        k : int or (...) int array, the step index; zeta, zetadot : (..., 3) [m], [m/s]. Returns
        :class:`Interval` (..., 3) [m/s^2]; a batch (one episode's steps at once) equals the loop over it.
        """
        k = np.asarray(k)
        t = k[..., None] * self.dt + self.s                                      # (..., K+1)
        X, Xd, Xdd = quintic_path(task.X_start, np.asarray(task.X_end) - np.asarray(task.X_start), task.duration, t)
        interval, _ = self.mode.interval(np.asarray(zeta, float), np.asarray(zetadot, float), X, Xd, Xdd, self.s)
        return interval

    def label(self, acc, task, k, zeta, zetadot) -> Label:
        """The action that makes step(s) ``k`` of ``task`` from ``zeta, zetadot`` execute ``acc`` (..., 3) [m/s^2]."""
        return inverse_map_action(acc, self.interval(task, k, zeta, zetadot))
