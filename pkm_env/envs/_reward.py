"""The env's reward and cost (one function for both backends) and the step's constants layout.

:func:`reward_terms` is written with numpy ufuncs on values that may be arrays (the numpy step calls it
on (n,) arrays) or floats (the numba step compiles this very function with ``njit(inline="always")`` and
calls it per env): the reward formula exists once. The terms are documented in the env's docstring.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..errors import InvalidInputError

__all__ = ["StepConstants", "step_constants", "reward_terms", "REWARD_OUTPUTS", "REACH_MARGIN_BAND",
           "DEFAULT_REWARD_WEIGHTS", "check_weights"]

#: weights of the reward terms (see the env's docstring)
DEFAULT_REWARD_WEIGHTS = {"rigidity": 1.0, "low_rigidity": 1.0, "effort": 1.0, "effort_shaping": 0.1,
                          "stroke": 1.0, "speed": 0.5, "smoothness": 0.1, "termination": 20.0, "min_rigidity": 0.0,
                          "reach_margin": 0.0}

#: [m] reach margin below which the ``reach_margin`` term acts (a chain at ~1-1.5 mm per step of the
#: margin's fall gets about 7-10 steps of warning before it cannot close)
REACH_MARGIN_BAND = 0.01

#: outputs of :func:`reward_terms`, in order
REWARD_OUTPUTS = ("reward", "reward_rigidity", "reward_low_rigidity", "reward_effort", "reward_effort_shaping",
                  "reward_stroke", "reward_speed", "reward_smoothness", "reward_termination", "reward_min_rigidity",
                  "reward_reach_margin", "cost", "cost_effort", "cost_rigidity")


class StepConstants(NamedTuple):
    """Numbers of one env's step besides the robot's (:class:`pkm_env.evaluator.RobotConstants`)."""

    dt: float                    #: [s] control period
    vmax: float                  #: [m/s] zeta speed limit (the action's unit)
    rigidity_threshold: float    #: kappa_inv below which the low-rigidity term acts
    cap: float                   #: cap of the effort ratios in the observation, reward and cost
    w_rigidity: float
    w_low_rigidity: float
    w_effort: float
    w_effort_shaping: float
    w_stroke: float
    w_speed: float
    w_smoothness: float
    w_termination: float
    w_min_rigidity: float
    w_reach_margin: float


def step_constants(dt: float, vmax: float, rigidity_threshold: float, cap: float, weights: dict) -> StepConstants:
    """:class:`StepConstants` from the env's settings; ``weights`` holds every key of the default reward weights."""
    return StepConstants(float(dt), float(vmax), float(rigidity_threshold), float(cap),
                         **{"w_" + key: float(v) for key, v in weights.items()})


def reward_terms(sc, kmin, peak, stroke_use, speed_use, smoothness, terminated, kmin_drop, reach_margin):
    """The reward, its 10 terms and the cost of one control step (arrays of one shape, or floats).

    kmin : min kappa_inv over the step's sub-samples (0 if det(A_hat) changed sign); peak : the step's
    peak effort ratio (capped); stroke_use : max |zeta| / zeta_max; speed_use : max speed / limit;
    smoothness : mean over the zeta of ((v1 - v0) / vmax)^2; terminated : 1.0 or 0.0 (or bool);
    kmin_drop : how much the episode's running minimum of kappa_inv (the SPEC score ``min_rigidity``, over
    the sub-samples up to the path's end) fell in this step (>= 0), so that the term's sum over an
    episode is ``-w * (kappa_inv(0) - min_rigidity)``; reach_margin : [m] the smallest reach margin of the
    three chains at the step's end (the observation's entries 23-25 times 0.1 m; < 0: a chain cannot close).

    Returns the 14 values of :data:`REWARD_OUTPUTS`.
    """
    low = np.maximum(0.0, 1.0 - kmin / sc.rigidity_threshold)
    excess = np.maximum(0.0, peak - 1.0)
    t0 = sc.w_rigidity * kmin
    t1 = -sc.w_low_rigidity * low
    t2 = -sc.w_effort * excess
    t3 = -sc.w_effort_shaping * peak * peak
    t4 = -sc.w_stroke * np.minimum(np.maximum((stroke_use - 0.9) / 0.1, 0.0), 2.0)
    t5 = -sc.w_speed * np.minimum(np.maximum((speed_use - 0.9) / 0.1, 0.0), 2.0)
    t6 = -sc.w_smoothness * smoothness
    t7 = -sc.w_termination * terminated
    t8 = -sc.w_min_rigidity * kmin_drop
    t9 = -sc.w_reach_margin * np.minimum(np.maximum(1.0 - reach_margin / REACH_MARGIN_BAND, 0.0), 2.0)
    reward = t0 + t1 + t2 + t3 + t4 + t5 + t6 + t7 + t8 + t9
    return reward, t0, t1, t2, t3, t4, t5, t6, t7, t8, t9, excess + low, excess, low


def check_weights(reward_weights) -> dict:
    """Merge user weights into :data:`DEFAULT_REWARD_WEIGHTS`; unknown keys or bad values raise."""
    w = dict(DEFAULT_REWARD_WEIGHTS)
    for key, v in (reward_weights or {}).items():
        if key not in w:
            raise InvalidInputError(f"reward_weights: unknown term {key!r}; valid: {', '.join(w)}")
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            raise InvalidInputError(f"reward_weights[{key!r}] must be a finite number >= 0, got {v!r}")
        w[key] = float(v)
    return w
