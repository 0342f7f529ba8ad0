"""``pkm report``: the comparison report, the project's main job (see ``docs/report.md``)."""

from __future__ import annotations

import os
import sys

from baselines.parallel import add_fan_out_arguments, fan_out_options
from pkm_env.errors import InvalidInputError
from pkm_env.tasks import HELDOUT_SEEDS
from training import robustness
from training.report import build_report
from training.report.readme import read_block, update_readme


def _check_update_readme(args) -> None:
    """``--update-readme`` needs the canonical quick run and a file with the markers: checked before running."""
    bad = [flag for flag, value in (("--methods", args.methods), ("--zoo", args.zoo), ("--heldout", args.heldout),
                                    ("--no-disturbance", args.no_disturbance)) if value not in (None, False)]
    if not args.quick or bad:
        raise InvalidInputError("--update-readme writes the summary of the default quick report: use it with "
                                "--quick and without " + ", ".join(bad or ["--methods, --zoo, --heldout, "
                                                                          "--no-disturbance"]))
    try:
        text = open(args.update_readme).read()
    except OSError as exc:
        raise InvalidInputError(f"--update-readme: cannot read {args.update_readme!r}: {exc}") from None
    read_block(text, args.update_readme)          # the markers: ReadmeBlockError before any planning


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
    parser.add_argument("--jobs", type=int, default=None, metavar="N", help="the same as --workers")
    add_fan_out_arguments(parser, workers=None, workers_help="the usable CPUs, at most 4; numbers do not depend on it")
    parser.add_argument("--no-disturbance", action="store_true", help="skip the disturbed forward simulations")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--update-readme", nargs="?", const="docs/report.md", default=None, metavar="PATH",
                        help="with --quick and the default methods: rewrite the summary block of PATH (default: "
                             "docs/report.md) between its '<!-- report-summary:start -->' and "
                             "'<!-- report-summary:end -->' lines, nothing else")


def run(args) -> int:
    """Build the report and print where it is."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:  # pragma: no cover - matplotlib is in the report extra
        print("pkm report: error: matplotlib is needed for the figures: pip install -e '.[report]'", file=sys.stderr)
        return 2
    if args.heldout is not None and args.heldout < 0:
        raise InvalidInputError(f"--heldout must be >= 0, got {args.heldout}")
    if args.update_readme is not None:
        _check_update_readme(args)
    seeds = None
    if args.heldout is not None:
        seeds = list(HELDOUT_SEEDS)[:args.heldout]
    args.workers = args.workers or args.jobs or max(1, min(4, len(os.sched_getaffinity(0))))
    fan = fan_out_options(args)
    methods = [m.strip() for m in args.methods.split(",") if m.strip()] if args.methods else None
    command = "pkm report" + "".join(
        f" {flag}" + (f" {value}" if value is not True else "")
        for flag, value in (("--out", args.out), ("--quick", args.quick), ("--force", args.force),
                            ("--heldout", args.heldout), ("--methods", args.methods), ("--zoo", args.zoo),
                            ("--workers", args.workers), ("--ray", args.ray), ("--resume", args.resume),
                            ("--no-disturbance", args.no_disturbance))
        if value not in (None, False))
    res = build_report(args.out, quick=args.quick, force=args.force, methods=methods, heldout_seeds=seeds,
                       disturbance=False if args.no_disturbance else None, progress=not args.no_progress,
                       jobs=fan["workers"], ray_address=fan["ray_address"], resume=fan["resume"], command=command,
                       zoo_dir=args.zoo, extra_sections=() if args.quick else (robustness.report_blocks,))
    for f in res.findings:
        print(f"- {f.title}: {f.verdict}")
    if args.update_readme is not None:
        changed = update_readme(res.readme_block, args.update_readme)
        print(f"{args.update_readme}: summary block {'rewritten' if changed else 'already up to date'}")
    print(f"report written to {res.folder}/report.md and report.html ({len(res.files)} files, "
          f"{res.elapsed_s:.0f} s)")
    return 0
