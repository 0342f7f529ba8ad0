"""``pkm render POLICY --task ID --out F.gif``: an episode of a policy or planner as an animation.

The env's ``rgb_array`` frames (:mod:`pkm_env.envs.rendering`: the guides with the carriages at their zeta,
the chains, the end-effector on its path, the rigidity bar and the six effort ratios against their limit
line) of one episode, every ``every``-th control step plus the last, written with ``imageio`` as a GIF
(``.gif``) or an MP4 (``.mp4``, imageio-ffmpeg). The policy runs in the env settings it was trained with
(its ``meta.json``), a planner in the default env. An existing file is kept unless ``force``.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np

from baselines.rollout import run_episode
from pkm_env.errors import InvalidInputError

from .evaluate import make_eval_env, policy_env_kwargs, resolve_policy

__all__ = ["FrameRecorder", "render_episode", "write_animation", "FORMATS"]

#: the file types written, by suffix
FORMATS = (".gif", ".mp4")


class FrameRecorder(gym.Wrapper):
    """Keeps the env's ``rgb_array`` frame after a reset and after every ``every``-th step (and the last)."""

    def __init__(self, env, every: int = 1):
        super().__init__(env)
        self.every, self.frames, self._k = int(every), [], 0

    def reset(self, **kwargs):
        """Reset the env and keep its first frame."""
        out = self.env.reset(**kwargs)
        self.frames, self._k = [self.env.render()], 0
        return out

    def step(self, action):
        """Step the env and keep its frame every ``every`` steps (and at the episode's end)."""
        out = self.env.step(action)
        self._k += 1
        if self._k % self.every == 0 or out[2] or out[3]:
            self.frames.append(self.env.render())
        return out


def render_episode(spec: str, task_id: str, seed: int | None = None, *, every: int = 2):
    """The frames (list of (H, W, 3) uint8) and the :class:`baselines.rollout.Episode` of one episode."""
    if int(every) < 1:
        raise InvalidInputError(f"every must be an integer >= 1, got {every!r}")
    kwargs = dict(policy_env_kwargs(spec), render_mode="rgb_array")
    env = FrameRecorder(make_eval_env(kwargs), every)
    policy = resolve_policy(spec, env_kwargs=kwargs)
    ep = run_episode(env, policy, task_id, seed)
    frames = env.frames
    env.close()
    return frames, ep


def write_animation(path, frames, fps: int = 25, *, force: bool = False) -> Path:
    """Write ``frames`` to ``path`` (.gif or .mp4) at ``fps``; an existing file is kept unless ``force``."""
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise InvalidInputError(f"--out must end in {' or '.join(FORMATS)}, got {str(path)!r}")
    if path.exists() and not force:
        raise InvalidInputError(f"--out {str(path)!r} exists; pass --force to replace it")
    if not frames:
        raise InvalidInputError("no frames to write")
    try:
        import imageio.v2 as imageio
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ImportError('pkm render needs imageio: pip install "pkm-env[render]"') from exc
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".gif":
        imageio.mimsave(path, [np.asarray(f) for f in frames], duration=1000.0 / fps, loop=0)
    else:
        imageio.mimsave(path, [np.asarray(f) for f in frames], fps=fps, macro_block_size=1)
    return path
