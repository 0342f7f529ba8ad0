"""``pkm train``: behaviour cloning, PPO, SAC or distillation into a policy folder (see ``training/train.py``)."""

from __future__ import annotations

import shlex
import sys

from training.train import train


def configure(parser) -> None:
    """Add the options of ``pkm train``."""
    parser.add_argument("--algo", required=True, choices=("bc", "ppo", "sac", "tqc", "distil"),
                        help="learning algorithm")
    parser.add_argument("--config", required=True, help="rl-zoo3-style YAML (training/configs/<algo>.yaml)")
    parser.add_argument("--seed", type=int, default=0, help="seed of torch, the task draws and the BC split")
    parser.add_argument("--out", required=True, help="output folder (must not exist or be empty, unless --force)")
    parser.add_argument("--force", action="store_true", help="overwrite an existing output folder")
    parser.add_argument("--dataset", default=None,
                        help="bc: demonstrations folder(s), comma-separated (default: the config's)")
    parser.add_argument("--timesteps", type=int, default=None,
                        help="override the config's n_timesteps (RL steps; bc: PPO fine-tuning steps)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")


def run(args) -> int:
    """Train and print the output folder."""
    command = "pkm " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv[0].endswith("pkm") else \
        f"pkm train --algo {args.algo} --config {args.config} --seed {args.seed} --out {args.out}"
    out = train(args.algo, args.config, seed=args.seed, out=args.out, force=args.force, dataset=args.dataset,
                n_timesteps=args.timesteps, progress=not args.no_progress, command=command, threads=args.threads)
    print(f"policy written to {out}")
    return 0
