"""The observation of :class:`pkm_env.envs._core.Core` (the env docstring's table) and its bounds.

:class:`ObservationMixin` is the part of ``Core`` that builds the (n, 32) float32 observation (plus the
``lookahead`` and ``horizon`` entries), compiled (:mod:`._numba_obs`, :mod:`._numba_lookahead`) or in numpy.
"""

from __future__ import annotations

import math

import numpy as np

from ..evaluator import quintic_path
from .observations import (
    DEFAULT_OBSERVATION,
    GRADIENT_SCALE,
    GRADIENT_STEP,
    HORIZON_SAMPLES,
    HORIZON_SIZE,
    LOOKAHEAD_SIZE,
    horizon_bounds,
    horizon_features,
    includes,
    lookahead_bounds,
    lookahead_features,
)

try:  # the optional compiled observation (extra "fast"), as the step (PKM_ENV_BACKEND=numpy: numpy only)
    import os

    if os.environ.get("PKM_ENV_BACKEND", "").lower() == "numpy":
        raise ImportError
    from . import _numba_lookahead as _nbl
    from . import _numba_obs as _nbo
except ImportError:
    _nbl = _nbo = None

__all__ = ["ObservationMixin", "observation_bounds", "OBS_SIZE", "PREVIEW_TIMES", "EFFORT_RATIO_CAP", "POSE_SCALE",
           "PREVIEW_SCALE", "MARGIN_SCALE"]

#: [s] horizons of the path preview in the observation
PREVIEW_TIMES = (0.05, 0.1, 0.2, 0.4)
#: effort ratios are capped here in the observation, reward and cost (they are inf at a singularity)
EFFORT_RATIO_CAP = 10.0
#: scales of the observation (documented in the env's table)
POSE_SCALE = np.array([0.15, 0.15, math.pi / 3])
PREVIEW_SCALE = np.array([0.1, 0.1, 0.5])
MARGIN_SCALE = 0.1
OBS_SIZE = 3 + 3 + 3 + 3 * len(PREVIEW_TIMES) + 1 + 1 + 3 + 6
_LOOKAHEAD_BOUNDS = lookahead_bounds()
_HORIZON_BOUNDS = horizon_bounds()


def _bounded(extra, lo, hi) -> np.ndarray:
    """(n, k) float64 features -> float32 clipped to ``[lo, hi]`` (k,), NaN -> 0 (every range holds 0).

    Equal to ``np.clip(np.nan_to_num(extra, nan=0.0), lo, hi)`` (+-inf to the bound) at a third of its cost
    (it runs at every step): ``np.maximum`` keeps NaN, which is then set to 0.
    """
    out = np.minimum(np.maximum(extra, lo), hi).astype(np.float32)
    np.copyto(out, 0.0, where=np.isnan(out))
    return out


def observation_bounds(observation: str = DEFAULT_OBSERVATION):
    """``low, high`` float32 of the observation space: (OBS_SIZE,) + the lookahead (+ horizon) entries."""
    lo = np.concatenate([[-1.1] * 3, [-1.0] * 3, [-1.5] * 3, [-5.0] * (3 * len(PREVIEW_TIMES)), [0.0], [0.0],
                         [-1.0] * 3, [0.0] * 6]).astype(np.float32)
    hi = np.concatenate([[1.1] * 3, [1.0] * 3, [1.5] * 3, [5.0] * (3 * len(PREVIEW_TIMES)), [1.0], [1.0],
                         [2.0] * 3, [EFFORT_RATIO_CAP] * 6]).astype(np.float32)
    if includes(observation, "lookahead"):
        llo, lhi = lookahead_bounds()
        lo, hi = np.concatenate([lo, llo]), np.concatenate([hi, lhi])
    if includes(observation, "horizon"):
        hlo, hhi = horizon_bounds()
        lo, hi = np.concatenate([lo, hlo]), np.concatenate([hi, hhi])
    return lo, hi


class ObservationMixin:
    """The observation of :class:`~pkm_env.envs._core.Core` (its state arrays; ``backend`` picks the code)."""

    # ----------------------------------------------------------- observation
    def observation(self) -> np.ndarray:
        """(n, OBS_SIZE + extra) float32: the env docstring's table (a new array), + lookahead (+ horizon)."""
        obs = self._basic_observation()
        t = self.step_idx * self.dt
        if self._with_lookahead:
            if self.backend == "numba":
                extra = np.empty((self.n, LOOKAHEAD_SIZE))
                _nbl.lookahead_nb(self._kv, self.zeta, self.zd, self.X0, self.dX, self.T, t, self.det,
                                  np.asarray(PREVIEW_TIMES, float), self.params.zeta_max, GRADIENT_STEP,
                                  GRADIENT_SCALE, MARGIN_SCALE, extra)
            else:
                extra = lookahead_features(self.params, self.zeta, self.zd, self.X0, self.dX, self.T, t, self.det,
                                           PREVIEW_TIMES, self.params.zeta_max)
            obs = np.concatenate([obs, _bounded(extra, *_LOOKAHEAD_BOUNDS)], axis=1)
        if self._with_horizon:
            if self.backend == "numba":
                extra = np.empty((self.n, HORIZON_SIZE))
                _nbl.horizon_nb(self._kv, self.zeta, self.X0, self.dX, self.T, t, self.det, HORIZON_SAMPLES,
                                GRADIENT_STEP, GRADIENT_SCALE, MARGIN_SCALE, extra)
            else:
                extra = horizon_features(self.params, self.zeta, self.X0, self.dX, self.T, t, self.det)
            obs = np.concatenate([obs, _bounded(extra, *_HORIZON_BOUNDS)], axis=1)
        return obs

    def _basic_observation(self) -> np.ndarray:
        if self.backend == "numba":
            obs = np.empty((self.n, OBS_SIZE), np.float32)
            _nbo.observation_nb(self._kv, self._sv, self.preview, POSE_SCALE, PREVIEW_SCALE, MARGIN_SCALE, self._lo,
                                self._hi,
                               self.zeta, self.zd, self.step_idx, self.X0, self.dX, self.T, self.kappa,
                               self.margin, self.ratio, obs)
            return obs
        t = self.step_idx * self.dt
        X, _, _ = quintic_path(self.X0, self.dX, self.T, t[:, None] + self.preview)   # (n, 5, 3)
        obs = np.concatenate([
            self.zeta / self.params.zeta_max, self.zd / self.vmax, X[:, 0] / POSE_SCALE,
            ((X[:, 1:] - X[:, :1]) / PREVIEW_SCALE).reshape(self.n, -1),
            np.minimum(t / self.T, 1.0)[:, None], self.kappa[:, None], self.margin / MARGIN_SCALE, self.ratio,
        ], axis=1)
        lo, hi = observation_bounds()
        return np.clip(np.nan_to_num(obs, nan=0.0), lo, hi).astype(np.float32)
