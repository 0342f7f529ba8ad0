"""Compute per task: planning (ddp-effort, optimal) against the shipped learned policies' inference, in one run.

python benchmarks/bench_policies.py [N]     (the first N held-out random tasks, default 20; run by hand)

For each task: the wall time of ``planners.plan(name, ...)`` for each of :data:`PLANNERS` and, for each
policy, the summed wall time of its ``predict`` calls (and ``reset(task)``, for the filters) over one
episode in the env it was trained for (its ``meta.json`` env kwargs: action mode, observation set;
``episode_scores=None``), interleaved so that all see the same machine load. Prints per-task rows and,
per policy and planner, the ratios of the mean and of the median compute per task.
``shield:hold`` is the lookahead shield alone (see ``baselines/shield.py``).
"""

import sys
import time

import numpy as np
import torch

import pkm_env
import planners
from baselines.rollout import run_episode
from pkm_env.tasks import HELDOUT_SEEDS, make_task
from training.evaluate import make_eval_env, policy_env_kwargs, resolve_policy

PLANNERS = ["ddp-effort", "optimal"]
POLICIES = ["ppo-accel-minrig", "ensemble-accel-optimal-horizon", "distil-accel-ensemble",
            "dagger-replan-robust", "ppo-accel-minrig-fallback-optimal",
            "bc-ensemble128-ddp-effort-mix-shield", "shield:hold", "bc-ensemble128-ddp-effort-mix"]


def main(n: int = 20) -> None:
    torch.set_num_threads(1)
    robot = pkm_env.Robot()
    pols = {name: resolve_policy(name if ":" in name else f"training/zoo/{name}") for name in POLICIES}
    envs = {name: make_eval_env({**policy_env_kwargs(policy), "episode_scores": None}) for name, policy in pols.items()}
    for name, policy in pols.items():          # warm-up: numba compilation (or its cache load) is not timed
        run_episode(envs[name], policy, "rotate-singular")
    rows = []
    for seed in list(HELDOUT_SEEDS)[:n]:
        task = make_task("random", seed=seed)
        row = {"seed": seed}
        for name in PLANNERS:
            t0 = time.perf_counter()
            planners.plan(name, robot, task)
            row[name] = time.perf_counter() - t0
        for name, policy in pols.items():
            ep = run_episode(envs[name], policy, "random", seed)
            row[name] = ep.inference_time_s + ep.reset_time_s
        rows.append(row)
        print(" ".join(f"{k}={v:.4f}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()), flush=True)
    for name in pols:
        m, med = np.mean([r[name] for r in rows]), np.median([r[name] for r in rows])
        ratios = []
        for planner in PLANNERS:
            pm, pmed = np.mean([r[planner] for r in rows]), np.median([r[planner] for r in rows])
            ratios.append(f"{planner} {pm:.3f} s mean / {pmed:.3f} s median: {pm / m:.0f}x / {pmed / med:.0f}x")
        print(f"{name}: {m * 1e3:.2f} ms mean / {med * 1e3:.2f} ms median per task; " + "; ".join(ratios))


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 20)
