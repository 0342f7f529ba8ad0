"""The policy folder format: what ``pkm train`` writes and ``training/zoo/<name>/`` ships.

==================  ===========================================================================
``policy.zip``      the SB3 model (``model.save``): PPO for ``bc``/``bc+ppo``/``ppo``, SAC for ``sac``
``policy_<i>.zip``  further members of an ensemble (``meta.json`` ``ensemble_size`` > 1): mean action
``obs_norm.npz``    observation normalisation (:class:`~baselines.normalization.ObsNormalizer`)
``meta.json``       ``format``, ``algo``, ``sb3_class``, ``env_id``, ``env_kwargs``, ``observation_shape``,
                    ``action_shape``, ``action_mode`` (absent: ``"velocity"``), ``seed``, ``command``,
                    ``training_time_s``, ``weight_format`` (absent: ``"float32"``; ``"int16-rows"``: the
                    actor's weights on int16 grids, ``training.ship --int16``) (and more)
``actor.npz``       optional torch-free copy of the actors (:mod:`baselines.numpy_policy`)
``eval.json``       the evaluation written by ``training/evaluate.py`` (optional for loading)
==================  ===========================================================================

This module writes folders (:func:`prepare_output_dir`, :func:`save_policy`), reads and checks their
``meta.json`` (:func:`read_policy_meta`) and holds the checks every loaded policy shares
(:func:`check_spaces`, :func:`checked_observation`, :func:`stroke_guard_from_meta`). Loading is
:func:`baselines.policies.load_policy`.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path

import numpy as np

from .errors import CheckpointError, OutputExistsError
from .normalization import ObsNormalizer
from .safety import StrokeGuard

__all__ = ["FORMAT", "SB3_CLASSES", "REQUIRED_FILES", "is_policy_dir", "prepare_output_dir", "save_policy",
           "read_meta_json", "read_policy_meta", "FILTER_COPIED_KEYS", "write_filter_folder", "check_spaces",
           "checked_observation", "stroke_guard_from_meta"]

#: the format tag written into ``meta.json``
FORMAT = "pkm-policy-1"
#: algorithm name -> SB3 class name of the saved model
SB3_CLASSES = {"bc": "PPO", "bc+ppo": "PPO", "bc+dagger": "PPO", "bc+dagger+ppo": "PPO", "ppo": "PPO",
               "sac": "SAC", "tqc": "TQC"}
#: SB3 classes a policy folder may hold; TQC comes from sb3-contrib (extra ``zoo``)
KNOWN_SB3_CLASSES = ("PPO", "SAC", "A2C", "TD3", "TQC")
#: the files every (non-shield) policy folder holds
REQUIRED_FILES = ("policy.zip", "obs_norm.npz", "meta.json")


def is_policy_dir(path) -> bool:
    """True if ``path`` is a folder with a ``meta.json`` (a saved policy, possibly a broken one)."""
    p = Path(path)
    return p.is_dir() and (p / "meta.json").is_file()


def prepare_output_dir(path, *, force: bool = False) -> Path:
    """Create the output folder ``path``; an existing non-empty one is an error unless ``force``.

    With ``force`` the old folder is removed first (never a file or the current directory).
    """
    p = Path(path)
    if p.exists():
        if p.is_file():
            raise OutputExistsError(f"output {str(p)!r} is a file; choose a folder path")
        if any(p.iterdir()):
            if not force:
                raise OutputExistsError(f"output folder {str(p)!r} exists and is not empty; "
                                        "pass --force to overwrite it")
            if p.resolve() in (Path.cwd().resolve(), Path.home().resolve(), Path("/")):
                raise OutputExistsError(f"refusing to remove {str(p)!r}")
            shutil.rmtree(p)
    p.mkdir(parents=True, exist_ok=True)
    return p


def _space_dict(space) -> dict:
    return {"shape": list(space.shape), "low": np.asarray(space.low, float).tolist(),
            "high": np.asarray(space.high, float).tolist(), "dtype": str(space.dtype)}


def save_policy(model, normalizer: ObsNormalizer, path, *, meta: dict, members: list | None = None) -> Path:
    """Write ``model`` (SB3), ``normalizer`` and ``meta`` (merged with the spaces) into the folder ``path``.

    ``members``: further SB3 models of an ensemble (saved as ``policy_1.zip``, ...; the policy acts with the
    mean of all members' deterministic actions). The folder must exist (see :func:`prepare_output_dir`);
    files in it are replaced.
    """
    p = Path(path)
    model.save(p / "policy.zip")
    members = list(members or [])
    for i, m in enumerate(members, start=1):
        m.save(p / f"policy_{i}.zip")
    normalizer.save(p / "obs_norm.npz")
    full = {"format": FORMAT, "sb3_class": type(model).__name__,
            "observation_shape": list(model.observation_space.shape),
            "action_shape": list(model.action_space.shape),
            "observation_space": _space_dict(model.observation_space),
            "action_space": _space_dict(model.action_space), "ensemble_size": 1 + len(members),
            "action_mode": (meta.get("env_kwargs") or {}).get("action_mode", "velocity"),
            "saved_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    full.update(meta)
    (p / "meta.json").write_text(json.dumps(full, indent=2, default=_json_default) + "\n")
    return p


def _json_default(x):
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    return str(x)


def read_meta_json(folder) -> object:
    """The parsed ``meta.json`` of ``folder`` (any JSON value: the callers check its shape).

    Raises :class:`~baselines.errors.CheckpointError` naming the file if it cannot be read or is not JSON.
    """
    path = Path(folder) / "meta.json"
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise CheckpointError(f"{str(path)!r} is not valid JSON: {exc}") from exc


def read_policy_meta(p: Path) -> dict:
    """The checked ``meta.json`` of the policy folder ``p`` (which holds every file of :data:`REQUIRED_FILES`).

    Raises
    ------
    CheckpointError
        If a required file is missing, ``meta.json`` is not JSON, not of :data:`FORMAT` or names an
        unknown SB3 class.

    """
    missing = [f for f in REQUIRED_FILES if not (p / f).is_file()]
    if missing:
        raise CheckpointError(f"policy folder {str(p)!r} lacks {', '.join(missing)} "
                              f"(expected {', '.join(REQUIRED_FILES)})")
    meta = read_meta_json(p)
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise CheckpointError(f"{str(p / 'meta.json')!r} is not a {FORMAT} policy description "
                              f"(format {meta.get('format') if isinstance(meta, dict) else None!r})")
    cls_name = meta.get("sb3_class")
    if cls_name not in KNOWN_SB3_CLASSES:
        raise CheckpointError(f"{str(p / 'meta.json')!r}: unknown sb3_class {cls_name!r}")
    return meta


#: the keys a filter folder (shield, verified fallback) copies from its base policy's ``meta.json``
FILTER_COPIED_KEYS = ("format", "sb3_class", "observation_shape", "action_shape", "observation_space",
                      "action_space", "env_id", "env_kwargs", "action_mode")


def write_filter_folder(base, out, *, kind: str, settings: dict, name: str | None = None, command: str = "",
                        action_modes: tuple = ("velocity", "acceleration"), extra: dict | None = None) -> Path:
    """Write the ``meta.json`` of a filter folder ``out`` around the policy folder ``base``; returns ``out``.

    A filter folder holds no copy of the base's files: ``base_policy`` is the base's path relative to
    ``out``, the base's spaces, env and action mode (:data:`FILTER_COPIED_KEYS`) are copied, ``algo`` is
    ``"<base algo>+<kind>"`` and ``settings`` goes under the key ``kind`` (``"shield"``, ``"fallback"``),
    beside the base's command, seed and training time, ``command`` and the time saved. ``extra`` adds keys.

    Raises
    ------
    CheckpointError
        If ``base`` is not a policy folder (``meta.json`` and ``policy.zip``), or its action mode is not one
        of ``action_modes`` (the filter's model would predict another action than the env executes).

    """
    base, out = Path(base).resolve(), Path(out)
    base_meta_file = base / "meta.json"
    if not base_meta_file.is_file() or not (base / "policy.zip").is_file():
        raise CheckpointError(f"base policy {str(base)!r} is not a policy folder (needs meta.json and policy.zip)")
    base_meta = read_meta_json(base)
    mode = base_meta.get("action_mode", (base_meta.get("env_kwargs") or {}).get("action_mode", "velocity"))
    if mode not in action_modes:
        raise CheckpointError(f"base policy {str(base)!r} was trained with action_mode={mode!r}; the {kind} "
                              f"supports action_mode in {list(action_modes)}")
    meta = {k: base_meta[k] for k in FILTER_COPIED_KEYS if k in base_meta}
    meta.update({"name": name or out.name, **(extra or {}), "algo": f"{base_meta.get('algo', '?')}+{kind}",
                 "base_policy": os.path.relpath(base, out.resolve()), kind: settings,
                 "base_command": base_meta.get("command", ""), "seed": base_meta.get("seed"),
                 "training_time_s": base_meta.get("training_time_s"), "command": command,
                 "saved_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())})
    (out / "meta.json").write_text(json.dumps(meta, indent=2) + "\n")
    return out


def stroke_guard_from_meta(meta: dict):
    """The :class:`~baselines.safety.StrokeGuard` that ``meta["stroke_guard"]`` describes, or None."""
    guard = meta.get("stroke_guard")
    if not guard:
        return None
    return StrokeGuard(**guard)


def checked_observation(policy, obs) -> np.ndarray:
    """``obs`` as float32, or :class:`CheckpointError` if its last axis does not fit ``policy``'s observations."""
    obs = np.asarray(obs, dtype=np.float32)
    if obs.shape[-1:] != policy.observation_space.shape:
        raise CheckpointError(f"policy {policy.name!r} expects observations of shape "
                              f"{policy.observation_space.shape}, got {obs.shape}")
    return obs


def check_spaces(policy, env) -> None:
    """Raise :class:`CheckpointError` unless ``env``'s spaces and ``action_mode`` equal the policy's.

    A folder without ``action_mode`` in its ``meta.json`` was trained with ``"velocity"`` (the only mode
    before it was recorded); an env that does not say its mode is not checked for it.
    """
    trained = getattr(policy, "meta", {}).get("action_mode", "velocity")
    mode = getattr(getattr(env, "unwrapped", env), "action_mode", None)
    if mode is not None and mode != trained:
        raise CheckpointError(f"policy {policy.name!r} was trained with action_mode={trained!r}, the env has "
                              f"action_mode={mode!r}; make the env with action_mode={trained!r}")
    for what, mine, theirs in (("observation", policy.observation_space, env.observation_space),
                               ("action", policy.action_space, env.action_space)):
        same = (tuple(mine.shape) == tuple(theirs.shape)
                and np.allclose(np.asarray(mine.low, float), np.asarray(theirs.low, float))
                and np.allclose(np.asarray(mine.high, float), np.asarray(theirs.high, float)))
        if not same:
            raise CheckpointError(f"policy {policy.name!r} was trained for {what} space {mine}, "
                                  f"the env has {theirs}")
