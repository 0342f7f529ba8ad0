r"""RL training through rl-zoo3's experiment manager (extra ``zoo``): what ``pkm train --algo ppo|sac`` runs.

The PPO/SAC configs of ``training/configs/`` are rl-zoo3 hyperparameter files (a section keyed by the env
id, ``env_kwargs`` a mapping, ``normalize`` and ``policy_kwargs`` strings, ``lin_`` schedules) and run
unchanged under rl-zoo3 itself::

    python -m rl_zoo3.train --algo ppo --env pkm_env/Redundant3PRRR-v0 --gym-packages pkm_env \\
        -conf training/configs/ppo.yaml

There the periodic evaluation on the validation tasks is the config's ``callback`` entry,
:class:`ValidationCallback`, and the envs are rl-zoo3's ``DummyVecEnv`` (or ``SubprocVecEnv`` with
``--vec-env subproc``) of single envs: rl-zoo3's command line has no option for another vector env class.
:func:`train_rl` (``pkm train``) runs the same :class:`rl_zoo3.exp_manager.ExperimentManager` with the
native vector env (:func:`pkm_env.envs.sb3.make_sb3_vec_env`) in its place, then writes the policy folder
of :mod:`baselines.policies`. Tuning is rl-zoo3's ``-optimize`` with an Optuna journal file
(``--storage sweep.log``; see ``docs/scale-out.md``); ``python -m training.rl_zoo optimize ARGS`` runs the same
with the trials ranked by the validation tasks' success (:func:`validation_score`), not by the mean reward.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from baselines.errors import require
from baselines.normalization import ObsNormalizer
from baselines.policies import prepare_output_dir, save_policy
from pkm_env.envs.sb3 import make_sb3_vec_env

from .config import ENV_ID, eval_dict, load_config
from .validation import Evaluator

__all__ = ["ValidationCallback", "train_rl", "PERIODIC_KEYS", "validation_score", "optimize_main"]

#: keys of the older pkm configs that are now :class:`ValidationCallback` arguments (rl-zoo3 rejects them)
PERIODIC_KEYS = ("eval_freq", "eval_episodes", "checkpoint_freq")
CALLBACK = "training.rl_zoo.ValidationCallback"


def _base_callback():
    return require("stable_baselines3.common.callbacks", "train").BaseCallback


class ValidationCallback(_base_callback()):
    """Every ``eval_freq`` env steps: the validation tasks (seeds 9000-...), ``validation.json``, ``best/``.

    Also a policy folder every ``checkpoint_freq`` steps under ``checkpoints/``. ``out``: the folder
    (default ``./validation``; ``pkm train`` sets its output folder); ``env_kwargs``: the envs' (default:
    those of the training env's spec); ``meta``: what the saved folders' ``meta.json`` holds.
    """

    def __init__(self, eval_freq: int = 0, eval_episodes: int = 10, checkpoint_freq: int = 0, out=None,
                 env_kwargs: dict | None = None, meta: dict | None = None, verbose: int = 0):
        super().__init__(verbose)
        self.eval_freq, self.eval_episodes, self.checkpoint_freq = int(eval_freq), int(eval_episodes), \
            int(checkpoint_freq)
        self.out, self.env_kwargs, self.meta = out, env_kwargs, meta
        self.evaluator = None
        self.last_eval = self.last_ckpt = 0

    def _init_callback(self) -> None:
        out = Path(self.out or "validation")
        out.mkdir(parents=True, exist_ok=True)
        env_kwargs = self.env_kwargs
        if env_kwargs is None:
            try:
                env_kwargs = dict(self.training_env.get_attr("spec", [0])[0].kwargs)
            except Exception:  # noqa: BLE001 - a vector env without per-env specs
                env_kwargs = {}
        meta = self.meta or {"name": out.name, "algo": type(self.model).__name__.lower(), "env_id": ENV_ID,
                             "env_kwargs": env_kwargs}
        self.evaluator = Evaluator(out, env_kwargs, self.eval_episodes, meta)

    def normalizer(self) -> ObsNormalizer:
        """The observation statistics of the training env (identity without ``VecNormalize``)."""
        venv = self.model.get_vec_normalize_env()
        if venv is None:
            return ObsNormalizer.identity(self.model.observation_space.shape[0])
        return ObsNormalizer.from_vecnormalize(venv)

    def _on_step(self) -> bool:
        n = self.num_timesteps
        if self.eval_freq and self.eval_episodes and n - self.last_eval >= self.eval_freq:
            self.last_eval = n
            self.evaluator(self.model, self.normalizer(), n, self.logger)
        if self.checkpoint_freq and n - self.last_ckpt >= self.checkpoint_freq:
            self.last_ckpt = n
            ck = self.evaluator.out / "checkpoints" / f"step_{n:09d}"
            ck.mkdir(parents=True, exist_ok=True)
            save_policy(self.model, self.normalizer(), ck, meta=self.evaluator.meta)
        return True


def validation_score(summary: dict) -> float:
    """The number a sweep ranks trials by: validation success + 0.5 x mean min rigidity (``best/``'s key)."""
    return float(summary["success_rate"]) + 0.5 * float(summary["mean_min_rigidity"])


def _trial_callback_class():
    """:class:`rl_zoo3.callbacks.TrialEvalCallback` reporting :func:`validation_score` instead of the reward."""
    require("rl_zoo3", "zoo")
    from rl_zoo3.callbacks import TrialEvalCallback

    class ValidationTrialCallback(TrialEvalCallback):
        """Every ``eval_freq`` calls: the validation tasks (seeds 9000-...), reported to the Optuna trial.

        ``last_mean_reward`` (what rl-zoo3's objective returns) is :func:`validation_score` of the
        ``n_eval_episodes`` first validation tasks in the training env's settings; the trial is pruned as
        rl-zoo3 prunes it.
        """

        def _on_step(self) -> bool:
            if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
                if getattr(self, "_validation", None) is None:
                    try:
                        env_kwargs = dict(self.eval_env.get_attr("spec", [0])[0].kwargs)
                    except Exception:  # noqa: BLE001 - a vector env without per-env specs
                        env_kwargs = {}
                    meta = {"name": "trial", "algo": type(self.model).__name__.lower(), "env_id": ENV_ID,
                            "env_kwargs": env_kwargs}
                    self._validation = Evaluator(Path(self.log_path or "validation-trial"), env_kwargs,
                                                 self.n_eval_episodes, meta)
                venv = self.model.get_vec_normalize_env()
                norm = (ObsNormalizer.identity(self.model.observation_space.shape[0]) if venv is None
                        else ObsNormalizer.from_vecnormalize(venv))
                self.last_mean_reward = validation_score(self._validation(self.model, norm, self.num_timesteps))
                self.eval_idx += 1
                self.trial.report(self.last_mean_reward, self.eval_idx)
                if self.trial.should_prune():
                    self.is_pruned = True
                    return False
            return True

    return ValidationTrialCallback


def optimize_main(argv=None) -> int:
    """``python -m training.rl_zoo optimize ARGS``: rl-zoo3's ``train``, trials ranked by the validation.

    The trials are scored by :func:`validation_score` (:func:`_trial_callback_class`) instead of the mean
    episode reward.
    """
    require("rl_zoo3", "zoo")
    import sys

    import rl_zoo3.exp_manager as exp_manager
    from rl_zoo3 import train as zoo_train

    exp_manager.TrialEvalCallback = _trial_callback_class()
    sys.argv = ["rl_zoo3.train", *(argv if argv is not None else sys.argv[2:])]
    zoo_train.train()
    return 0


def _experiment_manager_class():
    require("rl_zoo3", "zoo")
    from rl_zoo3.exp_manager import ExperimentManager
    from stable_baselines3.common.vec_env import VecMonitor

    class PkmExperimentManager(ExperimentManager):
        """rl-zoo3's manager with the native vector env and the older pkm config keys accepted."""

        def read_hyperparameters(self):
            hyperparams, saved = super().read_hyperparameters()
            periodic = {k: hyperparams.pop(k) for k in PERIODIC_KEYS if k in hyperparams}
            if isinstance(hyperparams.get("env_kwargs"), str):      # "dict(task='random')" of older configs
                hyperparams["env_kwargs"] = eval_dict(hyperparams["env_kwargs"], "env_kwargs")
            callbacks = hyperparams.get("callback") or []
            callbacks = [callbacks] if not isinstance(callbacks, list) else list(callbacks)
            ours = [c for c in callbacks if (next(iter(c)) if isinstance(c, dict) else c) == CALLBACK]
            rest = [c for c in callbacks if c not in ours]
            kwargs = dict(next(iter(ours[0].values())) or {}) if ours and isinstance(ours[0], dict) else {}
            kwargs.update({k: int(float(v)) for k, v in periodic.items()})
            kwargs.update(self.pkm_callback_kwargs)
            hyperparams["callback"] = rest + [{CALLBACK: kwargs}]
            return hyperparams, saved

        def create_envs(self, n_envs: int, eval_env: bool = False, no_log: bool = False):
            venv = make_sb3_vec_env(n_envs, **self.env_kwargs)
            venv.seed(self.seed)
            return self._maybe_normalize(VecMonitor(venv), eval_env)

    return PkmExperimentManager


def train_rl(algo: str, config, *, seed: int, out, force: bool = False, n_timesteps: int | None = None,
             progress: bool = True, command: str = "", threads: int = 1) -> Path:
    """``pkm train --algo ppo|sac``: rl-zoo3's experiment manager, then the policy folder ``out``.

    ``out`` gets ``policy.zip``, ``obs_norm.npz``, ``meta.json`` (as :func:`training.train.train`),
    ``validation.json``, ``best/`` and ``checkpoints/`` (from :class:`ValidationCallback`), ``tb/``
    (TensorBoard) and ``rl_zoo/`` (rl-zoo3's own run folder: ``config.yml``, ``args.yml``, the model and
    ``vecnormalize.pkl``).
    """
    th = require("torch", "train")
    from stable_baselines3.common.utils import set_random_seed

    hp = load_config(config)                     # validates the file and gives the meta's record
    out = prepare_output_dir(out, force=force)
    th.set_num_threads(threads)
    set_random_seed(seed)
    env_kwargs = dict(hp.get("env_kwargs") or {})
    meta = {"name": out.name, "algo": algo, "env_id": ENV_ID, "env_kwargs": env_kwargs, "seed": seed,
            "command": command, "config": str(config), "trainer": "rl_zoo3.exp_manager.ExperimentManager",
            "hyperparameters": {k: (v if isinstance(v, (int, float, str, bool, list, dict, type(None))) else repr(v))
                                for k, v in hp.items()}}
    args = argparse.Namespace(algo=algo, env=ENV_ID, conf_file=str(config), seed=seed, n_timesteps=n_timesteps or 0,
                              log_folder=str(out / "rl_zoo"), command=command)
    manager_cls = _experiment_manager_class()
    manager_cls.pkm_callback_kwargs = {"out": str(out), "env_kwargs": {k: v for k, v in env_kwargs.items()
                                                                       if k != "task"}, "meta": meta}
    t_start = time.perf_counter()
    manager = manager_cls(args, algo, ENV_ID, str(out / "rl_zoo"), tensorboard_log=str(out / "tb"),
                          n_timesteps=n_timesteps or 0, eval_freq=-1, hyperparams={}, seed=seed, verbose=0,
                          log_interval=-1, config=str(config), show_progress=progress, device="cpu")
    model, _ = manager.setup_experiment()
    callback = next(c for c in manager.callbacks if isinstance(c, ValidationCallback))
    manager.learn(model)
    manager.save_trained_model(model)
    normalizer = callback.normalizer()
    meta["training_time_s"] = time.perf_counter() - t_start
    meta["n_timesteps"] = int(model.num_timesteps)
    if callback.eval_episodes:
        callback.evaluator(model, normalizer, model.num_timesteps, None)
    meta["validation"] = callback.evaluator.history[-1] if callback.evaluator.history else None
    save_policy(model, normalizer, out, meta=meta)
    (out / "rl_zoo_run.json").write_text(json.dumps({"save_path": manager.save_path}, indent=1) + "\n")
    return out


if __name__ == "__main__":  # pragma: no cover - the command line
    import sys

    if sys.argv[1:2] != ["optimize"]:
        raise SystemExit("usage: python -m training.rl_zoo optimize <rl_zoo3.train arguments, with -optimize>")
    raise SystemExit(optimize_main())
