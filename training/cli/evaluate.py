"""``pkm evaluate``: plan a task with a planner (or roll out a saved policy) and print its scores.

Prints exactly the scores of SPEC section 7 (``peak_effort_ratio``, ``feasible``, ..., the four
``disturbed_*``) plus ``planning_time_s``; ``--json`` prints them as one JSON object (a disturbed error is
``Infinity`` when the simulated robot reached a singularity, ``NaN`` with ``--no-disturbance``).
"""

from __future__ import annotations

import json
import os

import planners
from baselines.parallel import add_fan_out_arguments, fan_out_options
from baselines.verified_fallback import FALLBACK_PREFIX
from pkm_env import Robot
from pkm_env.errors import InvalidInputError
from pkm_env.scores import SCORE_KEYS, score_motion
from pkm_env.tasks import make_task
from training.evaluate import evaluate_suite, policy_task_scores

from ._planning import add_option_argument, add_task_options, check_writable, parse_options, save_plan_npz


def configure(parser) -> None:
    """Add the options of ``pkm evaluate``."""
    parser.add_argument("--planner", required=True,
                        help="truncated, ikr, ddp, ddp-effort, optimal, mpc, the path of a saved policy folder, or "
                             "fallback:FOLDER (that policy behind the verified fallback)")
    add_task_options(parser, required=False)
    parser.add_argument("--suite", default=None, metavar="NAME",
                        help="instead of --task: a whole suite (heldout, validation, benchmarks, test), as python -m "
                             "training.evaluate; prints its summary (--json: every entry)")
    parser.add_argument("--n", type=int, default=None, help="--suite: only the first N random tasks")
    parser.add_argument("--out", default=None, metavar="FILE.json", help="--suite: write the JSON here")
    add_fan_out_arguments(parser)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--save-plan", metavar="FILE.npz", default=None,
                        help="store the scored motion (t, zeta, zetadot, zetaddot, X, Xdot, Xddot)")
    parser.add_argument("--force", action="store_true", help="overwrite an existing --save-plan file")
    parser.add_argument("--no-disturbance", action="store_true",
                        help="skip the disturbance simulation (disturbed_* become NaN)")
    add_option_argument(parser)


def _keys():
    return SCORE_KEYS + ("planning_time_s",)


def run(args) -> int:
    """Plan, score and print; 2 on bad input (unknown planner or task, existing file, unreachable task)."""
    check_writable(args.save_plan, args.force, "--save-plan file")
    if args.suite is not None or args.task is None:
        return _run_suite(args)
    disturbance = not args.no_disturbance
    if args.planner in planners.PLANNERS:
        robot = Robot()
        task = make_task(args.task, seed=args.seed, robot=robot)
        plan = planners.plan(args.planner, robot, task, **parse_options(args.option))
        scores = score_motion(robot, task, plan.t, plan.zeta, plan.zetadot, plan.zetaddot, disturbance=disturbance)
        out = dict(scores.as_dict(), planning_time_s=float(plan.planning_time_s))
        if args.save_plan:
            save_plan_npz(args.save_plan, task, plan)
    elif os.path.isdir(args.planner) or args.planner.startswith(FALLBACK_PREFIX):
        make_task(args.task, seed=args.seed)          # validates the id and seed first
        res = policy_task_scores(args.planner, args.task, args.seed, disturbance=disturbance,
                                 save_plan=args.save_plan)
        out = {k: res[k] for k in _keys()}
    else:
        raise InvalidInputError(f"--planner {args.planner!r} is neither a planner ({', '.join(planners.PLANNERS)}) "
                                "nor a saved policy folder")
    if args.json:
        print(json.dumps(out))          # NaN / Infinity as Python's json writes them (inf: the run failed)
        return 0
    for k in _keys():
        v = out[k]
        print(f"{k:28s} {v:.6g}" if isinstance(v, float) else f"{k:28s} {v}")
    return 0


def _run_suite(args) -> int:
    """``--suite NAME``: the suite's JSON (summary printed; every entry with ``--json``)."""
    if args.suite is None or args.task is not None:
        raise InvalidInputError("give either --task ID or --suite NAME")
    if args.save_plan:
        raise InvalidInputError("--save-plan stores one task's motion: use it with --task, not --suite")
    check_writable(args.out, args.force, "--out file")
    res = evaluate_suite(args.planner, args.suite, args.n, out=args.out, progress=True,
                         command=f"pkm evaluate --planner {args.planner} --suite {args.suite}", **fan_out_options(args))
    print(json.dumps(res if args.json else res["summary"], indent=None if args.json else 2, default=float))
    return 0
