"""``optimal`` from a learned warm start against its default starts, on test tasks (run by hand, never a test).

    python benchmarks/bench_warm_start.py [--policy training/zoo/BEST_NETWORK] [--n 100] [--json OUT]
        [--warm-iter 250 | --warm-iter 0] [--warm-solver-option ipopt.mu_init=1e-3 ...]

For each test task (seeds 20000 .. 20000 + n - 1): the policy's episode in its own env settings (recorded at
1 ms, ``episode_scores="exact"``), then ``planners.plan("optimal", robot, task)`` with the default starts and
``planners.plan("optimal", robot, task, warm=<the rollout's motion>, warm_iter=250)``, which tries the rollout
first, with its own 250 IPOPT iterations outside the call's budget, and keeps the default starts after it with
their whole budget (so it solves every task the default starts solve; ``--warm-iter 0``: the warm start shares
the budget, as before). Both plans are
scored by ``pkm_env.scores.score_motion`` (the executed motion). Prints per task and, at the end, the median
and mean planning time of each, the rollout's own compute, the tasks each solves, and the min rigidity on the
tasks both solve, and the median IPOPT iterations of each. ``--warm-solver-option KEY=VALUE`` (repeatable) adds
an IPOPT option to the warm-started plan's (``optimal``'s ``solver_options``). Run on a quiet machine
(``taskset -c 1``).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import pkm_env
import planners
from baselines.rollout import run_episode
from pkm_env.execution import Motion
from pkm_env.scores import score_motion
from pkm_env.tasks import TEST_SEEDS, make_task
from planners.optimal import OPTIMAL_DEFAULTS
from training import BEST_NETWORK
from training.evaluate import make_eval_env, policy_env_kwargs, resolve_policy


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--policy", default=f"training/zoo/{BEST_NETWORK}")
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument("--json", type=Path, default=None, help="write the rows and summary here (kept if it exists)")
    ap.add_argument("--warm-iter", type=int, default=OPTIMAL_DEFAULTS["start_iter"],
                    help="IPOPT iterations of the warm start outside the call's budget (0: shared)")
    ap.add_argument("--warm-solver-option", action="append", default=[], metavar="KEY=VALUE",
                    help="an IPOPT option of the warm-started plan (float value), e.g. ipopt.mu_init=1e-3")
    args = ap.parse_args(argv)
    extra = []
    for item in args.warm_solver_option:
        key, sep, value = item.partition("=")
        if not sep:
            raise SystemExit(f"--warm-solver-option must be KEY=VALUE, got {item!r}")
        extra.append((key, float(value)))
    warm_options = {"solver_options": OPTIMAL_DEFAULTS["solver_options"] + tuple(extra)} if extra else {}
    if args.warm_iter < 0:
        raise SystemExit(f"--warm-iter must be >= 0 (0: the warm start shares the budget), got {args.warm_iter}")
    if args.warm_iter:
        warm_options["warm_iter"] = args.warm_iter
    if args.json is not None and args.json.exists():
        raise SystemExit(f"{args.json} exists; not overwritten")
    robot = pkm_env.Robot()
    policy = resolve_policy(args.policy)
    env = make_eval_env(policy_env_kwargs(args.policy) | {"episode_scores": "exact"})
    planners.plan("optimal", robot, make_task("rotate-singular"))          # the solvers' one-time builds
    if extra:
        planners.plan("optimal", robot, make_task("rotate-singular"), solver_options=warm_options["solver_options"])
    rows = []
    for seed in list(TEST_SEEDS)[:args.n]:
        task = make_task("random", seed=seed)
        t0 = time.perf_counter()
        run_episode(env, policy, "random", seed)
        rollout = Motion(*env.unwrapped.motion())
        t_roll = time.perf_counter() - t0
        row = {"seed": seed, "rollout_s": t_roll}
        for key, kw in (("default", {}), ("warm", {"warm": rollout, **warm_options})):
            p = planners.plan("optimal", robot, task, **kw)
            s = score_motion(robot, task, p.t, p.zeta, p.zetadot, p.zetaddot, disturbance=False)
            row[key] = {"time_s": p.planning_time_s, "success": bool(s.feasible), "nit": int(p.nit),
                        "min_rigidity": float(s.min_rigidity)}
        rows.append(row)
        print(json.dumps(row), flush=True)
    d = np.array([r["default"]["time_s"] for r in rows])
    w = np.array([r["warm"]["time_s"] for r in rows])
    both = [r for r in rows if r["default"]["success"] and r["warm"]["success"]]
    summary = {
        "n": len(rows), "policy": args.policy, "warm_solver_options": dict(extra),
        "warm_iter": args.warm_iter or None,
        "default_median_nit": float(np.median([r["default"]["nit"] for r in rows])),
        "warm_median_nit": float(np.median([r["warm"]["nit"] for r in rows])),
        "default_median_s": float(np.median(d)), "default_mean_s": float(d.mean()),
        "warm_median_s": float(np.median(w)), "warm_mean_s": float(w.mean()),
        "rollout_median_s": float(np.median([r["rollout_s"] for r in rows])),
        "warm_faster": int((w < d).sum()),
        "default_success": sum(r["default"]["success"] for r in rows),
        "warm_success": sum(r["warm"]["success"] for r in rows),
        "lost_by_warm": [r["seed"] for r in rows if r["default"]["success"] and not r["warm"]["success"]],
        "both": len(both),
        "min_rigidity_default_both": float(np.mean([r["default"]["min_rigidity"] for r in both])) if both else None,
        "min_rigidity_warm_both": float(np.mean([r["warm"]["min_rigidity"] for r in both])) if both else None,
    }
    print(json.dumps(summary, indent=1))
    if args.json is not None:
        args.json.write_text(json.dumps({"summary": summary, "rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
