"""Expert demonstrations as a Minari dataset (HDF5, written with ``create_dataset_from_buffers``: no jax).

Layout: ``pkm demos ... --out DIR`` writes the dataset ``pkm/<expert>-<task>-v0`` under ``DIR`` (which is
used as ``MINARI_DATASETS_PATH`` while writing), i.e. ``DIR/pkm/<expert>-<task>-v0/data/main_data.hdf5``
and ``metadata.json``. Per episode (Minari's layout): ``observations`` (N+1, D), ``actions`` (N, 3) (the
actions executed, noise included), ``rewards``/``terminations``/``truncations`` (N,), and ``infos[k]``
(N+1, ...) where row 0 is the reset info:

- every scalar (or fixed-shape numeric) key that the env's step ``info`` always has, NaN at row 0 where
  the reset info lacks it;
- ``expert_action`` (N+1, 3): the expert's clean action at ``observations[i]`` (NaN at the last row): the
  behaviour-cloning label, which differs from ``actions`` when demonstrations were recorded with noise;
- ``score_<key>`` (N+1,): the episode's SPEC scores from the final info, NaN except at the last row;
- ``expert_label_clipped`` (N+1,) (from :func:`record_demonstrations`): the number of axes (0-3) whose
  acceleration-mode label was clipped to the admissible interval (0 in velocity mode).

The dataset's env spec holds the recording env's keyword arguments (:func:`recording_kwargs`: ``task``,
``action_mode``, ``dt``, ...), so Minari's ``recover_environment()`` rebuilds that env; the metadata adds
``pkm_expert``, ``pkm_action_mode``, ``pkm_label_clip_share`` and the recording settings (:func:`dataset_metadata`).

:func:`load_transitions` reads a dataset back into flat arrays for learning and checks it.
"""

from __future__ import annotations

import contextlib
import inspect
import json
import os
import shutil
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pkm_env.envs import register_envs
from pkm_env.envs.action_modes import check_action_mode
from pkm_env.envs.redundant_3prrr import Redundant3PRRR
from pkm_env.errors import InvalidInputError
from pkm_env.tasks import HELDOUT_SEEDS, TASK_IDS, make_task
from planners import get_planner

from . import rollout  # rollout.run_episode looked up per call (a test interrupts it there)
from .errors import DatasetError, require
from .parallel import fan_out
from .planner_policy import PlannerPolicy
from .policies import prepare_output_dir
from .rollout import Episode

__all__ = ["write_dataset", "find_dataset", "load_dataset", "load_transitions", "Transitions", "info_arrays",
           "recording_kwargs", "recover_environment", "dataset_metadata"]


@contextlib.contextmanager
def _datasets_path(path: Path):
    old = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(path)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = old


def _numeric(v):
    """``v`` as a numeric ndarray, or None if it is not a number / fixed numeric array."""
    if isinstance(v, (bool, np.bool_, int, float, np.integer, np.floating)):
        return np.asarray(v, dtype=float)
    if isinstance(v, np.ndarray) and v.dtype.kind in "biuf" and v.size <= 64:
        return v.astype(float)
    return None


def info_arrays(episode: Episode) -> dict:
    """The per-step info of ``episode`` as Minari-ready arrays (see the module docstring), each (N+1, ...)."""
    steps = episode.infos[1:]
    n = len(steps)
    keys = None
    for info in steps:
        ks = {k for k, v in info.items() if _numeric(v) is not None and not k.startswith("score_")}
        keys = ks if keys is None else keys & ks
    out = {}
    for k in sorted(keys or ()):
        vals = [_numeric(info[k]) for info in steps]
        shape = vals[0].shape
        if any(v.shape != shape for v in vals):
            continue
        first = _numeric(episode.infos[0].get(k))
        first = first if first is not None and first.shape == shape else np.full(shape, np.nan)
        out[k] = np.stack([first] + vals)
    lab = np.full((n + 1, episode.labels.shape[1]), np.nan)
    lab[:n] = episode.labels
    out["expert_action"] = lab
    scores = episode.final_info.get("episode_scores") or {}
    for k, v in scores.items():
        x = _numeric(v)
        if x is not None and x.shape == ():
            col = np.full(n + 1, np.nan)
            col[-1] = x
            out[f"score_{k}"] = col
    return out


def recording_kwargs(task: str, env_kwargs: dict | None = None) -> dict:
    """The env's keyword arguments of a recording: ``task``, ``action_mode`` and ``dt`` made explicit.

    These go into the dataset's env spec (JSON), so the recovered env is the recording env. Keys of
    ``env_kwargs`` that are not JSON values (e.g. ``robot_params``) raise :class:`DatasetError`.
    """
    defaults = inspect.signature(Redundant3PRRR.__init__).parameters
    kw = ({"task": task, "action_mode": defaults["action_mode"].default, "dt": defaults["dt"].default}
          | dict(env_kwargs or {}) | {"task": task})
    try:
        json.dumps(kw)
    except TypeError as exc:
        raise DatasetError(f"env_kwargs must be JSON values to go into the dataset's env spec: {exc}") from exc
    return kw


def recover_environment(path, **kwargs):
    """The env the dataset at/under ``path`` was recorded in (Minari's ``recover_environment``).

    ``kwargs`` (e.g. ``render_mode``) are passed on to Minari.
    """
    register_envs()
    return load_dataset(path).recover_environment(**kwargs)


def write_dataset(out_dir, episodes: list[Episode], *, dataset_name: str, env, algorithm_name: str,
                  description: str = "", author: str = "pkm-env", metadata: dict | None = None) -> Path:
    """Write ``episodes`` as the Minari dataset ``pkm/<dataset_name>-v0`` under ``out_dir``.

    Parameters
    ----------
    out_dir : path
        Root of the datasets (``MINARI_DATASETS_PATH`` while writing); created if needed.
    episodes : list of Episode
    dataset_name : str
        e.g. ``"ddp-random"``.
    env : gymnasium.Env
        The env that produced the episodes (its spec, keyword arguments included, and spaces go into the
        metadata: make it with :func:`recording_kwargs`).
    algorithm_name, description, author : str
    metadata : dict, optional
        Extra JSON keys for ``metadata.json`` (Minari's ``update_metadata``), e.g. ``pkm_expert``.

    Returns
    -------
    Path
        The dataset folder ``out_dir/pkm/<dataset_name>-v0``.

    """
    minari = require("minari", "data")
    from minari.data_collector import EpisodeBuffer

    if not episodes:
        raise DatasetError("no episodes to write")
    out_dir = Path(out_dir).resolve()           # Minari mis-joins a relative MINARI_DATASETS_PATH
    out_dir.mkdir(parents=True, exist_ok=True)
    dataset_id = f"pkm/{dataset_name}-v0"
    buffers = []
    for i, ep in enumerate(episodes):
        options = {"task": ep.task_id} | ({"task_seed": int(ep.seed)} if ep.seed is not None else {})
        buffers.append(EpisodeBuffer(
            id=i, seed=None if ep.seed is None else int(ep.seed), options=options,
            observations=np.asarray(ep.observations), actions=np.asarray(ep.actions),
            rewards=np.asarray(ep.rewards, dtype=float), terminations=np.asarray(ep.terminations, bool),
            truncations=np.asarray(ep.truncations, bool), infos=info_arrays(ep)))
    with _datasets_path(out_dir), warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)   # code_permalink / author_email / eval_env reminders
        minari.create_dataset_from_buffers(
            dataset_id, buffers, env=env, algorithm_name=algorithm_name, author=author,
            author_email="pkm-env@localhost", code_permalink="pkm-env", description=description or dataset_id,
            data_format="hdf5", observation_space=env.observation_space, action_space=env.action_space)
    path = out_dir / "pkm" / f"{dataset_name}-v0"
    if metadata:
        minari.MinariDataset(path / "data").storage.update_metadata(dict(metadata))
    return path


def find_dataset(path) -> Path:
    """The ``data`` folder of the one dataset at or under ``path``; :class:`DatasetError` otherwise."""
    p = Path(path)
    if not p.exists():
        raise DatasetError(f"dataset path {str(p)!r} does not exist")
    if p.is_file():
        p = p.parent
    for cand in (p, p / "data"):
        if (cand / "metadata.json").is_file() and (cand / "main_data.hdf5").exists():
            return cand
    found = sorted({m.parent for m in p.glob("**/data/metadata.json")})
    if len(found) == 1:
        return found[0]
    if not found:
        raise DatasetError(f"no Minari dataset (data/metadata.json and data/main_data.hdf5) under {str(p)!r}")
    raise DatasetError(f"several datasets under {str(p)!r}: {', '.join(str(f.parent) for f in found)}; pick one")


def load_dataset(path, *, env=None):
    """Open the Minari dataset at/under ``path``; with ``env``, check its spaces against the env's."""
    minari = require("minari", "data")
    data = find_dataset(path)
    if not (data / "main_data.hdf5").is_file():
        raise DatasetError(f"dataset {str(data)!r} lacks main_data.hdf5 (is it an HDF5 dataset?)")
    try:
        json.loads((data / "metadata.json").read_text())
        ds = minari.MinariDataset(data)
        _ = ds.total_episodes
    except Exception as exc:  # JSON, HDF5 (OSError), Minari's ValueError/KeyError ...
        raise DatasetError(f"dataset {str(data)!r} is corrupt or unreadable: {type(exc).__name__}: {exc}") from exc
    if env is not None:
        check_dataset_spaces(ds, env.observation_space, env.action_space, where=str(data))
    return ds


def dataset_metadata(path) -> dict:
    """The ``metadata.json`` of the dataset at/under ``path``, plus ``action_mode`` (from its env spec).

    ``action_mode`` is the env spec's keyword (``"velocity"``, the env's default, for datasets recorded
    before the spec held the env's keyword arguments).
    """
    data = find_dataset(path)
    try:
        md = json.loads((data / "metadata.json").read_text())
        spec = json.loads(md.get("env_spec") or "{}")
    except (OSError, ValueError) as exc:
        raise DatasetError(f"dataset {str(data)!r}: unreadable metadata.json: {exc}") from exc
    kwargs = spec.get("kwargs") or {}
    default = inspect.signature(Redundant3PRRR.__init__).parameters["action_mode"].default
    return md | {"env_kwargs": kwargs, "action_mode": kwargs.get("action_mode", default)}


def check_dataset_spaces(ds, observation_space, action_space, *, where: str = "") -> None:
    """:class:`DatasetError` unless the dataset's spaces have the given shapes and bounds."""
    for what, mine, theirs in (("observation", ds.observation_space, observation_space),
                               ("action", ds.action_space, action_space)):
        same = (tuple(mine.shape) == tuple(theirs.shape)
                and np.allclose(np.asarray(mine.low, float), np.asarray(theirs.low, float))
                and np.allclose(np.asarray(mine.high, float), np.asarray(theirs.high, float)))
        if not same:
            raise DatasetError(f"dataset {where!r} was recorded with {what} space {mine}, expected {theirs}")


@dataclass
class Transitions:
    """A dataset flattened over episodes (N transitions).

    observations (N, D), actions (N, A) executed, labels (N, A) expert actions (= actions if absent),
    rewards (N,), episode_starts (N,) bool, terminations (N,) bool, episode_ids (N,) int,
    scores: one dict of the final SPEC scores per episode, and tasks: ``(task_id, seed)`` per episode (from
    the episodes' reset options).
    """

    observations: np.ndarray
    actions: np.ndarray
    labels: np.ndarray
    rewards: np.ndarray
    episode_starts: np.ndarray
    terminations: np.ndarray
    episode_ids: np.ndarray
    scores: list
    n_episodes: int
    tasks: list | None = None


def load_transitions(path, *, env=None, observation_space=None, action_space=None) -> Transitions:
    """Read the dataset at/under ``path`` into :class:`Transitions`, checking shapes and finiteness."""
    ds = load_dataset(path, env=env)
    if observation_space is not None and action_space is not None:
        check_dataset_spaces(ds, observation_space, action_space, where=str(path))
    obs, act, lab, rew, start, term, ids, scores = [], [], [], [], [], [], [], []
    try:
        episodes = list(ds.iterate_episodes())
    except Exception as exc:
        raise DatasetError(f"dataset {str(path)!r}: episodes unreadable: {type(exc).__name__}: {exc}") from exc
    if not episodes:
        raise DatasetError(f"dataset {str(path)!r} holds no episodes")
    for ep in episodes:
        o, a = np.asarray(ep.observations), np.asarray(ep.actions)
        n = a.shape[0]
        if o.ndim != 2 or a.ndim != 2 or o.shape[0] != n + 1 or n == 0:
            raise DatasetError(f"dataset {str(path)!r}, episode {ep.id}: observations {o.shape} and actions "
                               f"{a.shape} do not have the Minari N+1 / N layout")
        label = np.asarray(ep.infos["expert_action"])[:n] if "expert_action" in ep.infos else a
        if not (np.all(np.isfinite(o)) and np.all(np.isfinite(a)) and np.all(np.isfinite(label))):
            raise DatasetError(f"dataset {str(path)!r}, episode {ep.id}: non-finite observations or actions")
        obs.append(o[:n])
        act.append(a)
        lab.append(label)
        rew.append(np.asarray(ep.rewards, float))
        s = np.zeros(n, bool)
        s[0] = True
        start.append(s)
        term.append(np.asarray(ep.terminations, bool))
        ids.append(np.full(n, ep.id))
        scores.append({k[len("score_"):]: float(np.asarray(v)[-1]) for k, v in ep.infos.items()
                       if k.startswith("score_")})
    tasks = []
    try:
        for md in ds.storage.get_episode_metadata([int(e.id) for e in episodes]):
            opt = md.get("options") or {}
            seed = opt.get("task_seed")
            tasks.append((str(opt.get("task", "")), None if seed is None else int(seed)))
    except Exception:  # older/foreign datasets without reset options
        tasks = None
    return Transitions(np.concatenate(obs), np.concatenate(act), np.concatenate(lab), np.concatenate(rew),
                       np.concatenate(start), np.concatenate(term), np.concatenate(ids), scores, len(episodes),
                       tasks)


#: random-task seeds that demonstrations never use: the held-out and the validation tasks
def reserved_seeds() -> set:
    """Seeds of held-out (10000-10099) and validation (9000-9099) tasks, excluded from demonstrations."""
    return set(HELDOUT_SEEDS) | set(range(9000, 9100))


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
                                                 action_mode=base.action_mode, **planner_options))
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
