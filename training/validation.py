"""The periodic evaluation of a training run on the validation tasks (seeds 9000-...), shared by both trainers.

:class:`Evaluator` is what :func:`training.train.train` (behaviour cloning and its fine-tuning) and
:class:`training.rl_zoo.ValidationCallback` (PPO/SAC through rl-zoo3) call every ``eval_freq`` steps: it
writes ``validation.json`` and keeps the best policy so far in ``out/best``, whose ``meta.json`` has the
``validation`` result it was kept for and ``training_time_s``, the wall time from the evaluator's creation (the
start of the run) to that checkpoint.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

from baselines.normalization import ObsNormalizer
from baselines.policies import SavedPolicy, prepare_output_dir, save_policy

from .evaluate import evaluate_policy, suite_tasks

__all__ = ["Evaluator"]


class Evaluator:
    """Periodic evaluation on the validation tasks, keeping the best policy in ``out/best``."""

    def __init__(self, out: Path, env_kwargs: dict, n_tasks: int, meta: dict):
        self.out, self.env_kwargs, self.meta = out, {k: v for k, v in env_kwargs.items() if k != "task"}, meta
        self.tasks = suite_tasks("validation", n_tasks)
        self.best = -math.inf
        self.history = []
        self.members = []
        self.t_start = time.perf_counter()

    def __call__(self, model, normalizer: ObsNormalizer, step: int, logger=None) -> dict:
        """Evaluate ``model`` at training step ``step``, log to ``logger`` and return the ``random`` summary."""
        policy = SavedPolicy(model, normalizer, self.meta, self.out, self.members)
        res = evaluate_policy(policy, self.tasks, env_kwargs=self.env_kwargs)["summary"]["random"]
        res["step"] = int(step)
        self.history.append(res)
        if logger is not None:
            for k in ("success_rate", "feasible_rate", "mean_min_rigidity", "mean_peak_effort_ratio"):
                logger.record(f"validation/{k}", res[k])
        key = res["success_rate"] + 0.5 * res["mean_min_rigidity"]
        if key > self.best:
            self.best = key
            best = prepare_output_dir(self.out / "best", force=True)
            save_policy(model, normalizer, best, members=self.members,
                        meta=self.meta | {"validation": res, "training_time_s": time.perf_counter() - self.t_start})
        (self.out / "validation.json").write_text(json.dumps(self.history, indent=2) + "\n")
        return res
