"""The outputs of a step of :class:`pkm_env.envs._core.Core`: their layout and their reading as info dicts.

:meth:`Core.step` returns one (len(STEP_KEYS), n) float array, a row per key of :data:`STEP_KEYS` (in that
order: reward, the flags, the reward and cost terms, diagnostics); :func:`info_arrays` and :func:`info_row`
read it back as typed arrays or Python scalars.
"""

from __future__ import annotations

import numpy as np

from ._reward import DEFAULT_REWARD_WEIGHTS

__all__ = ["STEP_KEYS", "info_arrays", "info_row"]

#: outputs of a step, in the column order of :meth:`Core.step`, with their Python types
STEP_KEYS = {"reward": float, "terminated": bool, "truncated": bool, "stroke_exit": bool, "unreachable": bool,
             **{"reward_" + key: float for key in DEFAULT_REWARD_WEIGHTS},
             "cost": float, "cost_effort": float, "cost_rigidity": float, "peak_effort_ratio": float,
             "min_rigidity": float, "singularity_crossed": bool, "action_clipped": int,
             "action_clipped_total": int, "t": float, "action_infeasible": bool}
_BOOL_KEYS = [k for k, v in STEP_KEYS.items() if v is bool]
_INT_KEYS = [k for k, v in STEP_KEYS.items() if v is int]
_BOOL_ROWS = np.array([j for j, v in enumerate(STEP_KEYS.values()) if v is bool])
_INT_ROWS = np.array([j for j, v in enumerate(STEP_KEYS.values()) if v is int])
#: (key, block, row) of :meth:`Core.info_arrays`: block 0 the float rows, 1 the bool rows, 2 the int rows
_INFO_LAYOUT = [(k, 1, _BOOL_ROWS.tolist().index(j)) if v is bool else
                ((k, 2, _INT_ROWS.tolist().index(j)) if v is int else (k, 0, j))
                for j, (k, v) in enumerate(STEP_KEYS.items())]


def info_arrays(O: np.ndarray, zero: np.ndarray | None = None) -> dict:
    """The step outputs as a dict of typed (n,) arrays (bool, int or float per :data:`STEP_KEYS`).

    ``zero``: (m,) int, envs whose outputs are set to 0 (False) (the vector env's just-reset envs).
    Every entry is a row of one of three fresh blocks (float, bool, int), independent of ``O``.
    """
    F = O.copy()
    if zero is not None and zero.size:
        F[:, zero] = 0.0
    Bo, In = F[_BOOL_ROWS] != 0.0, F[_INT_ROWS].astype(np.int64)
    blocks = (F, Bo, In)
    return {key: blocks[b][r] for key, b, r in _INFO_LAYOUT}

def info_row(O: np.ndarray, i: int) -> dict:
    """Env ``i``'s step outputs as a dict of Python scalars."""
    info = dict(zip(STEP_KEYS, O[:, i].tolist()))
    for key in _BOOL_KEYS:
        info[key] = info[key] != 0.0
    for key in _INT_KEYS:
        info[key] = int(info[key])
    return info
