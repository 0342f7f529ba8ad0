"""Env steps per second: the single env, SyncVectorEnv(64) of single envs, the native vector env at 64/256/1024.

Run by hand (never as a test), on one core:

    taskset -c 0 python benchmarks/bench_env_step.py [--seconds 3] [--json] [--cpu-time]
    taskset -c 0 python benchmarks/bench_env_step.py --tasks rotate-singular random \
        [--action-mode velocity acceleration]
    taskset -c 0 python benchmarks/bench_env_step.py --task random --task-pool 64
    taskset -c 1 python benchmarks/bench_env_step.py --action-mode velocity acceleration \
        --out benchmarks/results/env_step.json        # the figures docs/environment.md quotes
    taskset -c 1 python benchmarks/bench_env_step.py --tasks random --action-mode acceleration \
        --observation lookahead horizon --no-first-make \
        --out benchmarks/results/env_step_observations.json   # the observation sets' cost

By default the rows of the fixed task ``rotate-singular`` and of ``task="random"`` (tasks drawn from the
task bank, built before timing) come from the same run, each key prefixed by its task (and action mode,
with ``--action-mode``, and observation set, with ``--observation``), plus
``first_make_random_empty_cache_s``: a fresh process, an empty task-bank cache, ``gym.make(task="random")``
and its first reset (the bank built), the numba code already compiled.

Targets (issue 7): single env >= 10,000 steps/s; native vector env >= 500,000 env-steps/s at 1024 envs
and >= 30x SyncVectorEnv(64). Issue 12, on ``task="random"``: native vector env at 1024 envs
>= 1,000,000 env-steps/s and >= 70 % of its fixed-task rate; single env >= 20,000 steps/s; the first
``gym.make`` on an empty cache <= 10 s. Actions are seeded uniform draws in [-0.3, 0.3] (the episodes
then run to the end of the path); autoreset is included in every figure.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from gymnasium.vector import SyncVectorEnv

from pkm_env.envs.observations import OBSERVATIONS
from pkm_env.envs.redundant_3prrr import Redundant3PRRR
from pkm_env.envs.vector import Redundant3PRRRVectorEnv
from pkm_env.fileio import atomic_write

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


_FIRST_MAKE = """
import time
t0 = time.perf_counter()
import gymnasium as gym
import pkm_env
env = gym.make("pkm_env/Redundant3PRRR-v0", task="random")
env.reset(seed=0)
print(time.perf_counter() - t0)
"""


def first_make_empty_cache() -> float:
    """[s] import, ``gym.make(task="random")`` and the first reset in a fresh process with an empty cache."""
    with tempfile.TemporaryDirectory() as d:
        env = {**os.environ, "PKM_ENV_CACHE_DIR": d}
        subprocess.run([sys.executable, "-c", "import pkm_env.start_search as s, pkm_env.params as p; "
                        "s.random_task(p.RobotParams.prototype(), 0)"], check=True, env=env)   # compiled
        out = subprocess.run([sys.executable, "-c", _FIRST_MAKE], check=True, env=env, capture_output=True,
                             text=True)
    return float(out.stdout.strip().splitlines()[-1])


def bench_rows(task, s, kw):
    """The figures of one task (and action mode, in ``kw``)."""
    res = {}
    res["single_exact_scores"] = bench_single(task, s, episode_scores="exact", **kw)
    res["single_fast_scores"] = bench_single(task, s, episode_scores="fast", **kw)
    res["single_no_scores"] = bench_single(task, s, episode_scores=None, **kw)
    sync = SyncVectorEnv([lambda: Redundant3PRRR(task=task, episode_scores="fast", **kw) for _ in range(64)])
    res["sync_64"] = bench_vector(sync, 64, s)
    for n in (64, 256, 1024):
        res[f"native_{n}"] = bench_vector(Redundant3PRRRVectorEnv(n, task=task, **kw), n, s)
    res["native_1024_over_sync_64"] = res["native_1024"] / res["sync_64"]
    res["native_64_over_sync_64"] = res["native_64"] / res["sync_64"]
    return res


def machine_record(argv) -> dict:
    """Where and how the figures were measured: CPU model, cores, date (UTC), commit, versions, command."""
    import platform

    import numba

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((line.split(":", 1)[1].strip() for line in f if line.startswith("model name")), cpu)
    except OSError:
        pass
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                cwd=os.path.dirname(os.path.abspath(__file__))).stdout.strip() or None
    except OSError:
        commit = None
    return {"cpu": cpu, "cpu_count": os.cpu_count(), "affinity": sorted(os.sched_getaffinity(0)),
            "load_average_1min": os.getloadavg()[0],
            "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "commit": commit,
            "python": platform.python_version(), "numpy": np.__version__, "numba": numba.__version__,
            "command": "python benchmarks/bench_env_step.py " + " ".join(sys.argv[1:] if argv is None else argv)}


def write_results(path: str, figures: dict, argv) -> None:
    """Write ``{"machine": machine_record(...), "figures": figures}`` to ``path`` atomically."""
    record = {"machine": machine_record(argv), "figures": figures}
    atomic_write(path, lambda f: f.write(json.dumps(record, indent=1) + "\n"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="timing window per figure [s]")
    ap.add_argument("--task", default=None, help="one task only (default: the --tasks)")
    ap.add_argument("--tasks", nargs="+", default=["rotate-singular", "random"])
    ap.add_argument("--action-mode", nargs="+", default=None,
                    help="action modes to time (the env's action_mode argument); default: the env's default only")
    ap.add_argument("--observation", nargs="+", default=None, choices=OBSERVATIONS,
                    help="observation sets, each timed (default: the env's default only)")
    ap.add_argument("--task-pool", type=int, default=None,
                    help="with --task random: draw from this many training seeds, built before timing")
    ap.add_argument("--no-first-make", action="store_true", help="skip the empty-cache gym.make figure")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--out", default=None,
                    help="also write the figures with the machine, date, commit and command to this JSON file "
                         "(refused if it exists, unless --force)")
    ap.add_argument("--force", action="store_true", help="with --out: replace an existing file")
    ap.add_argument("--cpu-time", action="store_true",
                    help="divide by this process's CPU time instead of wall time (on a shared machine)")
    args = ap.parse_args(argv)
    if args.out and os.path.exists(args.out) and not args.force:
        ap.error(f"--out {args.out} exists; pass --force to replace it")
    global CLOCK
    CLOCK = time.process_time if args.cpu_time else time.perf_counter
    s = args.seconds
    task_list = [args.task] if args.task else args.tasks
    kw = {"task_pool": args.task_pool}
    if args.task_pool:
        from pkm_env.tasks import make_task
        for seed in range(args.task_pool):             # the tasks' start searches, once, before timing
            make_task("random", seed=seed)
    res = {"backend": Redundant3PRRR()._core.backend, "clock": "cpu" if args.cpu_time else "wall"}
    if "random" in task_list and not args.no_first_make:
        res["first_make_random_empty_cache_s"] = first_make_empty_cache()
    for obs in args.observation or [None]:
        okw = dict(kw) if obs is None else {**kw, "observation": obs}
        for mode in args.action_mode or [None]:
            mkw = dict(okw) if mode is None else {**okw, "action_mode": mode}
            pre = ("" if mode is None else f"/{mode}") + ("" if obs is None else f"/{obs}")
            for task in task_list:
                for key, v in bench_rows(task, s, mkw).items():
                    res[f"{task}{pre}/{key}"] = v
            fixed = [t for t in task_list if t != "random"]
            if "random" in task_list and fixed:
                res[f"random_over_{fixed[0]}{pre}/native_1024"] = (res[f"random{pre}/native_1024"]
                                                                / res[f"{fixed[0]}{pre}/native_1024"])
    if args.out:
        write_results(args.out, res, argv)
    if args.json:
        print(json.dumps(res, indent=1))
    else:
        for key, v in res.items():
            if isinstance(v, str):
                print(f"{key:44s} {v:>14s}")
                continue
            unit = "s" if key.endswith("_s") else ("x" if "over" in key else "env-steps/s")
            print(f"{key:44s} {v:14,.2f} {unit}")
    return res


if __name__ == "__main__":
    main()
