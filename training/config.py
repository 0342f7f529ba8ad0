"""rl-zoo3-style hyperparameter files: one YAML per algorithm, keyed by env id (or ``default``).

Supported value forms, as in rl-zoo3: ``!!float 1e5`` numbers, ``lin_3e-4`` (a linear schedule from the
value to 0), and strings holding ``dict(...)`` (``policy_kwargs``, ``normalize``) which are evaluated with
only ``dict`` and ``torch.nn`` in scope. Keys that are not the SB3 class's constructor arguments are
ours: ``n_envs``, ``n_timesteps``, ``policy``, ``normalize``, ``env_kwargs``, ``eval_freq``,
``eval_episodes``, ``checkpoint_freq``, the ``bc_*`` / ``dataset`` keys of behaviour cloning and the
``dagger_*`` keys of its DAgger rounds, and ``init_policy`` (a saved PPO policy folder whose weights and
observation statistics the training starts from: for ``ppo`` fine-tuning instead of rl-zoo3's run from
scratch, for ``distil`` the student, for ``bc`` the network that behaviour cloning and DAgger continue),
and the ``distil_*`` keys of ``algo="distil"``
(:func:`training.train.train`).
"""

from __future__ import annotations

from pathlib import Path

from baselines.errors import require
from pkm_env.errors import InvalidInputError

__all__ = ["ENV_ID", "load_config", "linear_schedule", "eval_dict", "OUR_KEYS"]

ENV_ID = "pkm_env/Redundant3PRRR-v0"
OUR_KEYS = ("n_envs", "n_timesteps", "init_policy", "policy", "normalize", "env_kwargs", "eval_freq", "eval_episodes",
            "checkpoint_freq", "dataset", "bc_epochs", "bc_batch_size", "bc_learning_rate", "bc_weight_decay",
            "bc_validation_fraction", "bc_value_coef", "bc_normalize", "bc_ignore_obs", "dagger_iterations",
            "dagger_epochs", "dagger_tracking_time_s", "dagger_beta", "dagger_noise_std", "dagger_validate",
            "dagger_expert", "dagger_replan_every", "dagger_workers", "dagger_planner_options",
            "bc_ensemble", "distil_teacher", "distil_tasks", "distil_first_seed", "distil_iterations",
            "distil_epochs", "distil_beta", "distil_noise_std", "distil_failure_replans",
            "distil_failure_replan_every", "distil_failure_weight", "distil_failure_effort", "distil_rigidity_fraction",
            "distil_rigidity_weight")


def linear_schedule(initial: float):
    """SB3 schedule going linearly from ``initial`` (progress 1) to 0 (progress 0)."""
    def schedule(progress_remaining: float) -> float:
        return progress_remaining * initial
    return schedule


def eval_dict(text: str, key: str):
    """The value of the config string ``text`` (``dict(...)``, ``nn.ReLU``) of config key ``key``."""
    nn = require("torch.nn", "train")
    try:
        return eval(text, {"__builtins__": {}}, {"dict": dict, "nn": nn, "True": True, "False": False})  # noqa: S307
    except Exception as exc:
        raise InvalidInputError(f"config key {key!r}: cannot evaluate {text!r}: {exc}") from exc


def load_config(path, env_id: str = ENV_ID) -> dict:
    """Hyperparameters for ``env_id`` from the YAML file ``path`` (the ``default`` section under it).

    Returns a dict with ``lin_`` schedules and ``dict(...)`` strings resolved.
    """
    yaml = require("yaml", "train")
    p = Path(path)
    if not p.is_file():
        raise InvalidInputError(f"config file {str(p)!r} does not exist")
    try:
        doc = yaml.safe_load(p.read_text())
    except yaml.YAMLError as exc:
        raise InvalidInputError(f"config file {str(p)!r} is not valid YAML: {exc}") from exc
    if not isinstance(doc, dict) or not (env_id in doc or "default" in doc):
        raise InvalidInputError(f"config file {str(p)!r} has no section {env_id!r} (nor 'default')")
    hp = dict(doc.get("default") or {})
    hp.update(doc.get(env_id) or {})
    for key in ("policy_kwargs", "normalize", "env_kwargs"):
        if isinstance(hp.get(key), str):
            hp[key] = eval_dict(hp[key], key)
    for key in ("learning_rate", "clip_range"):
        v = hp.get(key)
        if isinstance(v, str) and v.startswith("lin_"):
            hp[key] = linear_schedule(float(v[4:]))
    for key in ("n_timesteps", "n_envs", "eval_freq", "eval_episodes", "checkpoint_freq", "bc_epochs",
                "dagger_iterations", "dagger_epochs", "bc_ensemble",
                "bc_batch_size", "buffer_size", "learning_starts", "batch_size", "n_steps"):
        if key in hp and hp[key] is not None:
            hp[key] = int(float(hp[key]))
    return hp
