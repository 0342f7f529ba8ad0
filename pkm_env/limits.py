"""The limits of SPEC section 6, each defined once, with one tolerance: the judge of every motion.

A motion respects a limit when ``|value| <= limit * LIMIT_FACTOR`` at every 1 ms sample of the path
(``t <= duration``): the stroke (``|zeta_i| <= zeta_max``), the joint speeds (``|zetadot_i| <= v_max``,
``|thetadot_i| <= 107 rad/s``) and the efforts (``|tau_k| <= limit_k``, i.e. ``peak_effort_ratio <=
LIMIT_FACTOR``). :func:`pkm_env.scores.score_motion`, the environment's running scores and its
``"stroke"`` termination, its compiled step and the planners' certification all use these constants,
so that a motion the planner certifies is the motion the env executes and scores the same way.

The tolerance is for round-off only (1e-9 of the limit: 0.3 nm of stroke): a planner that puts a
carriage on the stroke end must not lose the task to the last bit of a sum.
"""

from __future__ import annotations

import numpy as np

__all__ = ["LIMIT_RTOL", "LIMIT_FACTOR", "within_limit", "stroke_bound", "speed_bound"]

#: relative tolerance of every limit (round-off only)
LIMIT_RTOL = 1e-9
#: a value respects its limit when ``|value| <= limit * LIMIT_FACTOR`` (a ratio: ``ratio <= LIMIT_FACTOR``)
LIMIT_FACTOR = 1.0 + LIMIT_RTOL


def within_limit(ratio):
    """True where ``ratio`` (``|value| / limit``, any shape) respects its limit; False for NaN."""
    return np.asarray(ratio) <= LIMIT_FACTOR


def stroke_bound(zeta_max: float) -> float:
    """[m] the largest ``|zeta|`` accepted: ``zeta_max * LIMIT_FACTOR``."""
    return float(zeta_max) * LIMIT_FACTOR


def speed_bound(speed_limit: float) -> float:
    """The largest ``|speed|`` accepted for a limit ``speed_limit`` (any unit): ``speed_limit * LIMIT_FACTOR``."""
    return float(speed_limit) * LIMIT_FACTOR
