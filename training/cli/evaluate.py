"""``pkm evaluate``: plan a task with a planner (or roll out a saved policy) and print its scores.

Prints exactly the scores of SPEC section 7 (``peak_effort_ratio``, ``feasible``, ..., the four
``disturbed_*``) plus ``planning_time_s``; ``--json`` prints them as one JSON object (a disturbed error is
``Infinity`` when the simulated robot reached a singularity, ``NaN`` with ``--no-disturbance``).
"""

from __future__ import annotations

import json
import os

import planners
from pkm_env import Robot
from pkm_env.errors import InvalidInputError
from pkm_env.scores import SCORE_KEYS, score_motion
from pkm_env.tasks import make_task
from training.evaluate import policy_task_scores

from ._planning import add_option_argument, add_task_options, check_writable, parse_options, save_plan_npz


def configure(parser) -> None:
    """Add the options of ``pkm evaluate``."""
    parser.add_argument("--planner", required=True,
                        help="truncated, ikr, ddp, ddp-effort, or the path of a saved policy folder")
    add_task_options(parser)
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
    disturbance = not args.no_disturbance
    if args.planner in planners.PLANNERS:
        robot = Robot()
        task = make_task(args.task, seed=args.seed, robot=robot)
        plan = planners.plan(args.planner, robot, task, **parse_options(args.option))
        scores = score_motion(robot, task, plan.t, plan.zeta, plan.zetadot, plan.zetaddot, disturbance=disturbance)
        out = dict(scores.as_dict(), planning_time_s=float(plan.planning_time_s))
        if args.save_plan:
            save_plan_npz(args.save_plan, task, plan)
    elif os.path.isdir(args.planner):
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
