"""Self-distillation data: a shielded policy's own executed commands, recorded as a Minari dataset.

``python -m training.experiments.shield_demos training/zoo/bc-ensemble128-ddp-effort-mix-shield --episodes 600
--seed 1000 --only-feasible --out runs/data/shield-distill``

Rolls the policy folder (normally a shield folder: :class:`baselines.shield.LookaheadShield` around a
clone) out on ``random`` training tasks ``seed, seed + 1, ...`` (skipping the held-out and validation
seeds, :func:`baselines.recording.training_seeds`) and writes the episodes with
:func:`baselines.demonstrations.write_dataset`: the labels are the commands the shield let through or
chose, so behaviour cloning on them (``pkm train --algo bc --dataset DIR``) distils the shield's choices
into the network. ``--noise-std``: DART-style Gaussian noise on the executed commands, labels clean.
"""

from __future__ import annotations

import argparse
import sys

import gymnasium as gym
import numpy as np
from tqdm import tqdm

from baselines.demonstrations import write_dataset
from baselines.errors import require
from baselines.policies import load_policy, prepare_output_dir
from baselines.recording import training_seeds
from baselines.rollout import run_episode
from pkm_env.envs import register_envs

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    """Command line of the module."""
    p = argparse.ArgumentParser(prog="python -m training.experiments.shield_demos",
                                description=__doc__.splitlines()[0])
    p.add_argument("policy", help="policy folder (a shield folder for self-distillation)")
    p.add_argument("--episodes", type=int, required=True)
    p.add_argument("--seed", type=int, default=1000, help="first task seed (and the noise seed)")
    p.add_argument("--noise-std", type=float, default=0.0)
    p.add_argument("--only-feasible", action="store_true", help="keep only successful episodes")
    p.add_argument("--out", required=True)
    p.add_argument("--force", action="store_true")
    args = p.parse_args(argv)
    torch = require("torch", "train")
    torch.set_num_threads(1)
    register_envs()
    policy = load_policy(args.policy)
    out = prepare_output_dir(args.out, force=args.force)
    env = gym.make("pkm_env/Redundant3PRRR-v0", task="random", episode_scores="fast")
    rng = np.random.default_rng(args.seed)
    kept, dropped = [], 0
    for s in tqdm(training_seeds(args.seed, args.episodes), desc="shield demos", unit="episode"):
        ep = run_episode(env, policy, "random", s, noise_std=args.noise_std, rng=rng)
        ok = not ep.terminations[-1] and bool((ep.final_info.get("episode_scores") or {}).get("feasible"))
        if args.only_feasible and not ok:
            dropped += 1
            continue
        kept.append(ep)
    command = "python -m training.experiments.shield_demos " + " ".join(argv if argv is not None else sys.argv[1:])
    path = write_dataset(out, kept, dataset_name="shield-random", env=env, algorithm_name=f"policy:{args.policy}",
                         description=f"{args.policy} (shielded policy, its executed commands as labels) on random "
                                     f"tasks (first seed {args.seed}, noise std {args.noise_std}; {dropped} of "
                                     f"{args.episodes} tasks dropped as unsuccessful); {command}")
    env.close()
    print(f"{len(kept)} episodes written to {path} ({dropped} dropped)")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
