"""Where an episode's task comes from: the env's task cache (the task bank, built tasks) and reset options.

Shared by the single env (:mod:`pkm_env.envs.redundant_3prrr`) and the vector env (:mod:`pkm_env.envs.vector`):
the checks of ``task_pool``, ``task_bank`` and ``task_sampling``, the training-seed draw that never reaches a
validation, held-out or test seed, the draw of a bank row under a ``task_sampling`` curriculum, the
:class:`TaskCache` and the task of a ``reset(options=...)`` (:func:`select_task`).
"""

from __future__ import annotations

import os

import numpy as np

from .. import start_search
from ..errors import InvalidInputError
from ..robot import Robot
from ..task_bank import COLUMNS, EXCLUDED_SEEDS, get_bank, training_seeds
from ..task_bank import DEFAULT_SIZE as DEFAULT_BANK_SIZE
from ..tasks import TASK_IDS, Task, make_task

__all__ = ["RESET_OPTIONS", "TaskCache", "draw_training_seed", "check_task_sampling", "sampled_rows", "check_pool",
           "check_bank", "select_task"]

#: keys of ``reset(options=...)`` (``start_zeta``, ``robot_seed``: the single env only)
RESET_OPTIONS = ("task", "task_seed", "start_zeta", "robot_seed")


def draw_training_seed(rng: np.random.Generator, pool: int | None = None) -> int:
    """A ``random``-task seed from ``rng``, never a held-out (10000-10099) or validation (9000-9099) seed.

    ``pool``: draw from the first ``pool`` such seeds (:func:`pkm_env.task_bank.training_seeds`) instead of
    from 2**31 of them.
    """
    excluded = sum(len(r) for r in EXCLUDED_SEEDS)
    return int(training_seeds(int(rng.integers(0, 2**31 - 1 - excluded if pool is None else pool))))


def check_task_sampling(task_sampling, task_pool, task_bank: int):
    """Validate ``task_sampling`` (None or ``{"bound_below": b, "share": s}``); returns None or ``(b, s)``.

    ``b`` in (0, 1]: a task is *hard* when its ``branch_bound`` (the SPEC section 5 bound on the minimum
    rigidity its start branch allows) is below ``b``; ``s`` in [0, 1]: the share of ``random`` draws that
    come from the hard tasks of the bank. Needs the task bank (``task_bank`` > 0) and no ``task_pool``.
    """
    if task_sampling is None:
        return None
    if not isinstance(task_sampling, dict) or set(task_sampling) != {"bound_below", "share"}:
        raise InvalidInputError("task_sampling must be None or a dict with exactly the keys 'bound_below' and "
                                f"'share', got {task_sampling!r}")
    b, s = task_sampling["bound_below"], task_sampling["share"]
    for key, v, ok, allowed in (("bound_below", b, lambda x: 0.0 < x <= 1.0, "(0, 1]"),
                                ("share", s, lambda x: 0.0 <= x <= 1.0, "[0, 1]")):
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not ok(float(v)):
            raise InvalidInputError(f"task_sampling[{key!r}] must be a number in {allowed}, got {v!r}")
    if task_pool is not None:
        raise InvalidInputError("task_sampling draws from the task bank: it cannot be combined with task_pool "
                                f"(got task_pool={task_pool!r})")
    if not task_bank:
        raise InvalidInputError("task_sampling needs the task bank (task_bank >= 1), got task_bank=0")
    return float(b), float(s)


def sampled_rows(u: np.ndarray, share: float, hard_rows: np.ndarray, n_rows: int) -> np.ndarray:
    """Bank rows (m,) int64 of the uniform draws ``u`` (m,) in [0, 1) under a ``task_sampling``.

    ``u < share``: the hard row ``hard_rows[int(u / share * len(hard_rows))]``; else the row
    ``int((u - share) / (1 - share) * n_rows)`` of all ``n_rows``: one draw per task, as without sampling.
    """
    u = np.asarray(u, dtype=np.float64)
    hard = u < share
    k = np.minimum((np.where(hard, u, 0.0) / (share if share > 0.0 else 1.0) * len(hard_rows)).astype(np.int64),
                   len(hard_rows) - 1)
    rest = np.minimum((np.where(hard, 0.0, u - share) / (1.0 - share if share < 1.0 else 1.0)
                       * n_rows).astype(np.int64), n_rows - 1)
    return np.where(hard, hard_rows[k], rest).astype(np.int64)


class TaskCache:
    """The env's task source: the task bank for ``random`` draws, and tasks built so far, by (id, seed).

    ``bank_size`` > 0: ``random`` draws come from the first ``bank_size`` training seeds of the on-disk
    :class:`pkm_env.task_bank.TaskBank` (opened, or built once, at the first draw); a seed outside it (a
    ``task_seed`` option, held-out seeds, a ``pool`` larger than the bank) is built by the fast start
    search (< 1 ms) and kept (up to ``size`` of them). ``bank_size == 0``: no bank, every seed built so.
    Without the compiled search (no numba, or ``PKM_ENV_BACKEND=numpy``: ~0.1 s per task) the bank is not
    built in one batch: the same seeds are drawn the same way and each task is built at its first draw.
    """

    def __init__(self, robot: Robot, size: int, bank_size: int = DEFAULT_BANK_SIZE, bank_dir=None, sampling=None):
        self.robot, self.size, self.tasks = robot, size, {}
        self.bank_size, self.bank_dir, self._bank = bank_size, bank_dir, None
        self.lazy = bool(bank_size) and start_search.BACKEND != "numba"
        if self.lazy:
            self.size = max(size, bank_size)
        if sampling is not None and self.lazy:
            raise InvalidInputError("task_sampling needs the compiled task bank (numba, the 'fast' extra; "
                                    "PKM_ENV_BACKEND=numpy builds the tasks one at a time)")
        self.sampling, self._hard_rows = sampling, None

    @property
    def hard_rows(self) -> np.ndarray:
        """(h,) int64 bank rows whose ``branch_bound`` is below ``task_sampling["bound_below"]``."""
        if self._hard_rows is None:
            bound = np.asarray(self.bank.array[:, COLUMNS.index("branch_bound")])
            rows = np.flatnonzero(bound < self.sampling[0]).astype(np.int64)
            if rows.size == 0:
                raise InvalidInputError(f"task_sampling: no task of the bank ({self.bank_size} seeds) has a "
                                        f"branch_bound below bound_below={self.sampling[0]}; raise it")
            self._hard_rows = rows
        return self._hard_rows

    def draw_rows(self, u: np.ndarray) -> np.ndarray:
        """Bank rows (m,) int64 of the uniform draws ``u`` (m,) under the ``task_sampling``."""
        return sampled_rows(u, self.sampling[1], self.hard_rows, self.bank_size)

    @property
    def bank(self):
        """The :class:`~pkm_env.task_bank.TaskBank` (None when ``bank_size == 0`` or built lazily)."""
        if self._bank is None and self.bank_size and not self.lazy:
            self._bank = get_bank(self.robot.params, self.bank_size, self.bank_dir)
        return self._bank

    def draw(self, rng: np.random.Generator, pool: int | None = None) -> Task:
        """A ``random`` training task drawn with ``rng`` (from the first ``pool`` training seeds if given)."""
        if not self.bank_size:
            return self.get("random", draw_training_seed(rng, pool))
        if self.sampling is not None:          # the vector env maps the same draws (vector.UniformStreams.take)
            return self.bank.task(int(self.draw_rows(np.array([rng.random()]))[0]))
        # uniform; 3x cheaper than integers (the vector env draws the same: vector.UniformStreams.take_rows)
        i = int(rng.random() * (self.bank_size if pool is None else pool))
        if i < self.bank_size and not self.lazy:
            return self.bank.task(i)
        return self.get("random", int(training_seeds(i)))

    def get(self, task_id: str, seed) -> Task:
        """The task, built once (a ``random`` one from the bank when it holds the seed)."""
        if task_id == "random" and self.bank_size and seed is not None and not self.lazy:
            task = self.bank.task_for_seed(seed)
            if task is not None:
                return task
        key = (task_id, seed)
        task = self.tasks.get(key)
        if task is None:
            task = make_task(task_id, seed=seed, robot=self.robot)
            if len(self.tasks) < self.size:
                self.tasks[key] = task
        return task


def check_pool(task_pool):
    """Validate ``task_pool`` (None or an int >= 1)."""
    if task_pool is not None and not (isinstance(task_pool, (int, np.integer)) and not isinstance(task_pool, bool)
                                      and task_pool >= 1):
        raise InvalidInputError(f"task_pool must be None or an integer >= 1, got {task_pool!r}")
    return None if task_pool is None else int(task_pool)


def check_bank(task_bank, task_bank_dir):
    """Validate ``task_bank`` (an int >= 0) and ``task_bank_dir`` (None or a path)."""
    if isinstance(task_bank, bool) or not isinstance(task_bank, (int, np.integer)) or task_bank < 0:
        raise InvalidInputError(f"task_bank must be an integer >= 0 (0: no bank), got {task_bank!r}")
    if task_bank_dir is not None and not isinstance(task_bank_dir, (str, os.PathLike)):
        raise InvalidInputError(f"task_bank_dir must be None or a folder path, got {task_bank_dir!r}")
    return int(task_bank), task_bank_dir


def select_task(spec, options, rng: np.random.Generator, cache: TaskCache, pool: int | None = None) -> Task:
    """The task of an episode from the constructor's ``task`` and ``reset(options=...)``."""
    options = {} if options is None else dict(options)
    unknown = set(options) - set(RESET_OPTIONS)
    if unknown:
        raise InvalidInputError(f"reset options: unknown key(s) {sorted(unknown)}; valid: "
                                f"{', '.join(map(repr, RESET_OPTIONS))}")
    seed = options.get("task_seed")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
        raise InvalidInputError(f"reset options: task_seed must be an integer >= 0, got {seed!r}")
    spec = options.get("task", spec)
    if isinstance(spec, Task):
        return spec
    if spec not in TASK_IDS:
        raise InvalidInputError(f"task: unknown task id {spec!r}; valid: {', '.join(TASK_IDS)} or a Task")
    if spec == "random":
        seed = options.get("task_seed")
        return cache.draw(rng, pool) if seed is None else cache.get("random", seed)
    return cache.get(spec, None)
