"""Observation sets of the env: ``"basic"`` (32 entries), ``"lookahead"`` (+11), ``"horizon"`` (+6 more).

``"lookahead"`` appends what the SPEC scores depend on just ahead of the robot, computed by the
evaluator's numpy backend from the env's state (no learned part, no filter: the action is untouched):

| Index | Entry | Scale |
|-------|-------|-------|
| 32-35 | kappa_inv at the 4 preview poses (t + 0.05, 0.1, 0.2, 0.4 s), zeta coasting (1) | 1 |
| 36-39 | min reach margin over the chains at those 4 points | / 0.1 m, clip [-1, 2] |
| 40-42 | d kappa_inv / d zeta_i at the current pose and zeta (one-sided, 1 mm) | x 0.1 m, clip [-5, 5] |

(1) each zeta moving on at its current speed, clipped to the stroke; negative where det(A_hat) has the
other sign than now (a singularity lies between), 0 where a chain cannot close.

A policy can only keep the minimum rigidity of a path high if it sees a dip coming and knows which zeta
moves out of it; the basic set gives the path's preview but neither of those. Cost: one evaluation of 7
robot states per env and step (the step itself evaluates 10).

``"horizon"`` appends, after those 43, the worst pose of the whole rest of the path for the zeta held where
it is now (the preview above ends 0.4 s ahead and a path lasts 1-3 s; under the acceleration limits a dip
may have to be seen earlier to be escaped):

| Index | Entry | Scale |
|-------|-------|-------|
| 43 | min signed kappa_inv over the HORIZON_SAMPLES poses t + (T - t) k / HORIZON_SAMPLES, k = 1.., zeta held (1) | 1 |
| 44 | time from now to that pose | / 1 s, clip [0, 3] |
| 45 | min reach margin over the chains at that pose | / 0.1 m, clip [-1, 2] |
| 46-48 | d kappa_inv / d zeta_i at that pose and the zeta now (one-sided, 1 mm) | x 0.1 m, clip [-5, 5] |

(1) signed and 0 as in the table above; the first such pose where several share the minimum. Cost: 15 more
robot states per env and step.
"""

from __future__ import annotations

import numpy as np

from ..errors import InvalidInputError
from ..evaluator import evaluate, quintic_path

__all__ = ["OBSERVATIONS", "DEFAULT_OBSERVATION", "LOOKAHEAD_SIZE", "HORIZON_SIZE", "HORIZON_SAMPLES",
           "EXTENDS", "check_observation", "includes", "lookahead_bounds", "lookahead_features", "horizon_bounds",
           "horizon_features", "GRADIENT_STEP", "GRADIENT_SCALE", "MARGIN_SCALE"]

OBSERVATIONS = ("basic", "lookahead", "horizon")
#: the set each set extends (its first entries are that set's, unchanged)
EXTENDS = {"lookahead": "basic", "horizon": "lookahead"}
DEFAULT_OBSERVATION = "basic"
#: entries that ``"lookahead"`` appends
LOOKAHEAD_SIZE = 11
#: entries that ``"horizon"`` appends after the lookahead ones, and its poses over the rest of the path
HORIZON_SIZE = 6
HORIZON_SAMPLES = 12
#: [m] zeta step of the rigidity gradient's one-sided difference
GRADIENT_STEP = 1e-3
#: [m] the gradient is reported as the change of kappa_inv per this zeta displacement
GRADIENT_SCALE = 0.1
#: [m] scale of the reach margins (as the basic set's)
MARGIN_SCALE = 0.1


def check_observation(observation) -> str:
    """Validate ``observation``; an unknown one raises :class:`InvalidInputError` listing the valid ones."""
    if not isinstance(observation, str) or observation not in OBSERVATIONS:
        raise InvalidInputError(f"observation: unknown set {observation!r}; valid: "
                                f"{', '.join(repr(o) for o in OBSERVATIONS)}")
    return observation


def includes(observation: str, part: str) -> bool:
    """Whether the set ``observation`` holds the entries of the set ``part`` (itself, or a set it extends)."""
    name = check_observation(observation)
    while name is not None:
        if name == part:
            return True
        name = EXTENDS.get(name)
    return False


def lookahead_bounds():
    """``low, high`` (LOOKAHEAD_SIZE,) float32 of the appended entries."""
    lo = np.array([-1.0] * 4 + [-1.0] * 4 + [-5.0] * 3, np.float32)
    hi = np.array([1.0] * 4 + [2.0] * 4 + [5.0] * 3, np.float32)
    return lo, hi


def _signed_kappa(ev, det_now) -> np.ndarray:
    """(n, K) kappa_inv of ``ev``: negative where det(A_hat) differs in sign from ``det_now`` (n,), 0 unreachable."""
    with np.errstate(invalid="ignore"):
        sign = np.sign(ev.det) * np.sign(np.nan_to_num(np.asarray(det_now, float), nan=0.0))[:, None]
        return np.where(ev.reachable, ev.kappa * np.where(sign == 0, 1.0, sign), 0.0)


def lookahead_features(params, zeta, zd, X0, dX, T, t, det_now, preview_times, zeta_max: float) -> np.ndarray:
    """The ``"lookahead"`` entries (n, 11) float64 (unclipped; NaN where undefined), see the module table.

    zeta, zd : (n, 3) [m], [m/s]; X0, dX : (n, 3) the path's start and displacement [m, m, rad]; T : (n,)
    [s] its duration; t : (n,) [s] the time now; det_now : (n,) det(A_hat) now (its sign is the
    reference); preview_times : (P,) [s] (the env's 4); zeta_max [m].
    """
    n = zeta.shape[0]
    tp = np.asarray(t, float)[:, None] + np.asarray(preview_times, float)            # (n, P)
    Xp, _, _ = quintic_path(X0, dX, T, tp)                                           # (n, P, 3)
    zp = np.clip(zeta[:, None, :] + zd[:, None, :] * (tp - np.asarray(t, float)[:, None])[..., None],
                 -zeta_max, zeta_max)
    Xn, _, _ = quintic_path(X0, dX, T, np.asarray(t, float)[:, None])                # (n, 1, 3)
    zg = zeta[:, None, :] + GRADIENT_STEP * np.eye(3)                                 # (n, 3, 3)
    X = np.concatenate([Xp, np.broadcast_to(Xn, (n, 3, 3)), Xn], axis=1)              # (n, P + 4, 3)
    Z = np.concatenate([zp, zg, zeta[:, None, :]], axis=1)
    zero = np.zeros_like(X)
    ev = evaluate(params, X, zero, zero, Z, zero, zero)
    P = Xp.shape[1]
    kappa = _signed_kappa(ev, det_now)
    grad = (kappa[:, P:P + 3] - kappa[:, P + 3:]) * (GRADIENT_SCALE / GRADIENT_STEP)
    margin = np.min(ev.margin[:, :P], axis=-1) / MARGIN_SCALE
    return np.concatenate([kappa[:, :P], margin, grad], axis=1)


def horizon_bounds():
    """``low, high`` (HORIZON_SIZE,) float32 of the entries ``"horizon"`` appends after the lookahead ones."""
    lo = np.array([-1.0, 0.0, -1.0] + [-5.0] * 3, np.float32)
    hi = np.array([1.0, 3.0, 2.0] + [5.0] * 3, np.float32)
    return lo, hi


def horizon_features(params, zeta, X0, dX, T, t, det_now) -> np.ndarray:
    """The ``"horizon"`` entries (n, 6) float64 (unclipped; NaN where undefined), see the module table.

    zeta : (n, 3) [m]; X0, dX : (n, 3) the path's start and displacement [m, m, rad]; T : (n,) [s] its
    duration; t : (n,) [s] the time now; det_now : (n,) det(A_hat) now (its sign is the reference).
    """
    n, M = zeta.shape[0], HORIZON_SAMPLES
    t = np.asarray(t, float)
    T = np.asarray(T, float)
    tp = t[:, None] + np.maximum(T - t, 0.0)[:, None] * (np.arange(1, M + 1) / M)   # (n, M)
    Xp, _, _ = quintic_path(X0, dX, T, tp)                                           # (n, M, 3)
    zero = np.zeros_like(Xp)
    ev = evaluate(params, Xp, zero, zero, np.broadcast_to(zeta[:, None, :], (n, M, 3)), zero, zero)
    kappa = _signed_kappa(ev, det_now)
    k = np.argmin(kappa, axis=1)                                                     # first of the minima
    rows = np.arange(n)
    Xw = Xp[rows, k]                                                                 # (n, 3)
    zg = zeta[:, None, :] + GRADIENT_STEP * np.eye(3)                                # (n, 3, 3)
    zero3 = np.zeros((n, 3, 3))
    eg = evaluate(params, np.broadcast_to(Xw[:, None, :], (n, 3, 3)), zero3, zero3, zg, zero3, zero3)
    kg = _signed_kappa(eg, det_now)
    kw = kappa[rows, k]
    grad = (kg - kw[:, None]) * (GRADIENT_SCALE / GRADIENT_STEP)
    margin = np.min(ev.margin[rows, k], axis=-1) / MARGIN_SCALE
    return np.concatenate([kw[:, None], (tp[rows, k] - t)[:, None], margin[:, None], grad], axis=1)
