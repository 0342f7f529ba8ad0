"""``pkm plan``: write a planner's motion for a task to an npz file, and optionally an EPOS2 CSV."""

from __future__ import annotations

import planners
from pkm_env import Robot
from pkm_env.errors import InvalidInputError
from pkm_env.tasks import make_task
from planners.export import write_epos2_csv

from ._planning import add_option_argument, add_task_options, check_writable, parse_options, save_plan_npz


def configure(parser) -> None:
    """Add the options of ``pkm plan``."""
    parser.add_argument("--planner", required=True, help="truncated, ikr, ddp or ddp-effort")
    add_task_options(parser)
    parser.add_argument("--out", required=True, metavar="FILE.npz",
                        help="plan file: t, zeta, zetadot, zetaddot and the task's X, Xdot, Xddot at 1 ms")
    parser.add_argument("--epos2-csv", metavar="FILE.csv", default=None,
                        help="also write EPOS2 Interpolated Position Mode points (position, velocity, time step)")
    parser.add_argument("--period-ms", type=int, default=10, help="EPOS2 point period in ms (1-255; default 10)")
    parser.add_argument("--motor-units", action="store_true",
                        help="EPOS2 CSV in quadcounts and motor rpm instead of SI joint units")
    parser.add_argument("--force", action="store_true", help="overwrite existing output files")
    add_option_argument(parser)


def run(args) -> int:
    """Plan and write the files; prints one line per file."""
    check_writable(args.out, args.force, "--out file")
    check_writable(args.epos2_csv, args.force, "--epos2-csv file")
    robot = Robot()
    task = make_task(args.task, seed=args.seed, robot=robot)
    if args.epos2_csv:     # validate the period before planning
        if not 1 <= args.period_ms <= 255:
            raise InvalidInputError(f"--period-ms must be from 1 to 255 ms, got {args.period_ms}")
    plan = planners.plan(args.planner, robot, task, **parse_options(args.option))
    save_plan_npz(args.out, task, plan)
    print(f"{args.out}: {args.planner} plan of {task.task_id} ({plan.t.size} samples, "
          f"{plan.planning_time_s:.2f} s, {'success' if plan.success else 'NOT successful: ' + plan.message})")
    if args.epos2_csv:
        n = write_epos2_csv(args.epos2_csv, robot, task, plan, period_ms=args.period_ms,
                            motor_units=args.motor_units)
        print(f"{args.epos2_csv}: {n} EPOS2 points every {args.period_ms} ms")
    return 0
