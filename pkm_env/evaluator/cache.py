"""Freshness of numba's on-disk cache for kernels that inline the evaluator's numba backend.

numba keys a cached kernel on the source stamp (mtime, size) of the file that defines it, not on the
files of the functions it inlines. A kernel module (the env step, the shield, the start search) that
inlines :mod:`pkm_env.evaluator.numba_backend` calls :func:`guard` with its dispatchers after defining
them: the guard hashes the evaluator's numba source, compares the hash with a stamp file kept next to
those kernels' cache index, and on a mismatch deletes their index files (numba then recompiles on the
next call and rewrites them) and writes the new stamp. A change to the evaluator thus recompiles every
kernel that inlines it; nothing has to be touched by hand. Tested in ``tests/pkm_env/test_evaluator.py``.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

__all__ = ["evaluator_source_hash", "guard"]

_SOURCES = ("numba_backend.py", "constants.py")


def evaluator_source_hash() -> str:
    """SHA-256 (hex) of the evaluator's numba-relevant sources (:mod:`numba_backend`, :mod:`constants`)."""
    h = hashlib.sha256()
    here = Path(__file__).resolve().parent
    for name in _SOURCES:
        h.update((here / name).read_bytes())
    return h.hexdigest()


def _index_path(dispatcher) -> Path | None:
    """The cache index file of a ``cache=True`` dispatcher, or None if numba's layout is not the expected one."""
    try:
        return Path(dispatcher._cache._cache_file._index_path)
    except AttributeError:
        return None


def guard(module_name: str, dispatchers, depends=()) -> bool:
    """Clear the cache of ``dispatchers`` (those of module ``module_name``) if the evaluator changed since.

    ``depends``: paths of further source files whose functions the kernels inline (hashed too). Returns True
    when the cache was cleared (or had no stamp yet). Does nothing (returns False) where the
    cache directory cannot be written or numba's cache layout is unknown.
    """
    paths = [p for p in (_index_path(d) for d in dispatchers) if p is not None]
    if not paths:
        return False
    stamp = paths[0].parent / f"{module_name}.evaluator-stamp"
    h = hashlib.sha256(evaluator_source_hash().encode())
    for path in depends:
        h.update(Path(path).read_bytes())
    digest = h.hexdigest()
    try:
        if stamp.is_file() and stamp.read_text() == digest:
            return False
        for p in paths:
            if p.is_file():
                p.unlink()
        stamp.parent.mkdir(parents=True, exist_ok=True)
        tmp = stamp.with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(digest)
        os.replace(tmp, stamp)
    except OSError:
        return False
    return True
