"""The ``pkm`` command line: one console script, one sub-command per module.

Each sub-command lives in its own module of :mod:`training.cli` exposing ``configure(parser)`` and
``run(args) -> int``. The CLI sits in the top layer, so its modules import ``pkm_env``, ``planners``,
``baselines`` and ``training`` at their top like any other module (none of them pulls in torch or
stable-baselines3 at import time); :func:`main` imports only the module of the sub-command it runs.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from pkm_env import __version__

__all__ = ["main", "COMMANDS"]

#: sub-command name -> (module path, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "info": ("training.cli.info", "print the robot's parameters and the benchmark paths' rigidity"),
    "evaluate": ("training.cli.evaluate", "plan a task with a planner (or a saved policy) and print its scores"),
    "plan": ("training.cli.plan", "write a planner's motion to an npz file (and an EPOS2 CSV)"),
    "demos": ("training.cli.demos", "record planner rollouts through the env as a Minari dataset"),
    "train": ("training.cli.train", "train a policy (bc, ppo, sac) into a policy folder"),
    "crosscheck": ("training.cli.crosscheck", "compare the analytic model with pymunk (and MuJoCo) as a table"),
    "report": ("training.cli.report", "the comparison report: every planner and policy, figures and tables"),
    "export": ("training.cli.export", "a saved policy (normalisation + network) as one ONNX file"),
    "render": ("training.cli.render", "an episode of a policy or planner as a GIF or MP4 (the env's frames)"),
    "leaderboard": ("training.cli.leaderboard", "write docs/leaderboard.md and the README's leaderboard from the "
                    "test-set files"),
    "compile": ("training.cli.compile", "compile numba's kernels once into its cache (before a first test run)"),
    "robustness": ("training.cli.robustness", "write docs/robustness.md's table and figure from the robust-suite "
                   "files (model error)"),
}


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The argument parser with every registered sub-command.

    ``only``: configure (and import the module of) that sub-command alone; the others are listed with
    their one-line help but take no options. ``pkm --help`` and ``pkm info`` then load none of the
    other sub-commands' dependencies (planners, baselines, training).
    """
    parser = argparse.ArgumentParser(prog="pkm", description="3PRRR redundancy resolution: model, planners, env.")
    parser.add_argument("--version", action="version", version=f"pkm-env {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if only is None or name == only:
            importlib.import_module(module).configure(p)
        p.set_defaults(_module=module)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``pkm``; returns the process exit code (2 on bad input, as argparse)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(only=argv[0] if argv and argv[0] in COMMANDS else "")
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
