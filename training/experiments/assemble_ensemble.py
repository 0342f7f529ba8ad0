"""Assemble single-model policy folders (e.g. shielded-PPO fine-tuned members) into one ensemble folder.

``python -m training.experiments.assemble_ensemble runs/sppo-e/m0 runs/sppo-e/m1 ... --out runs/sppo-e/ensemble``

The first folder's observation normaliser is used (all must have the same one); the policy acts with
the mean of the members' deterministic actions (:func:`baselines.policies.save_policy` ``members``).
``meta.json`` records every member's command and algorithm and the summed training time (None when a member
does not record its own); each member's validation history (its ``validation.json``,
:func:`training.learning_curve.find_history`) is copied as ``validation_member<i>.json``, from which
``python -m training.ship`` plots ``learning_curve_member<i>.png``.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

import numpy as np

from baselines.errors import CheckpointError, require
from baselines.policies import load_policy, prepare_output_dir, save_policy

from ..learning_curve import find_history

__all__ = ["main"]


def _summed(metas: list, key: str) -> float | None:
    """The sum of the members' ``key`` (seconds), or None if a member does not record it (not 0: unknown)."""
    values = [m.get(key) for m in metas]
    return None if any(v is None for v in values) else float(sum(float(v) for v in values))


def main(argv: list[str] | None = None) -> int:
    """Command line of the module."""
    p = argparse.ArgumentParser(prog="python -m training.experiments.assemble_ensemble",
                                description=__doc__.splitlines()[0])
    p.add_argument("members", nargs="+", help="single-model policy folders")
    p.add_argument("--out", required=True)
    p.add_argument("--force", action="store_true")
    args = p.parse_args(argv)
    torch = require("torch", "train")
    torch.set_num_threads(1)
    policies = [load_policy(m) for m in args.members]
    n0 = policies[0].normalizer
    for pol in policies[1:]:
        if pol.members or not (np.array_equal(pol.normalizer.mean, n0.mean) and np.array_equal(pol.normalizer.var,
                                                                                                n0.var)):
            raise CheckpointError(f"{pol.path}: not a single model with the first member's observation normaliser")
    metas = [pol.meta for pol in policies]
    command = ("python -m training.experiments.assemble_ensemble "
               + " ".join(argv if argv is not None else sys.argv[1:]))
    meta = {"name": Path(args.out).name, "algo": f"{metas[0].get('algo', '?')}-ensemble{len(policies)}",
            "env_id": metas[0].get("env_id"), "env_kwargs": metas[0].get("env_kwargs", {"task": "random"}),
            "seed": [m.get("seed") for m in metas], "command": command,
            "member_commands": [m.get("command", "") for m in metas],
            "member_algos": [m.get("algo") for m in metas], "members_from": [str(m) for m in args.members],
            "training_time_s": _summed(metas, "training_time_s"),
            "evaluation_time_s": _summed(metas, "evaluation_time_s")}
    out = prepare_output_dir(args.out, force=args.force)
    save_policy(policies[0].model, n0, out, meta=meta, members=[pol.model for pol in policies[1:]])
    for i, member in enumerate(args.members):            # each member's learning curve, next to the ensemble
        history = find_history(member)
        if history is not None:
            shutil.copy2(history, out / f"validation_member{i}.json")
    print(f"ensemble of {len(policies)} written to {out}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
