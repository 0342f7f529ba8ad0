"""The ``pkm`` command line: one console script, one sub-command per module.

Each sub-command lives in its own module exposing ``configure(parser)`` and ``run(args) -> int``; heavy
imports (planners, training) happen inside ``run`` so that ``pkm --help`` stays fast. This is the only
module of ``pkm_env`` allowed to reach upward into ``planners``/``baselines``/``training`` (lazily).
"""

from __future__ import annotations

import argparse
import importlib
import sys

__all__ = ["main", "COMMANDS"]

#: sub-command name -> (module path, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "info": ("pkm_env.commands.info", "print the robot's parameters and the benchmark paths' rigidity"),
    "evaluate": ("pkm_env.commands.evaluate", "plan a task with a planner (or a saved policy) and print its scores"),
    "plan": ("pkm_env.commands.plan", "write a planner's motion to an npz file (and an EPOS2 CSV)"),
    "demos": ("pkm_env.commands.demos", "record planner rollouts through the env as a Minari dataset"),
    "train": ("pkm_env.commands.train", "train a policy (bc, ppo, sac) into a policy folder"),
    "crosscheck": ("pkm_env.commands.crosscheck", "compare the analytic model with pymunk (and MuJoCo) as a table"),
    "report": ("pkm_env.commands.report", "the comparison report: every planner and policy, figures and tables"),
}


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every registered sub-command."""
    from . import __version__

    parser = argparse.ArgumentParser(prog="pkm", description="3PRRR redundancy resolution: model, planners, env.")
    parser.add_argument("--version", action="version", version=f"pkm-env {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        mod = importlib.import_module(module)
        mod.configure(p)
        p.set_defaults(_module=module)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``pkm``; returns the process exit code (2 on bad input, as argparse)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    mod = importlib.import_module(args._module)
    try:
        return int(mod.run(args) or 0)
    except ValueError as exc:           # InvalidInputError, UnreachableError, ... : a clear one-line message
        print(f"pkm {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
