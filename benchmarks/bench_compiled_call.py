"""One observation through a shipped network: the packed compiled call against the unpacked one (same bits).

python benchmarks/bench_compiled_call.py [POLICY ...] [--n 20000] [--evict-mb 4]      (run by hand)

``policy.predict(obs)`` runs :func:`baselines._mlp_nb.policy_packed` on the three arrays of
:func:`baselines._mlp_nb.pack_policy`; before, it called :func:`baselines._mlp_nb.policy_one` with the 14
arrays and codes one by one, each checked and unboxed by numba's dispatcher per call. On the observations of
20 validation episodes (cycled to ``n`` calls), interleaved per observation so that both see the same load:
the wall time of ``policy_one(obs, *unpacked)``, of ``policy_packed(obs, *packed)`` and of the whole
``policy.predict(obs)``, median and mean in microseconds; and that the two calls give the same bits. With
``--evict-mb M``, also ``predict`` after writing M MB of other memory before each call, as an env step between
two calls does with its own data (the weights of a 256x256 network, ~260 kB, then come from further out).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from bench_onnx_latency import DEFAULT, _observations  # the sibling script's policies and observations

from baselines import _mlp_nb
from baselines.actors import _rule_actor


def bench(name: str, n: int, evict_mb: float = 0.0) -> dict:
    obs, policy = _observations(f"training/zoo/{name}")
    unpacked = tuple(policy.normalizer.float64_stats) + tuple(_rule_actor(policy.actors, policy.stacked)._one[2])
    packed_fn, packed = policy._single
    assert packed_fn is _mlp_nb.policy_packed
    same = all(np.array_equal(_mlp_nb.policy_one(o, *unpacked), packed_fn(o, *packed)) for o in obs)
    t = np.empty((3, n))
    for i in range(200):                                           # warm-up
        _mlp_nb.policy_one(obs[i % len(obs)], *unpacked)
        packed_fn(obs[i % len(obs)], *packed)
        policy.predict(obs[i % len(obs)])
    for i in range(n):
        o = obs[i % len(obs)]
        t0 = time.perf_counter()
        _mlp_nb.policy_one(o, *unpacked)
        t1 = time.perf_counter()
        packed_fn(o, *packed)
        t2 = time.perf_counter()
        policy.predict(o)
        t[:, i] = t1 - t0, t2 - t1, time.perf_counter() - t2
    keys = ("unpacked_call", "packed_call", "predict")
    out = {"policy": name, "calls": n, "same_bits": bool(same),
           **{k: {"median_us": float(np.median(r) * 1e6), "mean_us": float(r.mean() * 1e6)} for k, r in zip(keys, t)}}
    if evict_mb > 0:
        junk = np.zeros(int(evict_mb * 2**20) // 8)
        te = np.empty(n)
        for i in range(n):
            o = obs[i % len(obs)]
            junk += 1.0                                            # other data through the caches
            t0 = time.perf_counter()
            policy.predict(o)
            te[i] = time.perf_counter() - t0
        out["predict_after_evict"] = {"median_us": float(np.median(te) * 1e6), "mean_us": float(te.mean() * 1e6),
                                      "evict_mb": evict_mb}
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("policies", nargs="*", default=DEFAULT)
    ap.add_argument("--n", type=int, default=20_000)
    ap.add_argument("--evict-mb", type=float, default=0.0, help="also time predict after writing this many MB")
    args = ap.parse_args(argv)
    for name in args.policies:
        r = bench(name, args.n, args.evict_mb)
        print(f"{name}: unpacked call median {r['unpacked_call']['median_us']:.2f} us, packed call "
              f"{r['packed_call']['median_us']:.2f} us, predict {r['predict']['median_us']:.2f} us "
              f"(means {r['unpacked_call']['mean_us']:.2f} / {r['packed_call']['mean_us']:.2f} / "
              f"{r['predict']['mean_us']:.2f}); same bits: {r['same_bits']}"
              + (f"; predict after writing {args.evict_mb:g} MB: median {r['predict_after_evict']['median_us']:.2f} us"
                 if args.evict_mb > 0 else ""), flush=True)


if __name__ == "__main__":
    main()
