"""The int16 pass against the float32 pass of one network, in episodes (run by hand, never a test).

    python benchmarks/bench_weight_formats.py [FOLDER] [--n 200] [--json OUT]

``FOLDER`` (default ``training/zoo/BEST_NETWORK``) holds a network shipped with int16 weights
(``python -m training.ship ... --int16``). Its compiled pass for one observation reads the int16 steps
(:func:`baselines._mlp_nb.policy_packed_int16`); the float32 pass (:func:`baselines._mlp_nb.policy_packed`) runs
the very same weights (their float32 values). On the first ``n`` validation tasks, the two passes alternate task by
task (which goes first alternates too), each through :func:`training.evaluate.evaluate_task` in the network's env:
the median over the tasks of ``predict``'s time per step and per task, of each, and how many tasks end with the
same success and the same min rigidity to 1e-6 (the two passes agree to float32 round-off, so the episodes agree
but for a few). Run on a quiet machine (``taskset -c 1``); the first task of each is left out (compilation).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from baselines.actors import compiled_single_call
from baselines.numpy_policy import load_numpy_policy
from training import BEST_NETWORK
from training.evaluate import evaluate_task, make_eval_env, policy_env_kwargs, suite_tasks


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", nargs="?", default=f"training/zoo/{BEST_NETWORK}")
    ap.add_argument("--n", type=int, default=200, help="validation tasks (1 to 1000)")
    ap.add_argument("--json", type=Path, default=None, help="write the summary and rows here (kept if it exists)")
    args = ap.parse_args(argv)
    if not 2 <= args.n <= 1000:
        raise SystemExit(f"--n must be in [2, 1000], got {args.n}")
    if args.json is not None and args.json.exists():
        raise SystemExit(f"{args.json} exists; not overwritten")
    policy = load_numpy_policy(args.folder)
    if policy.meta.get("weight_format") != "int16-rows":
        raise SystemExit(f"{args.folder}: not a network shipped with int16 weights (meta.json weight_format)")
    passes = {"int16": policy._single, "float32": compiled_single_call(policy.actors, policy.stacked,
                                                                        policy.normalizer)}
    env = make_eval_env(policy_env_kwargs(args.folder))
    rows = []
    for i, (task_id, seed) in enumerate(suite_tasks("validation", args.n)):
        row = {"seed": seed}
        for name in ("int16", "float32") if i % 2 == 0 else ("float32", "int16"):
            policy._single = passes[name]
            e = evaluate_task(env, policy, task_id, seed)
            row[name] = {"per_step_s": e["inference_time_per_step_s"], "per_task_s": e["inference_time_s"],
                         "success": bool(e["success"]), "min_rigidity": float(e["min_rigidity"])}
        rows.append(row)
    env.close()
    timed = rows[1:]
    summary = {"folder": str(args.folder), "n": len(rows), "timed": len(timed)}
    for name in ("int16", "float32"):
        summary[f"{name}_median_per_step_us"] = float(np.median([r[name]["per_step_s"] for r in timed]) * 1e6)
        summary[f"{name}_median_per_task_ms"] = float(np.median([r[name]["per_task_s"] for r in timed]) * 1e3)
    summary["per_step_change"] = summary["int16_median_per_step_us"] / summary["float32_median_per_step_us"] - 1
    summary["same_outcome"] = sum(r["int16"]["success"] == r["float32"]["success"]
                                  and bool(np.isclose(r["int16"]["min_rigidity"], r["float32"]["min_rigidity"],
                                                      rtol=0.0, atol=1e-6, equal_nan=True)) for r in rows)
    print(json.dumps(summary, indent=1))
    if args.json is not None:
        args.json.write_text(json.dumps({"summary": summary, "rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
