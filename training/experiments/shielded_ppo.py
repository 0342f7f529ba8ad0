"""PPO fine-tuning of a behaviour-cloned policy *under* the lookahead shield ("shielded RL").

``python -m training.experiments.shielded_ppo training/zoo/bc-ensemble128-ddp-effort-mix --member 0 --seed 0
--out runs/sppo``

The agent's action is a proposal that :class:`baselines.shielded_env.ShieldedEnv` filters through a
:class:`~baselines.shield.LookaheadShield` before the env executes it, so the policy learns in the loop
it is deployed in (``LookaheadShield(policy)``). It starts from one SB3 member (``--member``) of the
policy folder ``base``, keeps its frozen observation normaliser, and trains through a ``DummyVecEnv`` of
``--n-envs`` shielded single envs (``task="random"`` from the first ``--task-pool`` training seeds).
Every ``--eval-freq`` steps (and at the end) the shielded policy is evaluated on the first
``--eval-tasks`` validation tasks (seeds 9000-...); the best is kept in ``out/best``. The output folder
is a policy folder (``policy.zip``, ``obs_norm.npz``, ``meta.json`` with the command and seed) that
``python -m training.ship`` takes.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

from baselines.errors import require
from baselines.normalization import ObsNormalizer
from baselines.policies import SavedPolicy, prepare_output_dir, save_policy
from baselines.shield import LookaheadShield
from baselines.shielded_env import ShieldedEnv
from pkm_env.envs import register_envs
from training.evaluate import evaluate_policy, suite_tasks

__all__ = ["main", "shielded_validation"]


def shielded_validation(model, normalizer, meta: dict, path, n_tasks: int | None = None) -> dict:
    """Validation summary (``random`` group) of ``LookaheadShield(model)``, deterministic actions."""
    policy = LookaheadShield(SavedPolicy(model, normalizer, meta, Path(path)))
    res = evaluate_policy(policy, suite_tasks("validation", n_tasks))
    out = res["summary"]["random"]
    out["shield_rate"] = policy.replaced / max(policy.steps, 1)
    out["wall_time_s"] = res["wall_time_s"]
    return out


def _make_env(rank: int, seed: int, task_pool: int, replace_penalty: float):
    def thunk():
        register_envs()
        env = gym.make("pkm_env/Redundant3PRRR-v0", task="random", task_pool=task_pool, episode_scores=None)
        env = ShieldedEnv(env, replace_penalty=replace_penalty)
        env.reset(seed=seed + 1000 * rank)
        return env
    return thunk


def main(argv: list[str] | None = None) -> int:
    """Command line of the module."""
    p = argparse.ArgumentParser(prog="python -m training.experiments.shielded_ppo",
                                description=__doc__.splitlines()[0])
    p.add_argument("base", help="policy folder to start from (an SB3 PPO policy or ensemble)")
    p.add_argument("--member", type=int, default=0, help="ensemble member to fine-tune (0: policy.zip)")
    p.add_argument("--out", required=True)
    p.add_argument("--force", action="store_true")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--timesteps", type=int, default=200_000)
    p.add_argument("--n-envs", type=int, default=8)
    p.add_argument("--n-steps", type=int, default=256)
    p.add_argument("--batch-size", type=int, default=512)
    p.add_argument("--n-epochs", type=int, default=5)
    p.add_argument("--learning-rate", type=float, default=1e-5)
    p.add_argument("--clip-range", type=float, default=0.1)
    p.add_argument("--log-std", type=float, default=-3.5, help="initial (and trained) log std of the actions")
    p.add_argument("--ent-coef", type=float, default=0.0)
    p.add_argument("--vf-coef", type=float, default=0.5)
    p.add_argument("--gamma", type=float, default=0.99)
    p.add_argument("--replace-penalty", type=float, default=0.0, help="reward penalty per shield replacement")
    p.add_argument("--task-pool", type=int, default=400)
    p.add_argument("--eval-freq", type=int, default=50_000)
    p.add_argument("--eval-tasks", type=int, default=100)
    p.add_argument("--max-minutes", type=float, default=10.0, help="stop training after this wall time")
    args = p.parse_args(argv)
    torch = require("torch", "train")
    require("stable_baselines3", "train")
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor, VecNormalize

    torch.set_num_threads(1)
    torch.manual_seed(args.seed)
    np.random.seed(args.seed)
    command = "python -m training.experiments.shielded_ppo " + " ".join(argv if argv is not None else sys.argv[1:])
    base = Path(args.base)
    zip_name = "policy.zip" if args.member == 0 else f"policy_{args.member}.zip"
    normalizer = ObsNormalizer.load(base / "obs_norm.npz")
    base_meta = json.loads((base / "meta.json").read_text())
    out = prepare_output_dir(args.out, force=args.force)
    t0 = time.perf_counter()
    venv = VecMonitor(DummyVecEnv([_make_env(i, args.seed, args.task_pool, args.replace_penalty)
                                   for i in range(args.n_envs)]))
    venv = VecNormalize(venv, norm_obs=True, norm_reward=False, clip_obs=10.0, gamma=args.gamma)
    normalizer.to_vecnormalize(venv)
    venv.training = False                                   # the BC statistics stay frozen
    model = PPO.load(base / zip_name, env=venv, device="cpu", n_steps=args.n_steps, batch_size=args.batch_size,
                     n_epochs=args.n_epochs, learning_rate=args.learning_rate, clip_range=args.clip_range,
                     ent_coef=args.ent_coef, vf_coef=args.vf_coef, gamma=args.gamma, seed=args.seed,
                     tensorboard_log=None, verbose=0)
    model.set_random_seed(args.seed)
    with torch.no_grad():
        model.policy.log_std.fill_(args.log_std)
    hp = {k: v for k, v in vars(args).items() if k not in ("out", "force", "base")}
    meta = {"name": out.name, "algo": "bc+shielded-ppo", "env_id": base_meta.get("env_id"),
            "env_kwargs": base_meta.get("env_kwargs", {"task": "random"}), "seed": args.seed, "command": command,
            "base_policy": str(base), "base_member": args.member, "base_command": base_meta.get("command", ""),
            "hyperparameters": hp}
    history, best = [], [-np.inf]
    t = time.perf_counter()
    start = shielded_validation(model, normalizer, meta, out, args.eval_tasks)
    eval_time = [time.perf_counter() - t]
    start["step"] = 0
    history.append(start)
    print(json.dumps(start), flush=True)
    deadline = t0 + 60.0 * args.max_minutes

    def evaluate(step):
        t = time.perf_counter()
        res = shielded_validation(model, normalizer, meta, out, args.eval_tasks)
        eval_time[0] += time.perf_counter() - t
        res["step"] = int(step)
        buf = list(model.ep_info_buffer or [])
        res["train_episode_return"] = float(np.mean([e["r"] for e in buf])) if buf else None
        history.append(res)
        print(json.dumps(res), flush=True)
        key = res["success_rate"] + 0.5 * res["mean_min_rigidity"]
        if key > best[0]:
            best[0] = key
            save_policy(model, normalizer, prepare_output_dir(out / "best", force=True),
                        meta=meta | {"validation_shielded": res})
        (out / "validation.json").write_text(json.dumps(history, indent=2) + "\n")

    class Periodic(BaseCallback):
        def __init__(self):
            super().__init__()
            self.last = 0

        def _on_step(self) -> bool:
            if args.eval_freq and self.num_timesteps - self.last >= args.eval_freq:
                self.last = self.num_timesteps
                evaluate(self.num_timesteps)
            return time.perf_counter() < deadline

        def _on_rollout_end(self) -> None:
            infos = self.locals.get("infos") or []
            self.logger.record("shield/replaced", float(np.mean([i.get("shield_replaced", 0) for i in infos])))

    model.learn(total_timesteps=args.timesteps, callback=Periodic(), progress_bar=False, reset_num_timesteps=True)
    train_time = time.perf_counter() - t0
    if not history or history[-1]["step"] != model.num_timesteps:
        evaluate(model.num_timesteps)
    meta.update(training_time_s=train_time, evaluation_time_s=eval_time[0], n_timesteps=int(model.num_timesteps),
                validation_shielded=history[-1], validation_shielded_start=start)
    save_policy(model, normalizer, out, meta=meta)
    venv.close()
    print(json.dumps({"training_time_s": train_time, "evaluation_time_s": eval_time[0],
                      "n_timesteps": int(model.num_timesteps)}), flush=True)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
