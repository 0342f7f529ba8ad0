"""A stroke guard on the policy's command: never drive a zeta past the end of its guide.

The env terminates an episode when a zeta leaves the stroke. Demonstrations often run along a stroke end
(the most rigid start is frequently at ``|zeta_i| = zeta_max``), so a clone's tiny error there ends the
episode. The guard bounds each commanded velocity by a braking curve towards the stroke end and by the
one-step reach of the env's linear velocity ramp:

- ``|v1| <= sqrt(2 a_brake d)`` towards the end, ``d = zeta_max - margin - |zeta|`` (0 if negative);
- ``zeta + dt (v0 + v1) / 2`` stays within ``zeta_max - margin``.

``zeta`` and ``v0`` (the previous command) come from the observation (indices 0-2 and 3-5, scaled by
``zeta_max`` and ``v_max``). Away from the stroke ends the command passes unchanged.
"""

from __future__ import annotations

import numpy as np

__all__ = ["StrokeGuard"]


class StrokeGuard:
    """Bound commands (..., 3) in [-1, 1] so that zeta stays within the stroke (see the module docstring).

    Parameters
    ----------
    zeta_max : float [m]; v_max : float [m/s]; dt : float [s] (the env's scales).
    margin_m : float
        [m] distance kept from the stroke end.
    brake_acc : float
        [m/s^2] deceleration of the braking curve (1 m/s^2 needs ~430 N on the 430 kg drive mass).

    """

    def __init__(self, zeta_max: float = 0.30, v_max: float = 0.17, dt: float = 0.01, margin_m: float = 1e-4,
                 brake_acc: float = 1.0):
        if not (margin_m >= 0 and brake_acc > 0 and dt > 0 and zeta_max > margin_m and v_max > 0):
            raise ValueError(f"StrokeGuard: need margin_m >= 0, brake_acc > 0, dt > 0, zeta_max > margin_m, "
                             f"v_max > 0; got {margin_m}, {brake_acc}, {dt}, {zeta_max}, {v_max}")
        self.zeta_max, self.v_max, self.dt = float(zeta_max), float(v_max), float(dt)
        self.margin_m, self.brake_acc = float(margin_m), float(brake_acc)

    def as_dict(self) -> dict:
        """The settings (for ``meta.json``)."""
        return {"zeta_max": self.zeta_max, "v_max": self.v_max, "dt": self.dt, "margin_m": self.margin_m,
                "brake_acc": self.brake_acc}

    def __call__(self, obs, action) -> np.ndarray:
        """The guarded action, same shape and dtype (float32) as ``action``."""
        obs = np.asarray(obs, dtype=np.float64)
        a = np.asarray(action, dtype=np.float64)
        zeta = obs[..., 0:3] * self.zeta_max
        v0 = obs[..., 3:6] * self.v_max
        lim = self.zeta_max - self.margin_m
        v1 = a * self.v_max
        up = np.minimum(np.sqrt(2.0 * self.brake_acc * np.maximum(lim - zeta, 0.0)),
                        2.0 * (lim - zeta) / self.dt - v0)
        down = np.maximum(-np.sqrt(2.0 * self.brake_acc * np.maximum(lim + zeta, 0.0)),
                          2.0 * (-lim - zeta) / self.dt - v0)
        v1 = np.minimum(v1, np.maximum(up, down))
        v1 = np.maximum(v1, np.minimum(down, up))
        return np.clip(v1 / self.v_max, -1.0, 1.0).astype(np.float32)
