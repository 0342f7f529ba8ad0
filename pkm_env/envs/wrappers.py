"""``SafetyCostWrapper``: the Safety-Gymnasium 6-tuple ``obs, reward, cost, terminated, truncated, info``.

Modelled on ``Gymnasium2SafetyGymnasium`` of safety-gymnasium (not imported: it pins gymnasium 0.28).
"""

from __future__ import annotations

import gymnasium as gym

from ..errors import InvalidInputError

__all__ = ["SafetyCostWrapper"]


class SafetyCostWrapper(gym.Wrapper):
    """Return ``info["cost"]`` (a float >= 0 per step) as the third element of ``step``'s result.

    Parameters
    ----------
    env : gymnasium.Env
        An env whose ``step`` info holds ``"cost"`` (e.g. ``pkm_env/Redundant3PRRR-v0``).

    """

    def step(self, action):
        """``obs, reward, cost, terminated, truncated, info``."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        if "cost" not in info:
            raise InvalidInputError("SafetyCostWrapper: the wrapped env's step info has no 'cost' entry")
        return obs, reward, float(info["cost"]), terminated, truncated, info
