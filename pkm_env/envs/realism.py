"""What a real controller meets in the single env: model error, observation noise and a one-step delay.

:class:`Realism` holds the three options of :class:`~pkm_env.envs.redundant_3prrr.Redundant3PRRR`
(``model_error``, ``observation_noise``, ``action_delay``). With none of them set it changes nothing, so
the default env is bit for bit the nominal one.

- ``model_error`` (:mod:`pkm_env.model_error`): each reset draws the episode's true robot, with the
  seed ``options["robot_seed"]`` or, without it, one drawn from the env's ``np_random``. The env
  integrates and scores on it (``env.true_robot``); the controller's side keeps the nominal ``env.robot``:
  the acceleration mode's admissible interval, the planners, the shield and the verified fallback. The
  observation's effort ratios are those of the true robot, as efforts estimated from the measured motor
  currents are (the paper's experiments).
- ``observation_noise``: Gaussian noise of this std added to every observation entry (in the units of
  the observation, most of them scaled to about [-1, 1]), then clipped to the observation space; drawn
  from the env's ``np_random``.
- ``action_delay``: True executes each action one control step late (the first step of an episode
  executes the action 0: hold the zeta speed in the acceleration mode, command zero speed in the
  velocity mode, i.e. stay at rest).
"""

from __future__ import annotations

import math
from numbers import Real

import numpy as np

from ..errors import InvalidInputError
from ..model_error import check_model_error, check_robot_seed, sample_robot
from ..robot import Robot

__all__ = ["Realism", "REALISM_KWARGS"]

#: the constructor arguments of :class:`Realism` (the single env's; the vector env has none of them)
REALISM_KWARGS = ("model_error", "observation_noise", "action_delay")


class Realism:
    """The model error, observation noise and action delay of one env (see the module docstring)."""

    def __init__(self, model_error=None, observation_noise: float = 0.0, action_delay: bool = False):
        self.model_error = check_model_error(model_error)
        if not (isinstance(observation_noise, Real) and not isinstance(observation_noise, bool)
                and math.isfinite(observation_noise) and observation_noise >= 0):
            raise InvalidInputError(f"observation_noise must be a finite std >= 0, got {observation_noise!r}")
        if action_delay not in (False, True, 0, 1):
            raise InvalidInputError(f"action_delay must be False or True (one control step), got {action_delay!r}")
        self.observation_noise = float(observation_noise)
        self.action_delay = bool(action_delay)
        self._pending = np.zeros(3)
        self.robot_seed = None

    def true_robot(self, nominal: Robot, options, rng: np.random.Generator) -> Robot:
        """The episode's true robot: ``nominal`` itself without model error, else a draw (module docstring)."""
        self._pending = np.zeros(3)
        seed = (options or {}).get("robot_seed")
        if self.model_error is None:
            if seed is not None:
                raise InvalidInputError("reset options: robot_seed needs an env made with model_error=...")
            self.robot_seed = None
            return nominal
        self.robot_seed = int(rng.integers(2**31)) if seed is None else check_robot_seed(seed)
        return Robot(sample_robot(nominal.params, self.model_error, self.robot_seed))

    def action(self, a: np.ndarray) -> np.ndarray:
        """The action executed now: ``a``, or the previous one with ``action_delay``."""
        if not self.action_delay:
            return a
        executed, self._pending = self._pending, np.array(a, dtype=np.float64)
        return executed

    def observe(self, obs: np.ndarray, rng: np.random.Generator, low, high) -> np.ndarray:
        """``obs`` with the observation noise (clipped to ``[low, high]``), or ``obs`` itself without it."""
        if self.observation_noise == 0.0:
            return obs
        noisy = obs + rng.normal(0.0, self.observation_noise, size=obs.shape)
        return np.clip(noisy, low, high).astype(obs.dtype)

    def get_state(self) -> dict:
        """The per-episode state (the delayed action and the robot seed)."""
        return {"pending_action": self._pending.copy(), "robot_seed": self.robot_seed}

    def set_state(self, state: dict) -> None:
        """Restore :meth:`get_state`'s entries where present."""
        if "pending_action" in state:
            self._pending = np.array(state["pending_action"], dtype=np.float64)
        if "robot_seed" in state:
            self.robot_seed = state["robot_seed"]
