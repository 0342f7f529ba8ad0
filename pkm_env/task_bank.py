"""A bank of ``random`` training tasks: built once in one compiled batch, cached on disk, memory-mapped.

Building a ``random`` task (its SPEC section 5 start search, :mod:`pkm_env.start_search`) takes well under
a millisecond with the ``fast`` extra, but a reset must not wait even for that: the envs draw their
``random`` tasks from a :class:`TaskBank`, the first ``size`` training seeds (:func:`training_seeds`:
every seed >= 0 outside the validation seeds 9000-9099 and the held-out seeds 10000-10099, in order)
built in one batch and stored in one ``.npy`` file:

- place: ``cache_dir`` argument, else ``$PKM_ENV_CACHE_DIR``, else ``$XDG_CACHE_HOME/pkm-env``, else
  ``~/.cache/pkm-env``; file ``task-bank-<key>.npy`` where the key hashes the robot geometry and stroke, the
  constants of the task rule and :data:`BANK_FORMAT` (a change of any of them gives a new file);
- content: a header row (magic number, format, number of rows, CRC-32 of the rows, key) and one row
  of :data:`COLUMNS` per seed; opened with ``np.load(mmap_mode="r")`` and checked (header, CRC, seed
  column): a file that fails the check is never used, it is rebuilt with a warning;
- writing: to a temporary file in the same folder, then ``os.replace`` (atomic), under a lock file
  ``<file>.lock``: a process that finds the lock taken waits for the file (polling) at most
  ``lock_timeout`` s, and a lock that has not been touched for ``lock_timeout`` s is stale and removed,
  so processes starting at once neither corrupt the bank nor wait on each other forever (each one
  that gives up waiting builds its own copy; all copies are identical);
- growing: a bank asked for more seeds than its file holds builds the missing rows and rewrites the
  file; a smaller request uses the first rows of a larger file. ``python -m pkm_env.task_bank --size N``
  builds one ahead of time.

>>> bank = TaskBank(size=64)                          # doctest: +SKIP
>>> bank.task(0).seed, bank.task_for_seed(10005)      # doctest: +SKIP
(0, None)
"""

from __future__ import annotations

import argparse
import hashlib
import os
import pathlib
import threading
import time
import warnings
import zlib

import numpy as np
from tqdm.auto import tqdm

from . import start_search, tasks
from .errors import InvalidInputError
from .fileio import atomic_write
from .params import RobotParams
from .tasks import HELDOUT_SEEDS, VALIDATION_SEEDS, Task

__all__ = ["TaskBank", "get_bank", "training_seeds", "training_index", "resolve_cache_dir", "bank_key", "DEFAULT_SIZE",
           "CACHE_ENV", "COLUMNS", "COL_DURATION", "COL_X_START", "COL_X_END",
           "COL_START_ZETA", "BANK_FORMAT", "EXCLUDED_SEEDS", "RULE_FIELDS"]

#: seeds in the bank by default (a few seconds to build with the ``fast`` extra)
DEFAULT_SIZE = 4096
#: environment variable that overrides the cache folder
CACHE_ENV = "PKM_ENV_CACHE_DIR"
#: version of the file layout and of the start rule's implementation; bump on any change of either
BANK_FORMAT = 1
#: the fields of :class:`RobotParams` that a ``random`` task depends on (geometry and stroke)
RULE_FIELDS = ("h", "a", "l2", "l3", "gamma", "sigma", "zeta_max")
#: columns of a row
COLUMNS = ("seed", "duration", "x_start", "y_start", "alpha_start", "x_end", "y_end", "alpha_end",
           "zeta1_start", "zeta2_start", "zeta3_start", "branch_sign", "branch_bound", "other_branch_bound")
#: positions in a row of the duration and of the first entry of X_start, X_end and start_zeta (3 each)
COL_DURATION, COL_X_START, COL_X_END, COL_START_ZETA = (COLUMNS.index(c) for c in
                                                        ("duration", "x_start", "x_end", "zeta1_start"))
#: seed ranges never in the bank, sorted
EXCLUDED_SEEDS = (VALIDATION_SEEDS, HELDOUT_SEEDS)
_MAGIC = float(0x504B4D42)          # "PKMB"
_CHUNK = 256                        # rows per compiled call while building (progress bar updates)
_LOCK = threading.Lock()
_BANKS: dict = {}


def training_seeds(index) -> np.ndarray:
    """The ``index``-th training seed(s): the seeds >= 0 outside :data:`EXCLUDED_SEEDS`, in order.

    index : int or (N,) array_like of int >= 0. Returns int64 of the same shape.
    """
    s = np.array(index, dtype=np.int64)
    if np.any(s < 0):
        raise InvalidInputError("index: training-seed indices must be >= 0")
    for r in EXCLUDED_SEEDS:
        s = s + len(r) * (s >= r.start)
    return s


def training_index(seed: int) -> int:
    """Position of ``seed`` among :func:`training_seeds`; -1 for an excluded seed."""
    seed = int(seed)
    if any(seed in r for r in EXCLUDED_SEEDS) or seed < 0:
        return -1
    return seed - sum(len(r) for r in EXCLUDED_SEEDS if seed >= r.stop)


def resolve_cache_dir(path=None) -> pathlib.Path:
    """The cache folder: ``path``, else ``$PKM_ENV_CACHE_DIR``, ``$XDG_CACHE_HOME/pkm-env``, ``~/.cache/pkm-env``."""
    if path is not None:
        return pathlib.Path(path).expanduser()
    if os.environ.get(CACHE_ENV):
        return pathlib.Path(os.environ[CACHE_ENV]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return pathlib.Path(base) / "pkm-env"


def bank_key(params: RobotParams) -> str:
    """16 hex digits hashing what a bank's content depends on.

    The robot parameters the task rule reads (:data:`RULE_FIELDS`), the rule's constants and versions
    (:func:`pkm_env.tasks.rule_constants`, ``start_search.RULE_VERSION``, :data:`BANK_FORMAT`): presets that
    differ only in masses, limits or friction share a bank.
    """
    fields = {name: np.asarray(getattr(params, name)).tolist() for name in RULE_FIELDS}
    text = repr((BANK_FORMAT, sorted(fields.items()), tasks.rule_constants(), start_search.RULE_VERSION))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _header(n: int, crc: int, key: str) -> np.ndarray:
    h = np.zeros(len(COLUMNS))
    h[:5] = _MAGIC, BANK_FORMAT, n, crc, int(key[:12], 16)
    return h


def _check(arr, key: str) -> str | None:
    """Why ``arr`` (as loaded) is not a valid bank for ``key``; None when it is."""
    if arr.dtype != np.float64 or arr.ndim != 2 or arr.shape[1] != len(COLUMNS) or arr.shape[0] < 1:
        return f"unexpected array {arr.dtype} {arr.shape}"
    h = arr[0]
    n = arr.shape[0] - 1
    if h[0] != _MAGIC or h[1] != BANK_FORMAT or h[2] != n or h[4] != int(key[:12], 16):
        return "header does not match"
    rows = arr[1:]
    if zlib.crc32(np.ascontiguousarray(rows).tobytes()) != h[3]:
        return "checksum does not match"
    if not np.array_equal(rows[:, 0], training_seeds(np.arange(n))):
        return "seed column does not match"
    return None


def _load(path: pathlib.Path, key: str, warn: bool = True):
    """The valid rows (memory-mapped) of the bank file at ``path``, or None (absent or invalid: warns)."""
    if not path.exists():
        return None
    try:
        arr = np.load(path, mmap_mode="r", allow_pickle=False)
        why = _check(arr, key)
    except Exception as exc:    # noqa: BLE001 - any unreadable file is a corrupt bank
        why = f"unreadable ({type(exc).__name__}: {exc})"
    if why is None:
        return arr[1:]
    if warn:
        warnings.warn(f"task bank {path} is corrupt ({why}): it is not used and will be rebuilt", RuntimeWarning,
                      stacklevel=3)
    return None


def _write(path: pathlib.Path, rows: np.ndarray, key: str) -> None:
    """Write ``rows`` with their header to ``path`` atomically (temporary file, fsync, os.replace)."""
    rows = np.ascontiguousarray(rows, dtype=np.float64)
    arr = np.vstack([_header(len(rows), zlib.crc32(rows.tobytes()), key), rows])
    atomic_write(path, lambda f: np.save(f, arr, allow_pickle=False), binary=True)


def _build_rows(params: RobotParams, start: int, stop: int, progress: bool, touch=None) -> np.ndarray:
    """Rows of the training seeds ``start..stop-1``, in compiled chunks, with a tqdm bar."""
    seeds = training_seeds(np.arange(start, stop))
    out = np.empty((len(seeds), len(COLUMNS)))
    bar = None
    if progress:
        bar = tqdm(total=len(seeds), desc="pkm-env task bank", unit="task", leave=False)
    try:
        for i in range(0, len(seeds), _CHUNK):
            out[i:i + _CHUNK] = start_search.random_task_rows(params, seeds[i:i + _CHUNK])
            if bar is not None:
                bar.update(len(seeds[i:i + _CHUNK]))
            if touch is not None:
                touch()
    finally:
        if bar is not None:
            bar.close()
    return out


def _open(params: RobotParams, path: pathlib.Path, key: str, size: int, progress: bool, lock_timeout: float):
    """Rows (size, len(COLUMNS)) of a valid bank at ``path``, built or grown as needed."""
    rows = _load(path, key)
    if rows is not None and len(rows) >= size:
        return rows[:size]
    path.parent.mkdir(parents=True, exist_ok=True)
    lock = path.with_name(path.name + ".lock")
    deadline = time.monotonic() + lock_timeout
    while True:
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            fd = None
        if fd is not None:
            try:
                rows = _load(path, key, warn=False)         # built by another process meanwhile?
                if rows is None or len(rows) < size:
                    have = 0 if rows is None else len(rows)
                    new = _build_rows(params, have, size, progress, touch=lambda: os.utime(lock))
                    _write(path, new if rows is None else np.vstack([rows, new]), key)
            finally:
                os.close(fd)
                try:
                    os.unlink(lock)
                except OSError:
                    pass
            break
        rows = _load(path, key, warn=False)
        if rows is not None and len(rows) >= size:
            return rows[:size]
        try:
            stale = time.time() - os.stat(lock).st_mtime > lock_timeout
        except OSError:                                      # released meanwhile: try again
            continue
        if stale:
            try:
                os.unlink(lock)
            except OSError:
                pass
            continue
        if time.monotonic() > deadline:                     # stop waiting: build a copy of our own
            _write(path, _build_rows(params, 0, size, progress), key)
            break
        time.sleep(0.05)
    rows = _load(path, key)
    if rows is None or len(rows) < size:    # pragma: no cover - only if the file is damaged as it is written
        raise RuntimeError(f"task bank {path}: could not build a valid bank")
    return rows[:size]


class TaskBank:
    """The first ``size`` ``random`` training tasks of a robot, from the on-disk cache (built if needed).

    Parameters
    ----------
    robot : Robot or RobotParams, optional
        Default: the prototype.
    size : int
        Number of training seeds (>= 1): :func:`training_seeds` ``(0 .. size-1)``.
    cache_dir : str or path-like, optional
        Folder of the cache file (see :func:`resolve_cache_dir` for the default).
    progress : bool
        Show a tqdm progress bar while building.
    lock_timeout : float
        [s] how long to wait for another process building the same file (see the module docstring).

    Attributes
    ----------
    rows : (size, len(COLUMNS)) float64 ndarray (read-only, memory-mapped)
    array : (size, len(COLUMNS)) float64 ndarray
        The same memory as a plain (read-only) ndarray, for the compiled reset and fast indexing.
    seeds : (size,) int64 ndarray
    path : pathlib.Path

    """

    def __init__(self, robot=None, size: int = DEFAULT_SIZE, cache_dir=None, *, progress: bool = True,
                 lock_timeout: float = 60.0):
        params = _params(robot)
        if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 1:
            raise InvalidInputError(f"size must be an integer >= 1, got {size!r}")
        if not (isinstance(lock_timeout, (int, float)) and lock_timeout > 0):
            raise InvalidInputError(f"lock_timeout must be a number of seconds > 0, got {lock_timeout!r}")
        self.params, self.size, self.cache_dir = params, int(size), cache_dir
        self.key = bank_key(params)
        self.path = resolve_cache_dir(cache_dir) / f"task-bank-{self.key}.npy"
        self.rows = _open(params, self.path, self.key, self.size, progress, float(lock_timeout))
        self.seeds = self.rows[:, 0].astype(np.int64)
        self.array = np.asarray(self.rows)          # the same memory without np.memmap's slower indexing
        self._tasks: dict = {}

    def __len__(self) -> int:
        return self.size

    def task(self, index: int) -> Task:
        """The task of row ``index`` (0 <= index < size), built once per bank."""
        task = self._tasks.get(index)
        if task is None:
            if not 0 <= index < self.size:
                raise InvalidInputError(f"index must be in [0, {self.size}), got {index!r}")
            task = _row_task(self.array[index])
            self._tasks[index] = task
        return task

    def task_for_seed(self, seed: int) -> Task | None:
        """The bank's task of ``seed``, or None when the bank does not hold it."""
        i = training_index(seed)
        return self.task(i) if 0 <= i < self.size else None

    def __getstate__(self):
        return {"params": self.params, "size": self.size, "cache_dir": self.cache_dir}

    def __setstate__(self, state):
        other = get_bank(state["params"], state["size"], state["cache_dir"])
        self.__dict__.update(other.__dict__)


def _params(robot) -> RobotParams:
    if robot is None:
        return RobotParams.prototype()
    if isinstance(robot, RobotParams):
        return robot
    if hasattr(robot, "params"):
        return robot.params
    raise InvalidInputError(f"robot must be a Robot or RobotParams, got {type(robot).__name__}")


def _row_task(row) -> Task:
    row = np.array(row, dtype=float)
    arrays = [row[2:5].copy(), row[5:8].copy(), row[8:11].copy()]
    for a in arrays:
        a.setflags(write=False)
    return Task("random", int(row[0]), float(row[1]), *arrays, int(row[11]), float(row[12]), float(row[13]))


def get_bank(robot=None, size: int = DEFAULT_SIZE, cache_dir=None, *, progress: bool = True) -> TaskBank:
    """The process-wide :class:`TaskBank` of these arguments (opened once, shared by every env)."""
    params = _params(robot)
    key = (params, int(size), str(resolve_cache_dir(cache_dir)))
    with _LOCK:
        bank = _BANKS.get(key)
        if bank is None:
            bank = _BANKS[key] = TaskBank(params, size, cache_dir, progress=progress)
    return bank


def main(argv=None) -> None:
    """``python -m pkm_env.task_bank [--size N] [--cache-dir DIR] [--preset NAME]``: build or check a bank."""
    ap = argparse.ArgumentParser(description="Build (or check) the cached bank of random training tasks.")
    ap.add_argument("--size", type=int, default=DEFAULT_SIZE, help="number of training seeds")
    ap.add_argument("--cache-dir", default=None, help=f"cache folder (default: ${CACHE_ENV} or the user cache)")
    ap.add_argument("--preset", default=None, help="robot preset name (default: the prototype)")
    args = ap.parse_args(argv)
    params = RobotParams.prototype() if args.preset is None else RobotParams.preset(args.preset)
    t0 = time.perf_counter()
    bank = TaskBank(params, args.size, args.cache_dir)
    print(f"{bank.path}: {bank.size} tasks, ready in {time.perf_counter() - t0:.2f} s")


if __name__ == "__main__":
    main()
