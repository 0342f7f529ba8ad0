"""Latency per step of one observation: onnxruntime on the exported file against the project's compiled pass.

python benchmarks/bench_onnx_latency.py [POLICY ...] [--n 20000] [--json OUT]      (run by hand)

For each shipped policy (default: the best single network, ``training.BEST_NETWORK``, and the
ensemble ``ensemble-accel-optimal-horizon``), :func:`baselines.onnx_export.export_onnx` writes a temporary ``.onnx``;
then, on the observations of 20 validation episodes of the policy itself (cycled to ``n`` calls), the wall time of
one call with one observation (1, D) is measured in onnxruntime (one intra-op thread, CPU provider) and in the
project's ``policy.predict(obs)`` (the compiled numba pass of :mod:`baselines._mlp_nb` that the env rollouts use),
interleaved per observation so that both see the same load. Prints median, p99 and mean in microseconds.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from baselines.numpy_policy import load_numpy_policy
from baselines.onnx_export import export_onnx
from baselines.rollout import run_episode
from training import BEST_NETWORK
from training.evaluate import make_eval_env, policy_env_kwargs

DEFAULT = [BEST_NETWORK, "ensemble-accel-optimal-horizon"]


def _observations(folder, episodes=20):
    policy = load_numpy_policy(folder)
    env = make_eval_env(policy_env_kwargs(folder) | {"episode_scores": None})
    obs = np.concatenate([run_episode(env, policy, "random", s).observations for s in range(9000, 9000 + episodes)])
    env.close()
    return obs.astype(np.float32), policy


def bench(name: str, n: int) -> dict:
    import onnxruntime as ort

    folder = f"training/zoo/{name}"
    obs, policy = _observations(folder)
    with tempfile.TemporaryDirectory() as tmp:
        path = export_onnx(folder, Path(tmp) / f"{name}.onnx")
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = opts.inter_op_num_threads = 1
        session = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
    t_ort, t_np = np.empty(n), np.empty(n)
    for i in range(200):                                          # warm-up (compilation, allocations)
        session.run(["action"], {"observation": obs[i:i + 1]})
        policy.predict(obs[i])
    for i in range(n):
        o = obs[i % len(obs)]
        t0 = time.perf_counter()
        session.run(["action"], {"observation": o[None]})
        t1 = time.perf_counter()
        policy.predict(o)
        t_np[i] = time.perf_counter() - t1
        t_ort[i] = t1 - t0

    def stats(t):
        return {"median_us": float(np.median(t) * 1e6), "p99_us": float(np.percentile(t, 99) * 1e6),
                "mean_us": float(t.mean() * 1e6)}

    return {"policy": name, "calls": n, "onnxruntime": stats(t_ort), "compiled": stats(t_np),
            "onnxruntime_version": ort.__version__}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("policies", nargs="*", default=DEFAULT)
    ap.add_argument("--n", type=int, default=20_000)
    ap.add_argument("--json", type=Path, default=None, help="write the figures here (kept if it exists)")
    args = ap.parse_args(argv)
    rows = []
    for name in args.policies:
        row = bench(name, args.n)
        rows.append(row)
        o, c = row["onnxruntime"], row["compiled"]
        print(f"{name}: onnxruntime median {o['median_us']:.1f} us (p99 {o['p99_us']:.1f}, mean {o['mean_us']:.1f}); "
              f"compiled pass median {c['median_us']:.1f} us (p99 {c['p99_us']:.1f}, mean {c['mean_us']:.1f})",
              flush=True)
    if args.json is not None:
        if args.json.exists():
            raise SystemExit(f"{args.json} exists; not overwritten")
        args.json.write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
