"""``Redundant3PRRRVectorEnv``: ``num_envs`` copies of :class:`Redundant3PRRR` as numpy arrays.

No per-env Python loop in ``step``: the whole batch is one call of the same code the single env runs
(:mod:`pkm_env.envs._core`), so a native vector env equals a ``SyncVectorEnv`` of single envs with the
same seeds step for step (tested). Per-env Python work happens only at resets (drawing the ``random``
task of an env) and, with ``episode_scores="exact"``, when an episode completes.

Registered as the ``vector_entry_point`` of ``pkm_env/Redundant3PRRR-v0``::

    envs = gymnasium.make_vec("pkm_env/Redundant3PRRR-v0", num_envs=1024, task="random")
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..errors import InvalidInputError
from ..scores import score_motion
from . import _core
from .redundant_3prrr import check_common, init_common, select_task, terminated_scores
from .rendering import Renderer

__all__ = ["Redundant3PRRRVectorEnv"]

_MODES = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP}


class Redundant3PRRRVectorEnv(VectorEnv):
    """A batch of ``num_envs`` :class:`~pkm_env.envs.redundant_3prrr.Redundant3PRRR` environments.

    Parameters
    ----------
    num_envs : int
        Number of environments (>= 1).
    task, robot_params, dt, rigidity_threshold, reward_weights, disturbance, task_pool, task_bank, task_bank_dir
        As for the single env (same defaults): ``task="random"`` draws each env's tasks from the cached
        task bank with that env's generator, so an autoreset costs microseconds.
    episode_scores : {"fast", "exact", None}
        As for the single env: ``"fast"`` (default) takes the SPEC scores from running maxima/minima over
        the sub-samples the env evaluates anyway (equal to ``score_motion`` on the same motion, tested);
        ``"exact"`` calls ``score_motion`` per completed episode (about 15 ms each). After a termination
        both give the running scores of the motion up to it, with ``feasible`` False.
    autoreset_mode : {"next_step", "same_step"} or gymnasium.vector.AutoresetMode
        ``next_step`` (Gymnasium's default) or ``same_step`` (what the SB3 adapter uses).
    max_episode_steps : int, optional
        Extra truncation after this many steps (``gymnasium.make_vec`` passes the registered 300).
    render_mode : {None, "rgb_array"}
        ``render()`` returns a tuple of frames, one per env.
    action_mode : {"velocity", "acceleration"}
        As for the single env: ``"velocity"`` (default) commands the zeta speeds, ``"acceleration"`` picks
        each zeta acceleration inside its admissible interval (:mod:`pkm_env.envs.action_modes`).
    observation : {"basic", "lookahead"}
        As for the single env: ``"lookahead"`` appends 11 entries (:mod:`pkm_env.envs.observations`).

    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs=1, task="rotate-singular", robot_params=None, dt=0.01, rigidity_threshold=0.15,
                 reward_weights=None, episode_scores="fast", disturbance=False, task_pool=None, task_bank=4096,
                 task_bank_dir=None, autoreset_mode="next_step", max_episode_steps=None, render_mode=None,
                 action_mode="velocity", observation="basic"):
        if not (isinstance(num_envs, (int, np.integer)) and num_envs >= 1):
            raise InvalidInputError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        check_common(task, episode_scores, None, rigidity_threshold, render_mode, self.metadata)
        mode = _MODES.get(autoreset_mode, autoreset_mode) if isinstance(autoreset_mode, str) else autoreset_mode
        if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
            raise InvalidInputError(f"autoreset_mode must be 'next_step' or 'same_step', got {autoreset_mode!r}")
        if max_episode_steps is not None and not (isinstance(max_episode_steps, (int, np.integer))
                                                  and max_episode_steps >= 1):
            raise InvalidInputError(f"max_episode_steps must be None or an integer >= 1, got {max_episode_steps!r}")
        self.num_envs = int(num_envs)
        init_common(self, self.num_envs, task, robot_params, dt, rigidity_threshold, reward_weights, episode_scores,
                    disturbance, task_pool, render_mode, action_mode, task_bank=task_bank, task_bank_dir=task_bank_dir,
                    observation=observation)
        self.autoreset_mode = mode
        self.max_episode_steps = max_episode_steps
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.single_action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        lo, hi = _core.observation_bounds(observation)
        self.single_observation_space = spaces.Box(lo, hi, dtype=np.float32)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._rngs = None
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._renderers = None
        self._reasons = None

    # ------------------------------------------------------------------ API
    def reset(self, *, seed=None, options=None):
        """Reset every env; ``seed`` int seeds env i with ``seed + i`` (as ``SyncVectorEnv``)."""
        super().reset(seed=seed)
        n = self.num_envs
        if seed is None:
            if self._rngs is None:
                self._rngs = [seeding.np_random(None)[0] for _ in range(n)]
        elif isinstance(seed, (int, np.integer)):
            self._rngs = [seeding.np_random(int(seed) + i)[0] for i in range(n)]
        elif len(seed) == n:
            self._rngs = [seeding.np_random(s)[0] for s in seed]
        else:
            raise InvalidInputError(f"seed must be None, an int or a list of {n} ints, got {seed!r}")
        self._options = options
        self._reset_envs(np.arange(n), options)
        self._autoreset[:] = False
        return self._core.observation(), self._reset_info(np.ones(n, dtype=bool))

    def _reset_envs(self, idx, options=None):
        spec = options.get("task", self.task_spec) if isinstance(options, dict) else self.task_spec
        if spec != "random":            # the same task for all (no draw from the envs' generators)
            tasks = [select_task(self.task_spec, options, self._rngs[idx[0]], self._tasks, self.task_pool)] * len(idx)
        else:                           # the first call checks the options; a plain draw needs no more
            tasks = [select_task(self.task_spec, options, self._rngs[idx[0]], self._tasks, self.task_pool)]
            if isinstance(options, dict) and options.get("task_seed") is not None:
                tasks *= len(idx)
            else:
                draw, pool = self._tasks.draw, self.task_pool
                tasks += [draw(self._rngs[i], pool) for i in idx[1:]]
        self._core.reset(idx, tasks)

    def _reset_info(self, mask):
        c = self._core
        return {"task_id": np.array([t.task_id for t in c.tasks], dtype=object), "_task_id": mask,
                "duration": c.T.copy(), "_duration": mask}

    def step(self, actions):
        """Step every env with ``actions`` (num_envs, 3); autoreset as ``autoreset_mode`` says."""
        try:
            a = np.asarray(actions, dtype=np.float64)
        except (TypeError, ValueError):
            a = None
        if a is None or a.shape != (self.num_envs, 3) or not np.isfinite(a).all():
            raise InvalidInputError(f"actions: expected a finite array of shape ({self.num_envs}, 3) in [-1, 1] "
                                    f"(out-of-box values are clipped), got {actions!r}")
        c = self._core
        next_step = self.autoreset_mode == AutoresetMode.NEXT_STEP
        pending = self._autoreset.copy() if next_step else np.zeros(self.num_envs, dtype=bool)
        out = c.info_arrays(c.step(a))          # the pending envs' rows are discarded below
        keep = ~pending
        reward = out.pop("reward")
        terminated, truncated = out.pop("terminated") & keep, out.pop("truncated") & keep
        stroke, _ = out.pop("stroke_exit"), out.pop("unreachable")
        if self.max_episode_steps is not None:
            truncated |= keep & ~terminated & (c.step_idx >= self.max_episode_steps)
        done = terminated | truncated
        info = dict(out)
        ip = np.flatnonzero(pending)
        for key in out:
            if ip.size:                 # as SyncVectorEnv: the reset envs carry no step info (zeros, masked)
                info[key][ip] = 0       # (fresh arrays from info_arrays: in place)
            info["_" + key] = keep
        if terminated.any():
            if self._reasons is None:   # np.full of an object is slow: copy a template
                self._reasons = np.full(self.num_envs, "unreachable", dtype=object)
            reason = self._reasons.copy()
            reason[stroke] = "stroke"
            info["termination_reason"] = reason
            info["_termination_reason"] = terminated
        scored = terminated | (truncated & (c.step_idx * c.dt >= c.T - 1e-9))
        if self.episode_scores is not None and scored.any():
            info["episode_scores"] = self._scores(np.flatnonzero(scored), terminated)
            info["_episode_scores"] = scored
        if next_step:
            idx = np.flatnonzero(pending)
            if idx.size:
                self._reset_envs(idx, self._options)
                reward[idx] = 0.0
            self._autoreset = done
            obs = c.observation()
        else:
            obs = c.observation()
            idx = np.flatnonzero(done)
            if idx.size:
                final_obs = np.full(self.num_envs, None, dtype=object)
                for i in idx:
                    final_obs[i] = obs[i].copy()
                top = {}                # as SyncVectorEnv: the reset envs' top-level step info is masked out
                for key, v in info.items():
                    top[key] = v & ~done if key.startswith("_") else (
                        np.where(done, np.zeros((), v.dtype), v) if key in out else v)
                info = {"final_obs": final_obs, "_final_obs": done.copy(), "final_info": info,
                        "_final_info": done.copy(), **top}
                self._reset_envs(idx, self._options)
                obs = c.observation()
        return obs, reward, terminated, truncated, info

    def _scores(self, idx, terminated):
        """Dict of (num_envs,) arrays of the SPEC scores of the envs ``idx`` (mask in the caller).

        Terminated envs get the running scores of their motion so far with ``feasible`` False.
        """
        c = self._core
        mask = np.zeros(self.num_envs, dtype=bool)
        mask[idx] = True
        if self.episode_scores == "fast":
            out = {}
            for key, v in c.fast_scores_arrays(idx).items():
                out[key] = np.zeros(self.num_envs, dtype=v.dtype)
                out[key][idx] = v
                out["_" + key] = mask.copy()
            out["feasible"] &= ~terminated
            has = mask & ~terminated    # a terminated episode has no disturbance study (as the single env)
            for key in [k for k in out if k.startswith("disturbed_")]:
                if has.any():
                    out[key][~has], out["_" + key] = 0.0, has.copy()
                else:
                    del out[key], out["_" + key]
            return out
        rows = {}
        for i in idx:
            if terminated[i]:
                rows[i] = terminated_scores(c.fast_scores(int(i)))
                continue
            t, z, zd, zdd = c.motion(int(i))
            rows[i] = score_motion(self.robot, c.tasks[i], t, z, zd, zdd, disturbance=self.disturbance).as_dict()
        out = {}
        for key in dict.fromkeys(k for r in rows.values() for k in r):
            v = next(r[key] for r in rows.values() if key in r)
            arr = np.zeros(self.num_envs, dtype=type(v))
            has = mask.copy()
            for i, r in rows.items():
                if key in r:
                    arr[i] = r[key]
                else:
                    has[i] = False
            out[key] = arr
            out["_" + key] = has
        return out

    def render(self):
        """A tuple of (H, W, 3) uint8 frames, one per env (``render_mode="rgb_array"``)."""
        if self.render_mode is None:
            return None
        if self._renderers is None:
            self._renderers = Renderer(self.robot.params, "rgb_array", self.metadata["render_fps"])
        return tuple(self._renderers.render(self._core, i) for i in range(self.num_envs))

    def close_extras(self, **kwargs):
        """Drop the renderer."""
        self._renderers = None

    def __getstate__(self):
        d = self.__dict__.copy()
        d["_renderers"] = None
        return d
