"""Env steps per second: the single env, SyncVectorEnv(64) of single envs, the native vector env at 64/256/1024.

Run by hand (never as a test), on one core:

    taskset -c 0 python benchmarks/bench_env_step.py [--seconds 3] [--task rotate-singular] [--json] [--cpu-time]
    taskset -c 0 python benchmarks/bench_env_step.py --task random --task-pool 64

Targets (issue 7): single env >= 10,000 steps/s; native vector env >= 500,000 env-steps/s at 1024 envs
and >= 30x SyncVectorEnv(64). Actions are seeded uniform draws in [-0.3, 0.3] (the episodes then run to
the end of the path); autoreset is included in every figure.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from gymnasium.vector import SyncVectorEnv

from pkm_env.envs.redundant_3prrr import Redundant3PRRR
from pkm_env.envs.vector import Redundant3PRRRVectorEnv

CLOCK = time.perf_counter


def _timed(step, seconds):
    step()                                             # warm-up
    n, t0, w0 = 0, CLOCK(), time.perf_counter()
    while time.perf_counter() - w0 < seconds:
        for _ in range(20):
            step()
        n += 20
    return n / (CLOCK() - t0)


def bench_single(task, seconds, **kw):
    env = Redundant3PRRR(task=task, **kw)
    env.reset(seed=0)
    acts = np.random.default_rng(0).uniform(-0.3, 0.3, (997, 3)).astype(np.float32)
    k = [0]

    def step():
        k[0] += 1
        _, _, te, tr, _ = env.step(acts[k[0] % 997])
        if te or tr:
            env.reset()
    return _timed(step, seconds)


def bench_vector(env, n, seconds):
    env.reset(seed=0)
    acts = np.random.default_rng(0).uniform(-0.3, 0.3, (97, n, 3)).astype(np.float32)
    k = [0]

    def step():
        k[0] += 1
        env.step(acts[k[0] % 97])
    return n * _timed(step, seconds)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="timing window per figure [s]")
    ap.add_argument("--task", default="rotate-singular")
    ap.add_argument("--task-pool", type=int, default=None,
                    help="with --task random: draw from this many training seeds, built before timing")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--cpu-time", action="store_true",
                    help="divide by this process's CPU time instead of wall time (on a shared machine)")
    args = ap.parse_args(argv)
    global CLOCK
    CLOCK = time.process_time if args.cpu_time else time.perf_counter
    s, task = args.seconds, args.task
    kw = {"task_pool": args.task_pool}
    if args.task_pool:
        from pkm_env.tasks import make_task
        for seed in range(args.task_pool):             # the tasks' start searches, once, before timing
            make_task("random", seed=seed)
    res = {"backend": Redundant3PRRR()._core.backend, "clock": "cpu" if args.cpu_time else "wall"}
    res["single_exact_scores"] = bench_single(task, s, episode_scores="exact", **kw)
    res["single_fast_scores"] = bench_single(task, s, episode_scores="fast", **kw)
    res["single_no_scores"] = bench_single(task, s, episode_scores=None, **kw)
    sync = SyncVectorEnv([lambda: Redundant3PRRR(task=task, episode_scores="fast", **kw) for _ in range(64)])
    res["sync_64"] = bench_vector(sync, 64, s)
    for n in (64, 256, 1024):
        res[f"native_{n}"] = bench_vector(Redundant3PRRRVectorEnv(n, task=task, **kw), n, s)
    res["native_1024_over_sync_64"] = res["native_1024"] / res["sync_64"]
    res["native_64_over_sync_64"] = res["native_64"] / res["sync_64"]
    if args.json:
        print(json.dumps(res, indent=1))
    else:
        for key, v in res.items():
            if isinstance(v, str):
                print(f"{key:28s} {v:>14s}")
                continue
            unit = "x" if "over" in key else "env-steps/s"
            print(f"{key:28s} {v:14,.1f} {unit}")
    return res


if __name__ == "__main__":
    main()
