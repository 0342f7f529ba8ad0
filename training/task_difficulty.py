"""Where a policy fails on its training distribution: success by the tasks' ``branch_bound``, training tasks only.

``python -m training.task_difficulty training/zoo/ppo-accel-minrig [--n 400] [--seed 0]``

Draws ``n`` distinct tasks of the task bank (training seeds: never a validation or held-out seed) with
``seed``, runs the policy on each (:func:`training.evaluate.evaluate_policy`: in the env settings of its
``meta.json``) and prints, per bin of ``branch_bound`` (the SPEC section 5 bound on the minimum rigidity
the start branch allows: low = a path that passes near a type II singularity whatever the zeta do), the
number of tasks, the success rate and the mean minimum rigidity. Used to choose ``task_sampling``
(``docs/environment.md``) from training data, so that the held-out tasks stay unseen.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from pkm_env.errors import InvalidInputError
from pkm_env.task_bank import COLUMNS, get_bank
from training.evaluate import evaluate_policy, resolve_policy, summarise

__all__ = ["BINS", "training_sample", "difficulty_table", "main"]

#: bin edges of ``branch_bound`` [1]
BINS = (0.0, 0.45, 0.55, 0.65, 0.8, np.inf)


def training_sample(n: int, seed: int, bank=None):
    """``n`` distinct bank tasks drawn with ``seed``: ``(seeds (n,) int, branch_bound (n,) float)``."""
    bank = get_bank(progress=False) if bank is None else bank
    if not (isinstance(n, int) and 1 <= n <= len(bank)):
        raise InvalidInputError(f"n must be an integer in [1, {len(bank)}] (the bank's size), got {n!r}")
    rows = np.random.default_rng(seed).choice(len(bank), n, replace=False)
    bound = np.asarray(bank.array[:, COLUMNS.index("branch_bound")])[rows]
    return np.asarray(bank.seeds)[rows].astype(int), bound


def difficulty_table(entries: list, bound: np.ndarray, bins=BINS) -> list:
    """Rows ``{"bin": [lo, hi], "n", "success_rate", "mean_min_rigidity"}`` of evaluation ``entries``.

    ``entries``: :func:`training.evaluate.evaluate_task` dicts (at least ``success``, ``terminated`` and
    ``min_rigidity``) in the order of ``bound`` (n,); each bin is aggregated by
    :func:`training.evaluate.summarise`, so a terminated episode's minimum rigidity counts as 0 as in
    every evaluation summary. Empty bins are kept with ``n`` 0 and NaN rates.
    """
    if len(entries) != len(bound):
        raise InvalidInputError(f"entries ({len(entries)}) and bound ({len(bound)}) must have the same length")
    rows = []
    for lo, hi in zip(bins[:-1], bins[1:]):
        inside = [{**e, "task_id": "random"} for e, b in zip(entries, bound) if lo <= b < hi]
        s = summarise(inside)["random"] if inside else {"success_rate": float("nan"),
                                                        "mean_min_rigidity": float("nan")}
        rows.append({"bin": [float(lo), float(hi)], "n": len(inside), "success_rate": s["success_rate"],
                     "mean_min_rigidity": s["mean_min_rigidity"]})
    return rows


def main(argv: list[str] | None = None) -> int:
    """Command line: print the table (and write it as JSON with ``--out``)."""
    parser = argparse.ArgumentParser(prog="python -m training.task_difficulty", description=__doc__.splitlines()[0])
    parser.add_argument("policy", help="saved policy folder or planner name (as for training.evaluate)")
    parser.add_argument("--n", type=int, default=400, help="training tasks (default 400)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the task sample (default 0)")
    parser.add_argument("--out", default=None, help="also write the rows and per-task results as JSON here "
                        "(an existing file is never replaced)")
    args = parser.parse_args(argv)
    try:
        seeds, bound = training_sample(args.n, args.seed)
        result = evaluate_policy(resolve_policy(args.policy), [("random", int(s)) for s in seeds], progress=True)
    except ValueError as exc:
        print(f"python -m training.task_difficulty: error: {exc}", file=sys.stderr)
        return 2
    rows = difficulty_table(result["tasks"], bound)
    print(f"{args.policy}: {args.n} training tasks (seed {args.seed})")
    print("branch_bound bin   tasks  success  mean min rigidity")
    for r in rows:
        lo, hi = r["bin"]
        print(f"[{lo:.2f}, {hi:.2f})      {r['n']:5d}  {r['success_rate']:7.2f}  {r['mean_min_rigidity']:.3f}")
    s = result["summary"]["random"]
    print(f"all                {args.n:5d}  {s['success_rate']:7.2f}  {s['mean_min_rigidity']:.3f}")
    if args.out:
        tasks = [{"seed": int(seed), "branch_bound": float(b), "success": bool(e["success"]),
                  "terminated": bool(e["terminated"]), "min_rigidity": float(e["min_rigidity"])}
                 for seed, b, e in zip(seeds, bound, result["tasks"])]
        command = "python -m training.task_difficulty " + " ".join(argv if argv is not None else sys.argv[1:])
        with open(args.out, "x") as f:          # never overwrites
            json.dump({"policy": args.policy, "n": args.n, "seed": args.seed, "command": command, "rows": rows,
                       "summary": s, "tasks": tasks}, f, indent=1)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
