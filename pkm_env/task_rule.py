"""The ``random`` task rule's constants and the :class:`Task` record (SPEC section 5).

Shared by :mod:`pkm_env.tasks` (the reference grid search, ``make_task``) and :mod:`pkm_env.start_search`
(the compiled search of the same rule), so that neither imports the other's module.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InvalidInputError
from .evaluator import quintic

__all__ = ["Task", "draw_random_candidate", "rule_constants"]

_DEG = np.pi / 180.0
#: grid of the start search: points per zeta axis over the stroke, and path samples
_GRID_POINTS = 13
_PATH_SAMPLES = 31
#: the ``random`` generator: pose box and duration range (SPEC section 5), and its acceptance threshold
_RANDOM_XY = 0.15
_RANDOM_ALPHA = 60.0 * _DEG
_RANDOM_DURATION = (1.0, 3.0)
_RANDOM_MIN_BOUND = 0.05
_RANDOM_MAX_DRAWS = 200


@dataclass(frozen=True, eq=False)
class Task:
    """An end-effector path with a quintic time law and its start configuration.

    Attributes
    ----------
    task_id : str
        One of :data:`TASK_IDS`.
    seed : int or None
        The seed of a ``random`` task; None for the fixed benchmark tasks.
    duration : float
        [s] duration of the motion.
    X_start, X_end : (3,) ndarray, [m, m, rad]
        End poses of the path.
    start_zeta : (3,) ndarray, [m]
        Most rigid zeta at ``X_start`` within the stroke, on the branch (sign of ``det A_hat``) whose
        path-wise bound is larger (SPEC section 5).
    branch_sign : int
        Sign (+1 or -1) of ``det A_hat`` at the start configuration.
    branch_bound : float
        Grid estimate of the best minimum kappa_inv reachable along the path on that branch.
    other_branch_bound : float
        The same bound for the other branch (0 where that branch cannot follow the path).

    """

    task_id: str
    seed: int | None
    duration: float
    X_start: np.ndarray
    X_end: np.ndarray
    start_zeta: np.ndarray
    branch_sign: int
    branch_bound: float
    other_branch_bound: float

    def pose(self, t):
        """End-effector pose and its two time derivatives at times ``t``.

        t : (...) array_like, [s], clipped to [0, duration].
        Returns ``X, Xdot, Xddot``, each (..., 3), in [m, m, rad], per s, per s^2.
        """
        t = np.asarray(t, dtype=float)
        if not np.all(np.isfinite(t)):
            raise InvalidInputError("t: every entry must be finite")
        s, ds, dds = quintic(t / self.duration)
        d = self.X_end - self.X_start
        X = self.X_start + s[..., None] * d
        Xdot = (ds / self.duration)[..., None] * d
        Xddot = (dds / self.duration**2)[..., None] * d
        return X, Xdot, Xddot

    def sample_times(self, dt: float = 1e-3) -> np.ndarray:
        """Uniform times (N,) [s] from 0 to ``duration`` inclusive with spacing at most ``dt`` [s]."""
        if not (np.isfinite(dt) and dt > 0):
            raise InvalidInputError(f"dt must be a finite number > 0 s, got {dt!r}")
        n = int(np.ceil(self.duration / dt - 1e-9))
        return np.linspace(0.0, self.duration, max(n, 1) + 1)

    def as_dict(self) -> dict:
        """JSON-friendly summary of the task."""
        return {"task_id": self.task_id, "seed": self.seed, "duration": self.duration,
                "X_start": self.X_start.tolist(), "X_end": self.X_end.tolist(),
                "start_zeta": self.start_zeta.tolist(), "branch_sign": self.branch_sign,
                "branch_bound": self.branch_bound, "other_branch_bound": self.other_branch_bound}


def draw_random_candidate(rng: np.random.Generator):
    """One draw of the ``random`` generator: ``X_start, X_end`` (3,) and ``duration`` [s] (SPEC section 5)."""
    lo = np.array([-_RANDOM_XY, -_RANDOM_XY, -_RANDOM_ALPHA])
    X_start, X_end = rng.uniform(lo, -lo), rng.uniform(lo, -lo)
    return X_start, X_end, float(np.round(rng.uniform(*_RANDOM_DURATION), 3))


def rule_constants() -> tuple:
    """The constants of the ``random`` task rule (for cache keys of built tasks)."""
    return (_GRID_POINTS, _PATH_SAMPLES, _RANDOM_XY, _RANDOM_ALPHA, _RANDOM_DURATION, _RANDOM_MIN_BOUND,
            _RANDOM_MAX_DRAWS, 4)


def _frozen_task(task_id, seed, duration, X_start, X_end, z, sign, bound, other) -> Task:
    arrays = [np.array(a, dtype=float) for a in (X_start, X_end, z)]
    for a in arrays:
        a.setflags(write=False)
    return Task(task_id, seed, float(duration), *arrays, int(sign), float(bound), float(other))
