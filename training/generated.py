"""Generated documents: write a file's text or, with ``--check``, only say that it is stale.

The one mechanism behind ``pkm leaderboard``, ``python -m training.zoo_cards`` and ``pkm robustness``: each
module builds its files' texts and calls :func:`sync` per file; :func:`check_main` is their command line.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pkm_env.errors import InvalidInputError

__all__ = ["sync", "check_main"]


def sync(path, text: str, check: bool) -> bool:
    """True when the file ``path`` does not hold ``text``; then write it unless ``check``."""
    path = Path(path)
    stale = not path.is_file() or path.read_text() != text
    if stale and not check:
        path.write_text(text)
    return stale


def check_main(write, argv, *, prog: str, description: str, what: str) -> int:
    """The command line of a generator: ``write(check=...) -> stale paths`` run with or without ``--check``.

    Prints each stale (``--check``) or written path; exit status 1 when ``--check`` finds one stale, 2 with
    the message of an :class:`InvalidInputError` (e.g. a corrupt evaluation file), else 0. ``what`` names the
    files in the help text.
    """
    parser = argparse.ArgumentParser(prog=prog, description=description)
    parser.add_argument("--check", action="store_true", help=f"write nothing; exit 1 when {what} is stale")
    args = parser.parse_args(argv)
    try:
        stale = write(check=args.check)
    except InvalidInputError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    for path in stale:
        print(f"{path}: {'stale' if args.check else 'written'}")
    return 1 if args.check and stale else 0
