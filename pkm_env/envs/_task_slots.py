"""The task of each env of a :class:`pkm_env.envs._core.Core`: a task-bank row or a ``Task`` object.

A reset from the task bank (``Core.reset_rows``) records only the row index; the
:class:`~pkm_env.tasks.Task` is built (once per bank row, by :meth:`pkm_env.task_bank.TaskBank.task`)
when someone asks for it (``env.task``, the exact scores, the renderer, ``get_state``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["TaskSlots"]


class TaskSlots:
    """``n`` task slots; ``slots[i]`` is env i's :class:`~pkm_env.tasks.Task` (or None before a reset).

    Parameters
    ----------
    n : int
        Number of envs.

    """

    def __init__(self, n: int):
        self.row = np.full(n, -1, dtype=np.int64)   # bank row of env i, -1: the Task in self.objects[i]
        self.objects = [None] * n
        self.bank = None

    def __len__(self) -> int:
        return len(self.objects)

    def __getitem__(self, i):
        r = self.row[i]
        return self.bank.task(int(r)) if r >= 0 else self.objects[i]

    def __setitem__(self, i, task) -> None:
        self.row[i] = -1
        self.objects[i] = task

    def __iter__(self):
        return (self[i] for i in range(len(self)))

    def set_rows(self, idx: np.ndarray, rows: np.ndarray, bank) -> None:
        """Envs ``idx`` (m,) int now hold the tasks of the rows ``rows`` (m,) int of ``bank`` (a TaskBank)."""
        self.bank = bank
        self.row[idx] = rows

    def task_ids(self) -> np.ndarray:
        """(n,) object array of the task ids (``"random"`` for a bank row, without building its Task)."""
        out = np.full(len(self), "random", dtype=object)
        for i in np.flatnonzero(self.row < 0):
            t = self.objects[i]
            out[i] = None if t is None else t.task_id
        return out
