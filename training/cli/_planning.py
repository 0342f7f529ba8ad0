"""Shared pieces of ``pkm evaluate`` and ``pkm plan``: task options, the no-overwrite rule, the npz."""

from __future__ import annotations

import json
import os

import numpy as np

from pkm_env.errors import InvalidInputError
from pkm_env.tasks import TASK_IDS


def add_task_options(parser) -> None:
    """``--task`` and ``--seed``."""
    parser.add_argument("--task", required=True, help=f"task id: {', '.join(TASK_IDS)}")
    parser.add_argument("--seed", type=int, default=None, help="seed of a 'random' task (required for it)")


def add_option_argument(parser) -> None:
    """``--option KEY=VALUE`` (repeatable): a planner option, e.g. ``--option gain=5``."""
    parser.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                        help="planner option (repeatable), e.g. --option gain=5 for ikr")


def parse_options(items) -> dict:
    """``["gain=5", "keep_stroke=false"]`` -> ``{"gain": 5.0, "keep_stroke": False}`` (ints stay ints)."""
    out = {}
    for item in items:
        if "=" not in item:
            raise InvalidInputError(f"--option expects KEY=VALUE, got {item!r}")
        key, value = item.split("=", 1)
        low = value.strip().lower()
        if low in ("true", "false"):
            out[key.strip()] = low == "true"
            continue
        try:
            out[key.strip()] = int(value)
        except ValueError:
            try:
                out[key.strip()] = float(value)
            except ValueError:
                raise InvalidInputError(f"--option {key}: expected a number or true/false, got {value!r}") from None
    return out


def check_writable(path, force: bool, what: str) -> None:
    """Refuse to overwrite an existing file unless ``force``."""
    if path and os.path.exists(path) and not force:
        raise InvalidInputError(f"{what} {path!r} exists; pass --force to overwrite it")


def save_plan_npz(path, task, plan) -> None:
    """Write ``t, zeta, zetadot, zetaddot`` and the task's ``X, Xdot, Xddot`` at the same ``t`` (exact name)."""
    X, Xd, Xdd = task.pose(plan.t)
    meta = {"planner": plan.planner, "task": task.as_dict(), "settings": plan.settings,
            "planning_time_s": plan.planning_time_s, "success": plan.success, "message": plan.message}
    with open(path, "wb") as fh:
        np.savez(fh, t=plan.t, zeta=plan.zeta, zetadot=plan.zetadot, zetaddot=plan.zetaddot, X=X, Xdot=Xd,
                 Xddot=Xdd, meta=np.array(json.dumps(meta, default=float)))
