"""``Redundant3PRRRVectorEnv``: ``num_envs`` copies of :class:`Redundant3PRRR` as numpy arrays.

No per-env Python loop in ``step``: the whole batch is one call of the same code the single env runs
(:mod:`pkm_env.envs._core`), so a native vector env equals a ``SyncVectorEnv`` of single envs with the
same seeds step for step (tested). The envs that finish are reset (on ``task="random"``: from the
rows of the task bank, :meth:`pkm_env.envs._core.Core.reset_rows`) and scored in one compiled call each;
per-env Python work happens only with ``episode_scores="exact"``, when an episode completes, and when a
``Task`` object is asked for (built from its bank row at the first request).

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
from ..task_bank import training_seeds
from . import _core
from .redundant_3prrr import check_common, init_common, select_task, terminated_scores
from .rendering import Renderer

__all__ = ["Redundant3PRRRVectorEnv"]

_MODES = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP}


class UniformStreams:
    """The ``rng.random()`` draws of each env's generator, drawn ahead in blocks (for the task draws).

    ``take(idx)`` returns env i's next draw for each i in ``idx`` (m,) int: the values that successive
    ``rngs[i].random()`` calls return (``Generator.random(k)`` fills from the same stream in order), at
    the cost of a few numpy calls for all the envs instead of one generator call per env.

    Parameters
    ----------
    rngs : list of numpy.random.Generator
        One per env; advanced by ``block`` draws each time an env's drawn values run out.
    block : int
        Draws per refill.

    """

    def __init__(self, rngs, block: int = 32):
        self.rngs, self.block = rngs, int(block)
        self.values = np.empty((len(rngs), self.block))
        self.next = np.full(len(rngs), self.block, dtype=np.int64)     # all empty: filled at the first take

    def take(self, idx: np.ndarray) -> np.ndarray:
        """The next draw (len(idx),) float64 in [0, 1) of each env ``idx`` (distinct ints)."""
        self._refill(idx)
        pos = self.next[idx]
        self.next[idx] = pos + 1
        return self.values[idx, pos]

    def take_rows(self, idx: np.ndarray, scale: int, limit: int):
        """``int(take(idx) * scale)`` (len(idx),) int64 and how many are ``>= limit`` (one compiled call)."""
        if _core.numba_available():
            out = np.empty(len(idx), dtype=np.int64)
            beyond = _core._nbv.draw_nb(self.values, self.next, idx, scale, limit, out)
            if beyond >= 0:
                return out, beyond
        out = (self.take(idx) * scale).astype(np.int64)
        return out, int(np.count_nonzero(out >= limit))

    def _refill(self, idx):
        pos = self.next[idx]
        for i in idx[pos >= self.block]:
            self.values[i] = self.rngs[i].random(self.block)
            self.next[i] = 0


class Redundant3PRRRVectorEnv(VectorEnv):
    """A batch of ``num_envs`` :class:`~pkm_env.envs.redundant_3prrr.Redundant3PRRR` environments.

    Parameters
    ----------
    num_envs : int
        Number of environments (>= 1).
    task, robot_params, dt, rigidity_threshold, reward_weights, disturbance, task_pool, task_bank, task_bank_dir
        As for the single env (same defaults; also ``task_sampling``): ``task="random"`` draws each env's
        tasks from the cached task bank with that env's generator, so an autoreset costs microseconds.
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
    observation : {"basic", "lookahead", "horizon"}
        As for the single env: ``"lookahead"`` appends 11 entries, ``"horizon"`` 17
        (:mod:`pkm_env.envs.observations`).

    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs=1, task="rotate-singular", robot_params=None, dt=0.01, rigidity_threshold=0.15,
                 reward_weights=None, episode_scores="fast", disturbance=False, task_pool=None, task_bank=4096,
                 task_bank_dir=None, autoreset_mode="next_step", max_episode_steps=None, render_mode=None,
                 action_mode="velocity", observation="basic", task_sampling=None, force_margin=None):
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
                    observation=observation, task_sampling=task_sampling, force_margin=force_margin)
        self.autoreset_mode = mode
        self.max_episode_steps = max_episode_steps
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.single_action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        lo, hi = _core.observation_bounds(observation)
        self.single_observation_space = spaces.Box(lo, hi, dtype=np.float32)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._rngs = None
        self._uniform = None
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
        if seed is not None or self._uniform is None:
            self._uniform = UniformStreams(self._rngs)
        self._options = options
        self._reset_envs(np.arange(n), options)
        self._autoreset[:] = False
        return self._core.observation(), self._reset_info(np.ones(n, dtype=bool))

    def _reset_envs(self, idx, options=None):
        for key in ("start_zeta", "robot_seed"):
            if isinstance(options, dict) and key in options:
                raise InvalidInputError(f"reset options: {key!r} is an option of the single env "
                                        "(pkm_env/Redundant3PRRR-v0), not of the vector env")
        spec = options.get("task", self.task_spec) if isinstance(options, dict) else self.task_spec
        opts = options if isinstance(options, dict) else {}
        plain = (spec == "random" and (options is None or isinstance(options, dict))
                 and set(opts) <= {"task", "task_seed"} and opts.get("task_seed") is None)
        cache = self._tasks
        if plain and cache.sampling is not None:            # task_sampling: the same draws, mapped
            self._core.reset_rows(idx, cache.bank, cache.draw_rows(self._uniform.take(idx)))
            return
        if plain and cache.bank_size and not cache.lazy:    # draws from the bank: one compiled reset of the rows
            draws, beyond = self._uniform.take_rows(idx, cache.bank_size if self.task_pool is None else self.task_pool,
                                                    cache.bank_size)
            if beyond:                  # a task_pool larger than the bank: those tasks as Task objects
                out = np.flatnonzero(draws >= cache.bank_size)
                self._core.reset(idx[out], [cache.get("random", int(training_seeds(k))) for k in draws[out]])
                inside = draws < cache.bank_size
                idx, draws = idx[inside], draws[inside]
            if idx.size:
                self._core.reset_rows(idx, cache.bank, draws)
            return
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
        return {"task_id": c.tasks.task_ids(), "_task_id": mask, "duration": c.T.copy(), "_duration": mask}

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
        ip = np.flatnonzero(pending)    # as SyncVectorEnv: the envs reset now carry no step info (zeros, masked)
        out = c.info_arrays(c.step(a), ip)
        keep = ~pending
        reward = out.pop("reward")
        terminated, path_end = out.pop("terminated"), out.pop("truncated")     # path_end: the env's own truncation
        stroke, _ = out.pop("stroke_exit"), out.pop("unreachable")
        truncated = path_end
        if self.max_episode_steps is not None:
            truncated = path_end | (keep & ~terminated & (c.step_idx >= self.max_episode_steps))
        done = terminated | truncated
        info = {**out, **{"_" + key: keep for key in out}}
        if terminated.any():
            if self._reasons is None:   # np.full of an object is slow: copy a template
                self._reasons = np.full(self.num_envs, "unreachable", dtype=object)
            reason = self._reasons.copy()
            reason[stroke] = "stroke"
            info["termination_reason"] = reason
            info["_termination_reason"] = terminated
        scored = terminated | path_end
        if self.episode_scores is not None and scored.any():
            info["episode_scores"] = self._scores(np.flatnonzero(scored), terminated)
            info["_episode_scores"] = scored
        if next_step:
            if ip.size:                 # their reward is 0 (info_arrays)
                self._reset_envs(ip, self._options)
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
        if self.episode_scores == "fast":
            return c.fast_scores_masked(idx, terminated)
        mask = np.zeros(self.num_envs, dtype=bool)
        mask[idx] = True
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
