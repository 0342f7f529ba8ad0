"""Gymnasium environments of the 3PRRR: the single env, the native vector env, wrappers and the SB3 adapter."""

from ._core import numba_available
from .redundant_3prrr import Redundant3PRRR
from .vector import Redundant3PRRRVectorEnv
from .wrappers import SafetyCostWrapper

__all__ = ["Redundant3PRRR", "Redundant3PRRRVectorEnv", "SafetyCostWrapper", "ENV_ID", "register_envs",
           "numba_available"]

ENV_ID = "pkm_env/Redundant3PRRR-v0"
#: ceil(3 s / 0.01 s): the longest task (``random``, up to 3 s) at the default dt
MAX_EPISODE_STEPS = 300


def register_envs() -> None:
    """Register :data:`ENV_ID` with Gymnasium (idempotent: does nothing if it is registered)."""
    import gymnasium as gym

    if ENV_ID in gym.registry:
        return
    gym.register(id=ENV_ID, entry_point="pkm_env.envs.redundant_3prrr:Redundant3PRRR",
                 vector_entry_point="pkm_env.envs.vector:Redundant3PRRRVectorEnv",
                 max_episode_steps=MAX_EPISODE_STEPS)
