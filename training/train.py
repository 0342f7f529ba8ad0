"""Train a policy: behaviour cloning (``bc``, optionally PPO-fine-tuned), PPO, SAC or a distilled one, into one folder.

PPO and SAC from scratch go through rl-zoo3's experiment manager (:mod:`training.rl_zoo`); behaviour
cloning (and its PPO fine-tuning, which starts from the cloned weights) is this module's own, as is
``distil``: one network fitted by DAgger to a saved teacher policy's actions (e.g. an ensemble's mean,
:mod:`baselines.distillation`), from the config's ``init_policy`` or from scratch.

``pkm train --algo {bc,ppo,sac,tqc,distil} --config FILE --seed S --out DIR [--force]`` calls :func:`train`. The
folder gets the policy files of :mod:`baselines.policies` (``policy.zip``, ``obs_norm.npz``,
``meta.json``), ``validation.json`` (the last periodic evaluation on validation seeds 9000-9099),
``tb/`` (TensorBoard logs), ``checkpoints/`` and ``best/`` (the best policy on the validation tasks).
The held-out evaluation (``eval.json``) is a separate step, :mod:`training.evaluate`.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

import pkm_env  # noqa: F401 - registers the env ids
from baselines.behaviour_cloning import behaviour_cloning, discounted_returns
from baselines.dagger import dagger
from baselines.demonstrations import Transitions, dataset_metadata, find_dataset, load_transitions
from baselines.distillation import distil
from baselines.errors import require
from baselines.normalization import ObsNormalizer
from baselines.policies import SB3_CLASSES, prepare_output_dir, save_policy
from pkm_env.envs.action_modes import check_force_margin
from pkm_env.envs.realism import REALISM_KWARGS
from pkm_env.errors import InvalidInputError
from pkm_env.task_bank import training_index, training_seeds
from pkm_env.tasks import NEVER_TRAINED_SEEDS

from .config import ENV_ID, OUR_KEYS, load_config
from .init_policy import load_init_policy, load_teacher
from .validation import Evaluator

__all__ = ["ALGOS", "train", "make_vec_env", "check_dataset_action_mode"]

ALGOS = ("bc", "ppo", "sac", "tqc", "distil")


def make_vec_env(n_envs: int, env_kwargs: dict, seed: int):
    """An SB3 ``VecEnv`` of ``n_envs`` envs: the native vector env's adapter if available, else DummyVecEnv.

    The options of a real controller's env (``model_error``, ``observation_noise``, ``action_delay``;
    :mod:`pkm_env.envs.realism`) exist in the single env only: with any of them, single envs in a DummyVecEnv.
    """
    try:                                          # the SB3 adapter module needs the extra itself
        make_sb3_vec_env = require("pkm_env.envs.sb3", "train").make_sb3_vec_env
    except ImportError:
        make_sb3_vec_env = None
    if any(k in env_kwargs for k in REALISM_KWARGS):
        make_sb3_vec_env = None
    from stable_baselines3.common.vec_env import VecMonitor

    if make_sb3_vec_env is not None:
        venv = make_sb3_vec_env(n_envs, **env_kwargs)
        venv.seed(seed)
    else:                   # single envs, each in a Monitor (which reports the episodes as VecMonitor does)
        from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env

        return sb3_make_vec_env(ENV_ID, n_envs=n_envs, seed=seed, env_kwargs=env_kwargs)
    return VecMonitor(venv)


def _sb3_kwargs(cls, hp: dict) -> dict:
    import inspect

    allowed = set(inspect.signature(cls.__init__).parameters) - {"self", "policy", "env"}
    unknown = sorted(k for k in hp if k not in allowed and k not in OUR_KEYS)
    if unknown:
        raise InvalidInputError(f"config keys {', '.join(unknown)} are neither ours ({', '.join(OUR_KEYS)}) nor "
                                f"arguments of {cls.__name__}")
    return {k: v for k, v in hp.items() if k in allowed}


def _callback(evaluator: Evaluator, venv_norm, eval_freq: int, checkpoint_freq: int, out: Path, n_envs: int):
    from stable_baselines3.common.callbacks import BaseCallback

    class PeriodicCallback(BaseCallback):
        def __init__(self):
            super().__init__()
            self.last_eval, self.last_ckpt = 0, 0

        def _on_step(self) -> bool:
            n = self.num_timesteps
            if eval_freq and n - self.last_eval >= eval_freq:
                self.last_eval = n
                evaluator(self.model, ObsNormalizer.from_vecnormalize(venv_norm), n, self.logger)
            if checkpoint_freq and n - self.last_ckpt >= checkpoint_freq:
                self.last_ckpt = n
                ck = out / "checkpoints" / f"step_{n:09d}"
                ck.mkdir(parents=True, exist_ok=True)
                save_policy(self.model, ObsNormalizer.from_vecnormalize(venv_norm), ck, meta=evaluator.meta)
            return True

    return PeriodicCallback()


def _dataset_list(dataset) -> list:
    """``dataset`` as a list of paths (a list, or one string with comma-separated paths)."""
    if isinstance(dataset, (list, tuple)):
        return [str(d) for d in dataset]
    return [d.strip() for d in str(dataset).split(",") if d.strip()]


def _concat(parts):
    """One :class:`Transitions` of several datasets: episode ids renumbered, tasks kept (for DAgger)."""
    offset, ids = 0, []
    for p in parts:
        ids.append(p.episode_ids + offset)
        offset += p.n_episodes
    cat = {f: np.concatenate([getattr(p, f) for p in parts]) for f in
           ("observations", "actions", "labels", "rewards", "episode_starts", "terminations")}
    tasks = None if any(p.tasks is None for p in parts) else sum((list(p.tasks) for p in parts), [])
    return Transitions(**cat, episode_ids=np.concatenate(ids), scores=sum((p.scores for p in parts), []),
                       n_episodes=offset, tasks=tasks)


def check_dataset_action_mode(dataset, env_kwargs: dict) -> str:
    """The action mode of every dataset in ``dataset``; :class:`InvalidInputError` unless it is the config's.

    Labels are actions of one mode (a velocity command or an acceleration inside the admissible
    interval): a clone trained on one and run in the other would be silently wrong. So are acceleration
    labels of another ``force_margin`` (another interval).
    """
    wanted = env_kwargs.get("action_mode", "velocity")
    margin = check_force_margin(env_kwargs.get("force_margin"), wanted)
    for d in _dataset_list(dataset):
        md = dataset_metadata(d)
        mode = md["action_mode"]
        if mode != wanted:
            raise InvalidInputError(f"dataset {d!r} was recorded with action_mode={mode!r}, the config's env_kwargs "
                                    f"ask for {wanted!r}: record it with pkm demos --action-mode {wanted}")
        theirs = check_force_margin(md["env_kwargs"].get("force_margin"), mode)
        if theirs != margin:
            raise InvalidInputError(f"dataset {d!r} was recorded with force_margin={theirs}, the config's env_kwargs "
                                    f"ask for {margin}: record it with pkm demos --force-margin {margin}")
    return wanted


def _bc_stage(model, hp: dict, dataset, seed: int, out: Path, logger, progress: bool, normalizer=None):
    """Behaviour cloning on ``dataset``; ``normalizer``: the observation statistics of an ``init_policy`` (kept)."""
    parts = [load_transitions(d, observation_space=model.observation_space, action_space=model.action_space)
             for d in _dataset_list(dataset)]
    tr = parts[0] if len(parts) == 1 else _concat(parts)
    mode = hp.get("bc_normalize", "identity")
    if normalizer is not None:               # fine-tuning a saved policy: its own statistics
        pass
    elif mode == "fit":
        normalizer = ObsNormalizer.fit(tr.observations)
    elif mode == "identity":                 # the env's observations are already scaled to O(1)
        normalizer = ObsNormalizer.identity(tr.observations.shape[1])
    else:
        raise InvalidInputError(f"bc_normalize must be 'identity' or 'fit', got {mode!r}")
    ignore = list(hp.get("bc_ignore_obs") or [])
    if ignore:                               # observation indices the policy must not use: zero weight
        var = normalizer.var.copy()
        var[ignore] = 1e12
        normalizer = ObsNormalizer(normalizer.mean, var, normalizer.clip, normalizer.epsilon)
    returns = discounted_returns(tr.rewards, tr.episode_starts, hp.get("gamma", 0.99))
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=hp.get("bc_epochs", 30), desc="behaviour cloning", unit="epoch")

    def report(epoch, train_loss, val_loss):
        logger.record("bc/train_loss", train_loss)
        logger.record("bc/validation_loss", val_loss)
        logger.dump(epoch)
        if bar is not None:
            bar.set_postfix(train=f"{train_loss:.2e}", val=f"{val_loss:.2e}")
            bar.update(1)

    res = behaviour_cloning(model, tr.observations, tr.labels, normalizer=normalizer, returns=returns,
                            epochs=hp.get("bc_epochs", 30), batch_size=hp.get("bc_batch_size", 256),
                            learning_rate=float(hp.get("bc_learning_rate", 1e-3)),
                            weight_decay=float(hp.get("bc_weight_decay", 0.0)),
                            validation_fraction=float(hp.get("bc_validation_fraction", 0.1)),
                            value_coef=float(hp.get("bc_value_coef", 0.5)), seed=seed, progress=report)
    if bar is not None:
        bar.close()
    (out / "bc_curve.json").write_text(json.dumps(res.as_dict(), indent=2) + "\n")
    return normalizer, res, tr


def _bc_members(cls, hp: dict, venv, kwargs: dict, tr, normalizer, seed: int, progress: bool) -> list:
    """Further behaviour-cloned models of an ensemble (``bc_ensemble`` > 1), seeds ``seed + 1, ...``."""
    k = int(hp.get("bc_ensemble", 1) or 1)
    if k > 1 and int(hp.get("n_timesteps", 0) or 0) > 0:
        raise InvalidInputError("bc_ensemble > 1 cannot be fine-tuned with PPO: set n_timesteps: 0")
    members = []
    for i in range(1, k):
        m = cls(hp.get("policy", "MlpPolicy"), venv, seed=seed + i, device="cpu", verbose=0, **kwargs)
        behaviour_cloning(m, tr.observations, tr.labels, normalizer=normalizer, epochs=hp.get("bc_epochs", 30),
                          batch_size=hp.get("bc_batch_size", 256),
                          learning_rate=float(hp.get("bc_learning_rate", 1e-3)),
                          weight_decay=float(hp.get("bc_weight_decay", 0.0)),
                          validation_fraction=float(hp.get("bc_validation_fraction", 0.1)), seed=seed + i)
        members.append(m)
        if progress:
            print(f"ensemble member {i + 1}/{k} cloned", flush=True)
    return members


def _round_stage(env_kwargs: dict, key: str, desc: str, n: int, logger, progress: bool):
    """What a stage of rollout rounds (DAgger, distillation) needs: ``(env, report, close)``.

    ``env``: one env of the config's settings without its task, scores off (the rollouts' speed);
    ``report(round, completed_share, n_transitions)`` logs under ``key/`` and steps a progress bar of ``n``
    rounds; ``close()`` closes both.
    """
    import gymnasium as gym

    env = gym.make(ENV_ID, **({k: v for k, v in env_kwargs.items() if k != "task"} | {"episode_scores": None}))
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n, desc=desc, unit="round")

    def report(it, completed, n_transitions):
        logger.record(f"{key}/completed", completed)
        logger.record(f"{key}/transitions", n_transitions)
        logger.dump(1000 + it)
        if bar is not None:
            bar.set_postfix(completed=f"{completed:.2f}", transitions=n_transitions)
            bar.update(1)

    def close():
        if bar is not None:
            bar.close()
        env.close()

    return env, report, close


def _dagger_stage(model, normalizer, tr, hp: dict, seed: int, out: Path, env_kwargs: dict, logger,
                  progress: bool, evaluator=None) -> dict:
    n = int(hp["dagger_iterations"])
    env, report, close = _round_stage(env_kwargs, "dagger", "DAgger", n, logger, progress)

    def validate(it):                        # each round on the validation tasks: best/ keeps the best round
        if evaluator is not None and hp.get("eval_episodes", 10) and hp.get("dagger_validate", True):
            evaluator(model, normalizer, it + 1, logger)

    res = dagger(model, normalizer, tr, env, iterations=n, tau=float(hp.get("dagger_tracking_time_s", 0.1)),
                 epochs=int(hp.get("dagger_epochs", 8)), beta=float(hp.get("dagger_beta", 0.0)),
                 batch_size=int(hp.get("bc_batch_size", 256)), learning_rate=float(hp.get("bc_learning_rate", 1e-3)),
                 weight_decay=float(hp.get("bc_weight_decay", 0.0)),
                 noise_std=float(hp.get("dagger_noise_std", 0.0)), seed=seed, progress=report, on_iteration=validate,
                 expert=str(hp.get("dagger_expert", "tracking")), replan_every=int(hp.get("dagger_replan_every", 25)),
                 workers=int(hp.get("dagger_workers", 1)), planner_options=hp.get("dagger_planner_options"),
                 replan_progress=progress)
    close()
    (out / "dagger_curve.json").write_text(json.dumps(res.as_dict(), indent=2) + "\n")
    return res.as_dict()


def _distil_failure_effort(hp: dict) -> bool:
    """The config's ``distil_failure_effort`` (default false): re-plan the episodes over an effort limit too."""
    value = hp.get("distil_failure_effort", False)
    if not isinstance(value, bool):
        raise InvalidInputError(f"distil_failure_effort must be true or false, got {value!r}")
    return value


def _distil_rigidity(hp: dict) -> tuple[float, int]:
    """The config's ``distil_rigidity_fraction`` (default 0: off) and ``distil_rigidity_weight`` (default 1).

    Re-plan the episodes less rigid than that fraction of the task's path-wise bound
    (:func:`baselines.distillation.distil`'s ``rigidity_fraction``, ``rigidity_weight``).
    """
    fraction, weight = hp.get("distil_rigidity_fraction", 0.0), hp.get("distil_rigidity_weight", 1)
    if isinstance(fraction, bool) or not isinstance(fraction, (int, float)) or not 0.0 <= fraction <= 1.0:
        raise InvalidInputError(f"distil_rigidity_fraction must be a number in [0, 1], got {fraction!r}")
    if isinstance(weight, bool) or not isinstance(weight, int) or weight < 1:
        raise InvalidInputError(f"distil_rigidity_weight must be an integer >= 1, got {weight!r}")
    if fraction > 0 and int(hp.get("distil_failure_replans", 0)) < 1:
        raise InvalidInputError("distil_rigidity_fraction > 0 needs distil_failure_replans >= 1 (the re-plans' "
                                "settings)")
    return float(fraction), int(weight)


def _distil_seeds(hp: dict) -> np.ndarray:
    """The ``distil_tasks`` training seeds from ``distil_first_seed`` on (validation and held-out seeds skipped).

    A range reaching a range of :data:`pkm_env.tasks.NEVER_TRAINED_SEEDS` (the test seeds, the extra validation
    seeds: the bank's index skips only the others) is refused.
    """
    n_tasks, first = int(hp.get("distil_tasks", 1000)), int(hp.get("distil_first_seed", 1))
    if n_tasks < 1 or training_index(first) < 0:
        raise InvalidInputError(f"distil_tasks must be >= 1 and distil_first_seed a training seed (>= 0, outside "
                                f"the validation and held-out ranges), got {n_tasks} and {first}")
    seeds = training_seeds(np.arange(n_tasks) + training_index(first))
    for name, r in NEVER_TRAINED_SEEDS:
        if np.any((seeds >= r.start) & (seeds < r.stop)):
            raise InvalidInputError(f"distil_first_seed {first} and distil_tasks {n_tasks} reach seed "
                                    f"{int(seeds[-1])}: the {name} seeds {r.start}-{r.stop - 1} are never trained "
                                    f"on; end below {r.start} or start above {r.stop - 1}")
    return seeds


def _distil_stage(model, normalizer, teacher, hp: dict, seed: int, out: Path, env_kwargs: dict, logger,
                  progress: bool, evaluator=None) -> dict:
    """The distillation rounds of ``algo="distil"`` on the tasks of :func:`_distil_seeds`."""
    seeds = _distil_seeds(hp)
    n = int(hp.get("distil_iterations", 3))
    env, report, close = _round_stage(env_kwargs, "distil", "distillation", n, logger, progress)

    def validate(it):
        if evaluator is not None and hp.get("eval_episodes", 10):
            evaluator(model, normalizer, it + 1, logger)

    rigidity_fraction, rigidity_weight = _distil_rigidity(hp)
    res = distil(model, normalizer, teacher, env, [("random", int(s)) for s in seeds], iterations=n,
                 epochs=int(hp.get("distil_epochs", 3)), beta=float(hp.get("distil_beta", 0.5)),
                 noise_std=float(hp.get("distil_noise_std", 0.0)), batch_size=int(hp.get("bc_batch_size", 1024)),
                 learning_rate=float(hp.get("bc_learning_rate", 3e-4)),
                 weight_decay=float(hp.get("bc_weight_decay", 0.0)), seed=seed, progress=report,
                 on_iteration=validate, failure_replans=int(hp.get("distil_failure_replans", 0)),
                 failure_replan_every=int(hp.get("distil_failure_replan_every", 10)),
                 failure_weight=int(hp.get("distil_failure_weight", 1)),
                 failure_effort=_distil_failure_effort(hp),
                 rigidity_fraction=rigidity_fraction, rigidity_weight=rigidity_weight,
                 tracking_time_s=float(hp.get("dagger_tracking_time_s", 0.1)),
                 planner_options=hp.get("dagger_planner_options"), workers=int(hp.get("dagger_workers", 1)),
                 replan_progress=progress)
    close()
    curve = res.as_dict() | {"tasks": {"first_seed": int(seeds[0]), "last_seed": int(seeds[-1]), "n": len(seeds)}}
    (out / "distil_curve.json").write_text(json.dumps(curve, indent=2) + "\n")
    return curve


def train(algo: str, config, *, seed: int = 0, out, force: bool = False, dataset=None,
          n_timesteps: int | None = None, progress: bool = True, command: str = "", threads: int = 1) -> Path:
    """Train ``algo`` with the hyperparameters of ``config`` and save the policy folder ``out``.

    Parameters
    ----------
    algo : {"bc", "ppo", "sac", "tqc", "distil"}
        ``tqc`` (sb3-contrib) as ``ppo``/``sac``, through rl-zoo3; ``distil`` fits a PPO network to the
        config's ``distil_teacher`` by DAgger (:func:`_distil_stage`), then PPO if ``n_timesteps`` > 0.
    config : path of an rl-zoo3-style YAML (see :mod:`training.config`)
    seed : int
        Seeds torch, the envs' task draws and the BC split.
    out : path
        Output folder; an existing non-empty one is an error unless ``force``.
    dataset : path, optional
        ``bc`` only: the demonstrations (default: the config's ``dataset``).
    n_timesteps : int, optional
        Overrides the config's ``n_timesteps`` (RL steps; for ``bc``, the PPO fine-tuning steps).
    progress : bool
        Progress bars.
    command : str
        The command line, stored in ``meta.json``.
    threads : int
        torch threads.

    Returns
    -------
    Path
        ``out``.

    """
    if algo not in ALGOS:
        raise InvalidInputError(f"unknown algo {algo!r}; valid: {', '.join(ALGOS)}")
    init_policy = load_config(config).get("init_policy") if algo in ("ppo", "distil", "bc") else None
    if algo in ("ppo", "sac", "tqc") and not init_policy:         # RL from scratch: rl-zoo3's experiment manager
        rl_zoo = require("training.rl_zoo", "zoo")   # imports stable-baselines3 at its top

        return rl_zoo.train_rl(algo, config, seed=seed, out=out, force=force, n_timesteps=n_timesteps,
                               progress=progress, command=command, threads=threads)
    th = require("torch", "train")
    sb3 = require("stable_baselines3", "train")
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.vec_env import VecNormalize

    hp = load_config(config)
    if n_timesteps is not None:
        hp["n_timesteps"] = int(n_timesteps)
    if algo == "bc":
        dataset = dataset or hp.get("dataset")
        if not dataset:
            raise InvalidInputError("algo 'bc' needs a dataset: --dataset DIR or the config key 'dataset'")
        for d in _dataset_list(dataset):
            find_dataset(d)                      # fail before creating anything
        check_dataset_action_mode(dataset, dict(hp.get("env_kwargs") or {}))
    teacher = None
    if algo == "distil":                         # fail before creating anything
        teacher = load_teacher(hp.get("distil_teacher"), dict(hp.get("env_kwargs") or {}))
        _distil_seeds(hp)
        _distil_failure_effort(hp)
        _distil_rigidity(hp)
    out = prepare_output_dir(out, force=force)
    th.set_num_threads(threads)
    th.manual_seed(seed)
    np.random.seed(seed)
    t_start = time.perf_counter()
    env_kwargs = dict(hp.get("env_kwargs") or {})
    total = int(hp.get("n_timesteps", 0))
    rl = algo not in ("bc", "distil") or total > 0
    n_envs = int(hp.get("n_envs", 1)) if rl else 1
    cls = getattr(sb3, SB3_CLASSES["ppo" if algo == "distil" else algo])
    kwargs = _sb3_kwargs(cls, {k: v for k, v in hp.items() if not (algo == "bc" and k.startswith("bc_"))})
    venv = make_vec_env(n_envs, env_kwargs, seed)
    norm = hp.get("normalize") or {}
    if algo in ("bc", "distil"):
        norm = {"norm_obs": True, "norm_reward": False}
    venv = VecNormalize(venv, norm_obs=bool(norm.get("norm_obs", True)), norm_reward=bool(norm.get("norm_reward",
                                                                                                  False)),
                        clip_obs=10.0, gamma=hp.get("gamma", 0.99))
    model = cls(hp.get("policy", "MlpPolicy"), venv, seed=seed, device="cpu", verbose=0,
                tensorboard_log=str(out / "tb"), **kwargs)
    init_normalizer = None
    if init_policy:                             # fine-tuning of a saved PPO policy: its weights and statistics
        normalizer = init_normalizer = load_init_policy(model, init_policy, env_kwargs, venv=venv.venv, seed=seed)
        normalizer.to_vecnormalize(venv)
        venv.training = False                   # keep the policy's observation statistics
    elif teacher is not None:                   # a student from scratch sees the teacher's inputs
        teacher.normalizer.to_vecnormalize(venv)
        venv.training = False
    logger = configure(str(out / "tb" / f"{algo}_setup"), ["tensorboard", "csv"])
    meta = {"name": out.name, "algo": algo if algo not in ("bc", "distil") or total == 0 else f"{algo}+ppo",
            "env_id": ENV_ID, **({"init_policy": str(init_policy)} if init_policy else {}),
            **({"teacher": str(hp.get("distil_teacher"))} if teacher is not None else {}),
            "env_kwargs": env_kwargs, "seed": seed, "command": command, "config": str(config),
            "hyperparameters": {k: (v if isinstance(v, (int, float, str, bool, list, dict, type(None))) else repr(v))
                                for k, v in hp.items()}}
    evaluator = Evaluator(out, env_kwargs, int(hp.get("eval_episodes", 10)), meta)
    bc_result = None
    if algo == "bc":
        normalizer, bc_result, tr = _bc_stage(model, hp, dataset, seed, out, logger, progress,
                                              normalizer=init_normalizer)
        members = _bc_members(cls, hp, venv, kwargs, tr, normalizer, seed, progress)
        if members:
            evaluator.members = members
            meta["algo"] = f"bc-ensemble{1 + len(members)}"
        dagger_on = int(hp.get("dagger_iterations", 0) or 0) > 0 and not members
        meta["dataset"] = {"path": str(dataset), "episodes": tr.n_episodes, "transitions": int(len(tr.actions)),
                           "experts": sorted({str(dataset_metadata(d).get("pkm_expert") or
                                                  dataset_metadata(d).get("algorithm_name", "")) for d in
                                              _dataset_list(dataset)})}
        meta["bc"] = {"final_train_loss": bc_result.train_loss[-1], "final_validation_loss":
                      bc_result.validation_loss[-1], "epochs": bc_result.epochs}
        if dagger_on:
            meta["algo"] = "bc+dagger" if total == 0 else "bc+dagger+ppo"     # also in best/ (any round)
            meta["dagger"] = {"iterations": int(hp["dagger_iterations"])}
            if hp.get("eval_episodes", 10):
                evaluator(model, normalizer, 0, logger)     # the clone before DAgger: round 0 of the selection
            meta["dagger"] = _dagger_stage(model, normalizer, tr, hp, seed, out, env_kwargs, logger, progress,
                                           evaluator=evaluator if total == 0 else None)
        normalizer.to_vecnormalize(venv)
        venv.training = False                   # keep the BC statistics during fine-tuning
        if hp.get("eval_episodes", 10) and not (dagger_on and total == 0 and hp.get("dagger_validate", True)):
            evaluator(model, normalizer, 0, logger)
    if init_policy and teacher is None and algo != "bc" and hp.get("eval_episodes", 10):
        evaluator(model, ObsNormalizer.from_vecnormalize(venv), 0, logger)     # the start: round 0 of best/
    if teacher is not None:                     # distillation: its rounds are the curve, or step 0 before PPO
        student_norm = ObsNormalizer.from_vecnormalize(venv)
        per_round = total == 0 and bool(hp.get("eval_episodes", 10))
        if per_round:
            evaluator(model, student_norm, 0, logger)     # the student's start: round 0
        meta["distillation"] = _distil_stage(model, student_norm, teacher, hp, seed, out, env_kwargs, logger, progress,
                                             evaluator=evaluator if per_round else None)
        if not per_round and hp.get("eval_episodes", 10):
            evaluator(model, student_norm, 0, logger)     # the distilled network
    if rl:
        model.set_logger(configure(str(out / "tb" / algo), ["tensorboard", "csv"]))
        cb = _callback(evaluator, venv, int(hp.get("eval_freq", 0) or 0), int(hp.get("checkpoint_freq", 0) or 0),
                       out, n_envs)
        model.learn(total_timesteps=total, callback=cb, progress_bar=progress, reset_num_timesteps=True)
    normalizer = ObsNormalizer.from_vecnormalize(venv)
    meta["training_time_s"] = time.perf_counter() - t_start
    meta["n_timesteps"] = total if rl else 0
    if rl and hp.get("eval_episodes", 10):
        evaluator(model, normalizer, total, None)
    meta["validation"] = evaluator.history[-1] if evaluator.history else None
    save_policy(model, normalizer, out, meta=meta, members=evaluator.members)
    venv.close()
    return out
