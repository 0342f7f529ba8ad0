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
- ``expert_label_clipped`` (N+1,) (from :func:`baselines.recording.record_demonstrations`): how many axes (0-3)
  whose acceleration-mode label was clipped to the admissible interval (0 in velocity mode).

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
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pkm_env.envs import register_envs
from pkm_env.envs.redundant_3prrr import Redundant3PRRR

from .errors import DatasetError, require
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
