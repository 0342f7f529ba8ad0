"""The ``pkm`` console script (top layer): :func:`main` and one sub-command module each (``configure`` and ``run``)."""

from .main import COMMANDS, build_parser, main

__all__ = ["main", "build_parser", "COMMANDS"]
