"""``pkm robustness``: write docs/robustness.md's table and docs/img/robustness.png from the robust-suite files."""

from __future__ import annotations

from training import robustness


def configure(parser) -> None:
    """Add the options of ``pkm robustness``."""
    parser.add_argument("--check", action="store_true", help="write nothing; exit 1 when the table is stale")


def run(args) -> int:
    """Write (or check) the table and the figure; see :mod:`training.robustness`."""
    return robustness.main(["--check"] if args.check else [])
