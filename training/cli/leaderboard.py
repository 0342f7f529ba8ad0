"""``pkm leaderboard``: write docs/leaderboard.md and the README's leaderboard from the test-set files."""

from __future__ import annotations

from training import leaderboard


def configure(parser) -> None:
    """Add the options of ``pkm leaderboard``."""
    parser.add_argument("--check", action="store_true", help="write nothing; exit 1 when a file is stale")


def run(args) -> int:
    """Write (or check) both files; see :mod:`training.leaderboard`."""
    return leaderboard.main(["--check"] if args.check else [])
