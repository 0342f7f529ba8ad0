"""Atomic file writes: a reader sees the old file or the whole new one, never a part.

A failed write leaves the old file as it was. One helper for every result the project writes (task bank,
fan-out results, benchmark records).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO

__all__ = ["atomic_write"]


def atomic_write(path, write: Callable[[IO], None], *, binary: bool = False, fsync: bool = True) -> Path:
    """Call ``write(f)`` on a temporary file beside ``path``, then move it onto ``path`` (``os.replace``).

    path : str or Path, the file written (its folder is created if missing).
    write : called once with the open temporary file (text, or bytes with ``binary``).
    fsync : flush the data to disk before the move (survives a power loss, not only a crash).

    On any exception (also KeyboardInterrupt) the temporary file is removed, ``path`` is untouched and the
    exception propagates. Returns ``path`` as a Path.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb" if binary else "w") as f:
            write(f)
            f.flush()
            if fsync:
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return path
