"""Compute per task of a planner on the test set: median, p99 and max, with success (run by hand, never a test).

    python benchmarks/bench_planner_tail.py optimal --n 1000 --json benchmarks/results/optimal_tail.json
    python benchmarks/bench_planner_tail.py optimal --n 200 --option start_iter=400     # a variant, side by side

Plans ``random`` tasks of the test set (seeds 20000 .. 20000 + n - 1) one after the other in this process
(the solver's one-time build is done before the first task and left out), timing each ``planners.plan``
call (wall and CPU), and scores the plan with ``pkm_env.scores.score_motion`` (the executed motion: the env
gives the same, see ``tests/planners/test_one_judge.py``). Prints success with its Wilson 95 % interval and
the time per task as median, p99 and max; ``--json`` keeps every task's row (written after each task, so a
long run can be watched) and the summary. Run it on a quiet machine: the targets of issue 26 are for the
2-core machine with nothing else running (``taskset -c 1`` pins it to one core).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time

import numpy as np

import pkm_env
import planners
from pkm_env.fileio import atomic_write
from pkm_env.scores import score_motion
from pkm_env.tasks import TEST_SEEDS
from training.test_set import wilson_interval


def summary(rows: list) -> dict:
    """Success (with its interval), min rigidity of the successes and the time per task (median, p99, max)."""
    t = np.array([r["planning_time_s"] for r in rows])
    ok = [r for r in rows if r["feasible"]]
    lo, hi = wilson_interval(len(ok), len(rows))
    return dict(n=len(rows), success=len(ok) / len(rows), success_interval=[lo, hi],
                mean_min_rigidity_of_successes=float(np.mean([r["min_rigidity"] for r in ok])) if ok else math.nan,
                median_s=float(np.median(t)), p99_s=float(np.percentile(t, 99)), max_s=float(t.max()),
                mean_s=float(t.mean()), iterations_max=int(max(r.get("nit", 0) for r in rows)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("planner")
    ap.add_argument("--n", type=int, default=1000, help="test-set tasks (from seed 20000)")
    ap.add_argument("--first", type=int, default=0, help="skip the first FIRST test tasks")
    ap.add_argument("--option", action="append", default=[], help="planner option KEY=VALUE (Python literal)")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    options = {}
    for item in args.option:
        key, value = item.split("=", 1)
        options[key] = eval(value, {})              # noqa: S307 - a benchmark's own command line
    robot = pkm_env.Robot()
    planners.plan(args.planner, robot, pkm_env.make_task("rotate-singular", robot=robot), **options)   # the build
    rows = []
    seeds = list(TEST_SEEDS)[args.first:args.first + args.n]
    for i, seed in enumerate(seeds):
        task = pkm_env.make_task("random", seed=seed, robot=robot)
        c0, t0 = time.process_time(), time.perf_counter()
        res = planners.plan(args.planner, robot, task, **options)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        s = score_motion(robot, task, res.t, res.zeta, res.zetadot, res.zetaddot, disturbance=False)
        rows.append(dict(seed=seed, feasible=bool(s.feasible), min_rigidity=float(s.min_rigidity),
                         peak_effort_ratio=float(s.peak_effort_ratio), planning_time_s=wall, cpu_time_s=cpu,
                         nit=int(res.nit), message=res.message))
        if args.json and (i % 20 == 19 or i == len(seeds) - 1):
            out = dict(planner=args.planner, options=options, seeds=[seeds[0], seeds[-1]], rows=rows,
                       summary=summary(rows), load_average=os.getloadavg(), date=time.strftime("%Y-%m-%d"))
            text = json.dumps(out, indent=1, default=float) + "\n"
            atomic_write(args.json, lambda f, text=text: f.write(text))
        if i % 50 == 49:
            print(f"{i + 1} tasks: {json.dumps(summary(rows))}", flush=True)
    s = summary(rows)
    print(f"{args.planner} {options or ''}: success {100 * s['success']:.1f} % [{100 * s['success_interval'][0]:.1f}, "
          f"{100 * s['success_interval'][1]:.1f}], mean min rigidity of successes "
          f"{s['mean_min_rigidity_of_successes']:.4f}; time per task median {s['median_s']:.3f} s, "
          f"p99 {s['p99_s']:.3f} s, max {s['max_s']:.3f} s (n = {s['n']})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
