"""Compute per task: planning (ddp-effort, optimal) against the shipped learned policies' inference, in one run.

python benchmarks/bench_policies.py [N] [--suite heldout|test] [--planners A,B] [--policies C,D]   (run by hand)

On the first N random tasks (default 20) of the held-out seeds (10000-10099, the default) or of the test set
(``--suite test``, 20000-20999); ``--planners`` and ``--policies`` restrict the methods (default: all below).

For each task: the wall time of ``planners.plan(name, ...)`` for each of :data:`PLANNERS` and, for each
policy, the summed wall time of its ``predict`` calls (and ``reset(task)``, for the filters) over one
episode in the env it was trained for (its ``meta.json`` env kwargs: action mode, observation set;
``episode_scores=None``), interleaved so that all see the same machine load. Prints per-task rows and,
per policy and planner, the ratios of the mean and of the median compute per task.
``shield:hold`` is the lookahead shield alone (see ``baselines/shield.py``).
"""

import argparse
import time

import numpy as np
import torch

import pkm_env
import planners
from baselines.rollout import run_episode
from pkm_env.tasks import HELDOUT_SEEDS, TEST_SEEDS, make_task
from training import BEST_NETWORK
from training.evaluate import make_eval_env, policy_env_kwargs, resolve_policy

PLANNERS = ["ddp-effort", "optimal"]
POLICIES = ["ppo-accel-minrig", "ensemble-accel-optimal-horizon", BEST_NETWORK,
            "dagger-replan-robust", "ppo-accel-minrig-fallback-optimal",
            "bc-ensemble128-ddp-effort-mix-shield", "shield:hold", "bc-ensemble128-ddp-effort-mix"]


def main(n: int = 20, suite: str = "heldout", planner_names=None, policy_names=None) -> None:
    torch.set_num_threads(1)
    robot = pkm_env.Robot()
    planner_names = PLANNERS if planner_names is None else planner_names
    pols = {name: resolve_policy(name if ":" in name else f"training/zoo/{name}")
            for name in (POLICIES if policy_names is None else policy_names)}
    envs = {name: make_eval_env({**policy_env_kwargs(policy), "episode_scores": None}) for name, policy in pols.items()}
    for name, policy in pols.items():          # warm-up: numba compilation (or its cache load) is not timed
        run_episode(envs[name], policy, "rotate-singular")
    rows = []
    for seed in list(TEST_SEEDS if suite == "test" else HELDOUT_SEEDS)[:n]:
        task = make_task("random", seed=seed)
        row = {"seed": seed}
        for name in planner_names:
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
        for planner in planner_names:
            pm, pmed = np.mean([r[planner] for r in rows]), np.median([r[planner] for r in rows])
            ratios.append(f"{planner} {pm:.3f} s mean / {pmed:.3f} s median: {pm / m:.0f}x / {pmed / med:.0f}x")
        print(f"{name}: {m * 1e3:.2f} ms mean / {med * 1e3:.2f} ms median per task; " + "; ".join(ratios))


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("n", nargs="?", type=int, default=20, help="number of tasks (default 20)")
    parser.add_argument("--suite", choices=["heldout", "test"], default="heldout",
                        help="the seeds: held-out 10000-10099 (default) or test 20000-20999")
    parser.add_argument("--planners", default=",".join(PLANNERS), help="comma-separated planner names")
    parser.add_argument("--policies", default=",".join(POLICIES), help="comma-separated zoo policy names")
    args = parser.parse_args()
    main(args.n, args.suite, args.planners.split(","), args.policies.split(","))
