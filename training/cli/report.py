"""``pkm report``: the comparison report, the project's main job (see ``docs/report.md``)."""

from __future__ import annotations

import os
import sys

from pkm_env.errors import InvalidInputError
from pkm_env.tasks import HELDOUT_SEEDS
from training.report import build_report


def configure(parser) -> None:
    """Add the options of ``pkm report``."""
    parser.add_argument("--out", default="report", help="output folder (default: ./report)")
    parser.add_argument("--quick", action="store_true",
                        help="benchmark tasks only (no held-out random suite): under a minute")
    parser.add_argument("--force", action="store_true",
                        help="write into an existing non-empty folder that pkm report did not create")
    parser.add_argument("--heldout", type=int, default=None, metavar="N",
                        help="only the first N held-out random tasks (default: all 100)")
    parser.add_argument("--methods", default=None, metavar="A,B",
                        help="comma-separated method names (planners, fixed, policy:<zoo folder>); default all")
    parser.add_argument("--zoo", default=None, metavar="DIR",
                        help="folder of policy folders to include (default: training/zoo)")
    parser.add_argument("--jobs", type=int, default=None, metavar="N",
                        help="worker processes (default: the usable CPUs, at most 4); numbers do not depend on it")
    parser.add_argument("--no-disturbance", action="store_true", help="skip the disturbed forward simulations")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args) -> int:
    """Build the report and print where it is."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:  # pragma: no cover - matplotlib is in the report extra
        print("pkm report: error: matplotlib is needed for the figures: pip install -e '.[report]'", file=sys.stderr)
        return 2
    if args.heldout is not None and args.heldout < 0:
        raise InvalidInputError(f"--heldout must be >= 0, got {args.heldout}")
    seeds = None
    if args.heldout is not None:
        seeds = list(HELDOUT_SEEDS)[:args.heldout]
    if args.jobs is not None and args.jobs < 1:
        raise InvalidInputError(f"--jobs must be >= 1, got {args.jobs}")
    jobs = args.jobs if args.jobs is not None else max(1, min(4, len(os.sched_getaffinity(0))))
    methods = [m.strip() for m in args.methods.split(",") if m.strip()] if args.methods else None
    command = "pkm report" + "".join(
        f" {flag}" + (f" {value}" if value is not True else "")
        for flag, value in (("--out", args.out), ("--quick", args.quick), ("--force", args.force),
                            ("--heldout", args.heldout), ("--methods", args.methods), ("--zoo", args.zoo),
                            ("--jobs", args.jobs),
                            ("--no-disturbance", args.no_disturbance))
        if value not in (None, False))
    res = build_report(args.out, quick=args.quick, force=args.force, methods=methods, heldout_seeds=seeds,
                       disturbance=False if args.no_disturbance else None, progress=not args.no_progress,
                       jobs=jobs, command=command, zoo_dir=args.zoo)
    for f in res.findings:
        print(f"- {f.title}: {f.verdict}")
    print(f"report written to {res.folder}/report.md and report.html ({len(res.files)} files, "
          f"{res.elapsed_s:.0f} s)")
    return 0
