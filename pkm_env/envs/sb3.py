"""Adapter from the native vector env to stable-baselines3's ``VecEnv`` (SB3 does not take Gymnasium vector envs).

>>> from pkm_env.envs.sb3 import make_sb3_vec_env          # doctest: +SKIP
>>> venv = make_sb3_vec_env(64, task="random")            # doctest: +SKIP
>>> model = stable_baselines3.PPO("MlpPolicy", venv)       # doctest: +SKIP

Needs the ``train`` extra (``pip install "pkm-env[train]"``).
"""

from __future__ import annotations

import numpy as np
from gymnasium.vector import AutoresetMode

from ..errors import InvalidInputError
from .vector import Redundant3PRRRVectorEnv

try:
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv
except ImportError as exc:  # pragma: no cover - depends on the install
    raise ImportError('pkm_env.envs.sb3 needs stable-baselines3: pip install "pkm-env[train]"') from exc

__all__ = ["SB3VecEnvAdapter", "make_sb3_vec_env"]


class SB3VecEnvAdapter(VecEnv):
    """SB3 ``VecEnv`` view of a :class:`Redundant3PRRRVectorEnv` in ``same_step`` autoreset mode.

    Per-env ``infos`` hold ``info_keys`` of the step (default ``"cost"``), ``"TimeLimit.truncated"``
    (truncated and not terminated) and, at the end of an episode, ``"terminal_observation"``,
    ``"termination_reason"`` and ``"episode_scores"`` where the vector env gave them.

    Parameters
    ----------
    venv : Redundant3PRRRVectorEnv
        Must use ``autoreset_mode="same_step"``.
    info_keys : tuple of str
        Step info entries copied into every env's info dict.

    """

    def __init__(self, venv: Redundant3PRRRVectorEnv, info_keys=("cost",)):
        if venv.autoreset_mode != AutoresetMode.SAME_STEP:
            raise InvalidInputError("SB3VecEnvAdapter needs a vector env with autoreset_mode='same_step'")
        self.venv = venv
        self.info_keys = tuple(info_keys)
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self.render_mode = venv.render_mode
        self._actions = None

    def reset(self):
        """Reset every env (with the seed of :meth:`seed` and the options of :meth:`set_options`)."""
        seed = self._seeds[0]
        options = self._options[0] or None
        obs, info = self.venv.reset(seed=seed, options=options)
        self.reset_infos = [{} for _ in range(self.num_envs)]
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Store the actions for :meth:`step_wait`."""
        self._actions = actions

    def step_wait(self):
        """``obs, rewards, dones, infos`` in SB3's convention."""
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        dones = terminated | truncated
        cols = [(k, info[k].tolist()) for k in self.info_keys if k in info]
        tl = (truncated & ~terminated).tolist()
        infos = [{"TimeLimit.truncated": tl[i]} for i in range(self.num_envs)]
        for k, vals in cols:
            for i in range(self.num_envs):
                infos[i][k] = vals[i]
        for i in np.flatnonzero(dones):
            d = infos[i]
            d["terminal_observation"] = info["final_obs"][i]
            fi = info["final_info"]
            if "termination_reason" in fi and fi["_termination_reason"][i]:
                d["termination_reason"] = fi["termination_reason"][i]
            if "episode_scores" in fi and fi["_episode_scores"][i]:
                sc = fi["episode_scores"]      # per-key masks: a terminated episode has no disturbed_* scores
                d["episode_scores"] = {k: v[i].item() for k, v in sc.items()
                                       if not k.startswith("_") and sc.get("_" + k, fi["_episode_scores"])[i]}
        return obs, reward.astype(np.float32), dones, infos

    def close(self) -> None:
        """Close the vector env."""
        self.venv.close()

    def get_attr(self, attr_name, indices=None):
        """The vector env's attribute, once per index (the envs share it)."""
        return [getattr(self.venv, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name, value, indices=None):
        """Not supported per env: the envs are one batched object."""
        raise InvalidInputError("set_attr is not supported by SB3VecEnvAdapter; construct a new vector env")

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        """Call a method of the vector env once per index."""
        return [getattr(self.venv, method_name)(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        """No env is wrapped."""
        return [False for _ in self._get_indices(indices)]

    def get_images(self):
        """One (H, W, 3) frame per env (needs ``render_mode="rgb_array"``)."""
        frames = self.venv.render()
        return list(frames) if frames is not None else [None] * self.num_envs


def make_sb3_vec_env(num_envs: int, *, info_keys=("cost",), **kwargs) -> SB3VecEnvAdapter:
    """An :class:`SB3VecEnvAdapter` over ``Redundant3PRRRVectorEnv(num_envs, autoreset_mode="same_step", **kwargs)``."""
    return SB3VecEnvAdapter(Redundant3PRRRVectorEnv(num_envs, autoreset_mode="same_step", **kwargs),
                            info_keys=info_keys)
