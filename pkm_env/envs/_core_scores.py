"""The episode scores and the motion record of :class:`pkm_env.envs._core.Core`.

:class:`ScoresMixin` is the part of ``Core`` that reads the running scores (SPEC section 6, with the
tolerance of :mod:`pkm_env.limits`) of completed episodes, for the single env, and with Gymnasium's masks
for the vector env (compiled in :func:`._numba_vector.scores_nb` where available), and the 1 ms record of
an episode's motion (:func:`pkm_env.execution.record_motion`).
"""

from __future__ import annotations

import math

import numpy as np

from ..execution import record_motion
from ..limits import LIMIT_FACTOR

try:  # the compiled bookkeeping of the vector env (extra "fast")
    import os

    if os.environ.get("PKM_ENV_BACKEND", "").lower() == "numpy":
        raise ImportError
    from . import _numba_vector as _nbv
except ImportError:
    _nbv = None

__all__ = ["ScoresMixin", "SUB_DT"]

#: [s] sub-sample spacing: the SPEC section 6 sampling of the scores
SUB_DT = 1e-3


class ScoresMixin:
    """Episode scores and motion of :class:`~pkm_env.envs._core.Core` (its running-score arrays)."""

    # ---------------------------------------------------------------- scores
    def fast_scores(self, i: int) -> dict:
        """SPEC section 6 scores of env ``i``'s completed episode from the running accumulators (Python scalars)."""
        return {key: v[0].item() for key, v in self.fast_scores_arrays(np.array([i])).items()}

    def fast_scores_arrays(self, idx: np.ndarray) -> dict:
        """:meth:`fast_scores` of the envs ``idx`` (int array) as a dict of (len(idx),) arrays."""
        peak, stroke, speed = self.s_peak[idx], self.s_stroke[idx], self.s_speed[idx]
        cross, reach, nan = self.s_cross[idx], self.s_reach[idx], np.full(len(idx), math.nan)
        return {"peak_effort_ratio": peak, "feasible": (peak <= LIMIT_FACTOR) & stroke & speed & ~cross & reach,
                "min_rigidity": self.s_kmin[idx], "mean_rigidity": self.s_ksum[idx] / self.s_count[idx],
                "stroke_ok": stroke, "speed_ok": speed, "singularity_crossing": cross,
                "disturbed_final_error_mm": nan, "disturbed_final_error_deg": nan,
                "disturbed_max_error_mm": nan, "disturbed_max_error_deg": nan}

    #: keys of :meth:`fast_scores_masked`: its float rows, its bool rows and the disturbance entries (NaN)
    _SCORE_FLOATS = ("peak_effort_ratio", "min_rigidity", "mean_rigidity")
    _SCORE_BOOLS = ("feasible", "stroke_ok", "speed_ok", "singularity_crossing")
    _SCORE_ORDER = ("peak_effort_ratio", "feasible", "min_rigidity", "mean_rigidity", "stroke_ok", "speed_ok",
                    "singularity_crossing")
    _DISTURBED = ("disturbed_final_error_mm", "disturbed_final_error_deg", "disturbed_max_error_mm",
                  "disturbed_max_error_deg")

    def fast_scores_masked(self, idx: np.ndarray, terminated: np.ndarray) -> dict:
        """:meth:`fast_scores_arrays` of the envs ``idx`` (m,) int as (n,) arrays with Gymnasium's ``_key`` masks.

        The vector env's ``info["episode_scores"]``: entries of other envs are 0 (False) and masked out;
        after a termination (``terminated`` (n,) bool) ``feasible`` is False and the ``disturbed_*``
        entries (NaN: no disturbance study) are masked out, and left out where every env in ``idx``
        terminated. Compiled (:func:`._numba_vector.scores_nb`) where available.
        """
        nk = len(self._SCORE_ORDER)
        F, Bo, alive = (self._score_blocks if self.backend == "numba" else self._score_blocks_numpy)(idx, terminated)
        rows = {**{k: F[j] for j, k in enumerate(self._SCORE_FLOATS)},
                **{k: Bo[j] for j, k in enumerate(self._SCORE_BOOLS)}}
        out = {}
        for j, key in enumerate(self._SCORE_ORDER):
            out[key], out["_" + key] = rows[key], Bo[4 + j]
        if alive:
            for j, key in enumerate(self._DISTURBED):
                out[key], out["_" + key] = F[3 + j], Bo[4 + nk + j]
        return out

    def _score_blocks(self, idx, terminated):
        """The blocks of :meth:`fast_scores_masked` (:func:`._numba_vector.scores_nb`): ``F, Bo, alive``."""
        n, nd = self.n, len(self._DISTURBED)
        F, Bo = np.empty((3 + nd, n)), np.empty((4 + len(self._SCORE_ORDER) + nd, n), dtype=bool)
        alive = _nbv.scores_nb(idx, terminated, self.s_peak, self.s_kmin, self.s_ksum, self.s_count, self.s_stroke,
                               self.s_speed, self.s_cross, self.s_reach, F, Bo)
        return F, Bo, alive

    def _score_blocks_numpy(self, idx, terminated):
        """:meth:`_score_blocks` from :meth:`fast_scores_arrays` (numpy)."""
        n, nk, nd = self.n, len(self._SCORE_ORDER), len(self._DISTURBED)
        F, Bo = np.zeros((3 + nd, n)), np.zeros((4 + nk + nd, n), dtype=bool)
        v = self.fast_scores_arrays(idx)
        for j, key in enumerate(self._SCORE_FLOATS):
            F[j, idx] = v[key]
        for j, key in enumerate(self._SCORE_BOOLS):
            Bo[j, idx] = v[key]
        Bo[0] &= ~terminated
        Bo[4:4 + nk, idx] = True
        has = Bo[4] & ~terminated       # a terminated episode has no disturbance study (as the single env)
        F[3:, has], Bo[4 + nk:] = math.nan, has
        return F, Bo, int(has.sum())

    def motion(self, i: int):
        """The 1 ms record ``t, zeta, zetadot, zetaddot`` of env ``i``'s motion on ``task.sample_times()``."""
        task = self.tasks[i]
        S = int(self.step_idx[i])
        return tuple(record_motion(task.sample_times(SUB_DT), 0.0, self.dt, self.zeta_hist[i, :S + 1],
                                   self.v_hist[i, :S + 1]))
