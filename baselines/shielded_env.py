"""Shielded RL: the env behind a :class:`~baselines.shield.LookaheadShield` used as a filter only.

:class:`ShieldedEnv` wraps a ``pkm_env/Redundant3PRRR-v0`` so that the agent's action is a *proposal*:
the shield (``LookaheadShield`` around no policy) replaces it by a safe command where its model
prediction says so, and the env executes the filtered command. The agent therefore learns in the
closed loop it is deployed in (``LookaheadShield(policy)`` at evaluation), and the shield keeps the
exploration inside the stroke and away from singularities.

``info`` gets ``shield_replaced`` (bool: the proposal was replaced), ``shield_action`` (3,) float32 (the
executed command) and ``reward_shield`` (``-replace_penalty`` if replaced, else 0; added to the reward).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from pkm_env.errors import InvalidInputError

from .shield import LookaheadShield, ShieldConfig

__all__ = ["ShieldedEnv"]


class _NoPolicy:
    """The shield's wrapped policy in filter-only use (never asked for an action)."""

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):  # pragma: no cover
        """Not used: :class:`ShieldedEnv` calls ``LookaheadShield.filter`` with the agent's action."""
        raise RuntimeError("ShieldedEnv's shield is a filter only; it has no policy to ask")


class ShieldedEnv(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """``env`` whose actions pass through a lookahead shield before they are executed.

    Parameters
    ----------
    env : gymnasium.Env
        A (possibly wrapped) ``pkm_env/Redundant3PRRR-v0``.
    config : ShieldConfig or dict, optional
        The shield's settings (default: :class:`ShieldConfig`'s, those of the shipped shielded policies).
    replace_penalty : float
        Subtracted from the reward at each step where the shield replaced the proposal (>= 0; 0: the
        reward is the env's of the executed command).

    Attributes
    ----------
    shield : LookaheadShield
        The filter; ``shield.replaced / shield.steps`` is its replacement rate since construction.

    """

    def __init__(self, env: gym.Env, config: ShieldConfig | dict | None = None, *, replace_penalty: float = 0.0):
        gym.utils.RecordConstructorArgs.__init__(self, config=config, replace_penalty=replace_penalty)
        gym.Wrapper.__init__(self, env)
        if not (isinstance(replace_penalty, (int, float)) and np.isfinite(replace_penalty) and replace_penalty >= 0):
            raise InvalidInputError(f"replace_penalty must be a finite number >= 0, got {replace_penalty!r}")
        base = env.unwrapped
        self.shield = LookaheadShield(_NoPolicy(), config, robot_params=base.robot.params, dt=base.dt)
        self.replace_penalty = float(replace_penalty)
        self._obs = None

    def reset(self, *, seed=None, options=None):
        """Reset the env and start the shield on the new episode's task."""
        obs, info = self.env.reset(seed=seed, options=options)
        self.shield.reset(self.env.unwrapped.task)
        self._obs = obs
        return obs, info

    def step(self, action):
        """Filter ``action`` (3,) through the shield, then step the env with the result."""
        if self._obs is None:
            raise RuntimeError("ShieldedEnv.step before reset")
        a = np.asarray(action, dtype=np.float32).reshape(-1)
        if a.shape != (3,) or not np.isfinite(a).all():
            raise InvalidInputError(f"action: expected 3 finite numbers in [-1, 1], got {action!r}")
        executed, replaced = self.shield.advance(self._obs, a)
        obs, reward, terminated, truncated, info = self.env.step(executed)
        penalty = -self.replace_penalty if replaced else 0.0
        info = dict(info, shield_replaced=bool(replaced), shield_action=executed, reward_shield=penalty)
        self._obs = obs
        return obs, float(reward) + penalty, terminated, truncated, info
