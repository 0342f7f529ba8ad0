"""Recording expert demonstrations (``pkm demos``): planner rollouts through the env, fanned out, as a dataset.

:func:`record_demonstrations` rolls an expert (a planner of :data:`planners.PLANNERS`, through
:class:`baselines.planner_policy.PlannerPolicy`) out on training tasks (:func:`training_seeds`: never a
held-out or validation seed), one task per fan-out unit (:func:`demonstration_task`; serially, on processes
or on Ray, with ``--resume``), and writes them with :func:`baselines.demonstrations.write_dataset`.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from pkm_env.envs import register_envs
from pkm_env.envs.action_modes import check_action_mode
from pkm_env.errors import InvalidInputError
from pkm_env.tasks import NEVER_TRAINED_SEEDS, TASK_IDS, make_task
from planners import get_planner

from . import rollout  # rollout.run_episode looked up per call (a test interrupts it there)
from .demonstrations import recording_kwargs, write_dataset
from .errors import require
from .parallel import fan_out
from .planner_policy import PlannerPolicy
from .policies import prepare_output_dir

__all__ = ["record_demonstrations", "demonstration_task", "training_seeds", "reserved_seeds", "PARTIAL_DIR"]

#: random-task seeds that demonstrations never use: the held-out, validation and test tasks
def reserved_seeds() -> set:
    """The seeds demonstrations skip: held-out 10000-10099, validation 9000-9099 and 30000-30899, test 20000-20999."""
    return set().union(*(r for _, r in NEVER_TRAINED_SEEDS))


def training_seeds(first: int, n: int) -> list:
    """``n`` consecutive random-task seeds from ``first`` on, skipping :func:`reserved_seeds`."""
    bad, out, s = reserved_seeds(), [], int(first)
    while len(out) < n:
        if s not in bad:
            out.append(s)
        s += 1
    return out


#: folder under the dataset root holding the per-task results until the dataset is written (``--resume``)
PARTIAL_DIR = ".pkm-demos-tasks"
#: per worker process: ``(env, expert policy)`` per recording setting, reused from task to task
_WORKER_CACHE: dict = {}


def _worker_env_policy(expert: str, env_kwargs: dict, planner_options: dict):
    import gymnasium as gym

    key = repr((expert, sorted(env_kwargs.items()), sorted(planner_options.items())))
    if key not in _WORKER_CACHE:
        register_envs()
        env = gym.make("pkm_env/Redundant3PRRR-v0", **env_kwargs)
        base = env.unwrapped
        _WORKER_CACHE[key] = (env, PlannerPolicy(expert, robot=base.robot, dt=base.dt,
                                                 action_mode=base.action_mode, force_margin=base.force_margin,
                                                 **planner_options))
    return _WORKER_CACHE[key]


def demonstration_task(spec: dict) -> dict:
    """Every run of one task of :func:`record_demonstrations` (clean first, then the noisy copies).

    ``spec``: ``expert, task, seed`` (the task's), ``noises`` (one std per run), ``index`` (of the task),
    ``noise_seed``, ``only_feasible``, ``env_kwargs``, ``planner_options``. The noise of run ``c`` of task
    ``index`` is drawn from ``SeedSequence(noise_seed, spawn_key=(index, c))``, so a task's episodes do not
    depend on which worker runs it or in which order. Returns ``{"episodes", "dropped", "failed"}``: no
    episode and ``dropped`` when the clean run is infeasible under ``only_feasible`` or the planner failed
    (``failed``: the error).
    """
    env, policy = _worker_env_policy(spec["expert"], spec["env_kwargs"], spec["planner_options"])
    episodes = []
    for c, noise in enumerate(spec["noises"]):
        rng = np.random.default_rng(np.random.SeedSequence(spec["noise_seed"], spawn_key=(spec["index"], c)))
        try:
            ep = rollout.run_episode(env, policy, spec["task"], spec["seed"], noise_std=noise, rng=rng)
        except (ValueError, ArithmeticError) as exc:   # the planner failed on this task (e.g. a NaN plan)
            return {"episodes": [], "dropped": True, "failed": f"{type(exc).__name__}: {exc}"}
        if spec["only_feasible"] and noise == 0.0 and not (ep.final_info.get("episode_scores") or {}).get("feasible"):
            return {"episodes": [], "dropped": True, "failed": ""}
        ep.infos[0]["planning_time_s"] = policy.planning_time_s
        clipped = list(policy.clipped_history) + [0] * len(ep.infos)
        for info, c in zip(ep.infos[1:], clipped):
            info["planning_time_s"] = policy.planning_time_s
            info["noise_std"] = noise
            info["expert_label_clipped"] = c     # axes (0-3) whose label was clipped to [-1, 1]
        ep.motion = None                                 # not part of the dataset: not shipped back
        episodes.append(ep)
    return {"episodes": episodes, "dropped": False, "failed": ""}


def _task_duration(spec) -> float:
    """A task's path duration [s] (the expert's planning time grows with it): the fan-out starts long ones first."""
    return make_task(spec["task"], seed=spec["seed"]).duration


def record_demonstrations(expert: str, task: str, episodes: int, out, *, seed: int = 0, noise_std: float = 0.0,
                          noisy_copies: int = 0, only_feasible: bool = False, force: bool = False,
                          progress: bool = True, env_kwargs: dict | None = None,
                          planner_options: dict | None = None, workers: int = 1, ray_address: str | None = None,
                          resume: bool = False, action_mode: str | None = None) -> Path:
    """Roll the planner ``expert`` out on ``episodes`` tasks and write them as a Minari dataset under ``out``.

    Parameters
    ----------
    expert : str
        Planner name (``ddp``, ``ddp-effort``, ``ikr``, ``truncated``).
    task : str
        Task id; for ``random``, the seeds ``seed, seed+1, ...`` skipping the held-out and validation ones.
    episodes : int
        Number of tasks (>= 1).
    out : path
        Dataset root; an existing non-empty folder is an error unless ``force`` (or ``resume``).
    seed : int
        First task seed and seed of the noise.
    noise_std : float
        Std (action units) of the Gaussian noise on executed actions (>= 0); labels stay clean.
    noisy_copies : int
        With ``noise_std > 0``: each task is recorded once clean and this many times with noise (0: every
        episode noisy).
    only_feasible : bool
        Keep only the tasks whose clean expert episode ran to the end of the path with feasible SPEC
        scores (a filtered expert, for behaviour cloning); the others are counted in the description.
    force, progress : bool
    env_kwargs, planner_options : dict, optional
    workers, ray_address : int, str
        Where the tasks run (see :func:`baselines.parallel.fan_out`); the dataset does not depend on it
        (except the wall-time column ``planning_time_s``).
    resume : bool
        Continue an interrupted run into ``out``: the tasks finished there (``out/.pkm-demos-tasks``) are
        kept, the others are run.
    action_mode : {"velocity", "acceleration"}, optional
        The env's action mode (default: ``env_kwargs``'s, else ``"velocity"``). In ``"acceleration"`` the
        labels are the actions that reproduce the plan's accelerations (:mod:`baselines.acceleration_labels`),
        clipped where the plan leaves the admissible interval: the per-step info ``expert_label_clipped``
        counts the clipped axes and the metadata key ``pkm_label_clip_share`` their share.

    The dataset's env spec holds the env's keyword arguments (``task``, ``action_mode``, ``dt`` and
    ``env_kwargs``), so ``minari.load_dataset(...).recover_environment()`` (or
    :func:`recover_environment`) rebuilds the env it was recorded in; the metadata also holds
    ``pkm_expert``, ``pkm_planner_options``, ``pkm_action_mode`` and ``pkm_env_kwargs``.

    Returns
    -------
    Path
        The dataset folder.

    """
    import gymnasium as gym

    get_planner(expert)
    if task not in TASK_IDS:
        raise InvalidInputError(f"task: unknown id {task!r}; valid: {', '.join(TASK_IDS)}")
    if not (isinstance(episodes, int) and episodes >= 1):
        raise InvalidInputError(f"episodes must be an integer >= 1, got {episodes!r}")
    if not (np.isfinite(noise_std) and noise_std >= 0):
        raise InvalidInputError(f"noise must be a finite number >= 0, got {noise_std!r}")
    if not (isinstance(noisy_copies, int) and noisy_copies >= 0):
        raise InvalidInputError(f"noisy_copies must be an integer >= 0, got {noisy_copies!r}")
    require("minari", "data")
    partial = Path(out) / PARTIAL_DIR
    if resume and partial.is_dir():
        out = Path(out)
        shutil.rmtree(out / "pkm", ignore_errors=True)    # a dataset half written when the run stopped
    else:
        out = prepare_output_dir(out, force=force)
    register_envs()
    env_kwargs, planner_options = dict(env_kwargs or {}), dict(planner_options or {})
    if action_mode is not None:
        env_kwargs["action_mode"] = check_action_mode(action_mode)
    env_kwargs.pop("task", None)                      # the task goes by the reset options (and the spec)
    noises = [0.0] + [noise_std] * noisy_copies if noise_std > 0 and noisy_copies > 0 else [noise_std]
    seeds = training_seeds(seed, episodes) if task == "random" else [None] * episodes
    specs = [{"expert": expert, "task": task, "seed": s, "noises": noises, "index": j, "noise_seed": int(seed),
              "only_feasible": bool(only_feasible), "env_kwargs": env_kwargs, "planner_options": planner_options}
             for j, s in enumerate(seeds)]
    results = fan_out(demonstration_task, specs, workers=workers, ray_address=ray_address, results_dir=partial,
                      resume=resume, progress=progress, desc=f"demos {expert}/{task}", cost=_task_duration)
    recorded = [ep for r in results for ep in r["episodes"]]
    dropped = sum(r["dropped"] for r in results)
    failed = [(sp["seed"], r["failed"]) for sp, r in zip(specs, results) if r["failed"]]
    if not recorded:
        raise InvalidInputError(f"the expert {expert!r} had no feasible episode among {episodes} tasks; nothing "
                                "to write (run without --only-feasible to keep them all)")
    env = gym.make("pkm_env/Redundant3PRRR-v0", **recording_kwargs(task, env_kwargs))
    mode = env.unwrapped.action_mode
    steps = [c for ep in recorded for c in ep.infos[1:]]
    clip_share = float(sum(i["expert_label_clipped"] for i in steps)) / max(3 * len(steps), 1)
    path = write_dataset(out, recorded, dataset_name=f"{expert}-{task}", env=env, algorithm_name=f"planner:{expert}",
                         description=f"{expert} planner (options {planner_options}) replayed through "
                                     f"pkm_env/Redundant3PRRR-v0 (action_mode {mode!r}, env kwargs "
                                     f"{env.spec.kwargs}) on {task} tasks "
                                     f"(first seed {seed}, noise std {noise_std}, {noisy_copies} noisy copies; "
                                     f"{dropped} of {episodes} tasks dropped as infeasible, {len(failed)} of them "
                                     f"because the planner failed: {failed[:5]}; labels clipped to the admissible "
                                     f"interval on {100 * clip_share:.2f} % of the axis-steps)",
                         metadata={"pkm_expert": expert, "pkm_planner_options": planner_options,
                                   "pkm_action_mode": mode, "pkm_env_kwargs": dict(env.spec.kwargs),
                                   "pkm_label_clip_share": clip_share, "pkm_noise_std": float(noise_std),
                                   "pkm_noisy_copies": int(noisy_copies), "pkm_first_seed": int(seed),
                                   "pkm_dropped_tasks": int(dropped)})
    env.close()
    shutil.rmtree(partial, ignore_errors=True)
    return path
