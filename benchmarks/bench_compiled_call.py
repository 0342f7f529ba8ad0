"""One observation through a shipped network: the packed compiled call against the unpacked one and the earlier pass.

python benchmarks/bench_compiled_call.py [POLICY ...] [--n 20000] [--evict-mb 4]      (run by hand)

``policy.predict(obs)`` runs :func:`baselines._mlp_nb.policy_packed` on the three arrays of
:func:`baselines._mlp_nb.pack_policy`; before, it called :func:`baselines._mlp_nb.policy_one` with the 14
arrays and codes one by one, each checked and unboxed by numba's dispatcher per call. On the observations of
20 validation episodes (cycled to ``n`` calls), interleaved per observation so that both see the same load: the
wall time of ``policy_one(obs, *unpacked)``, of ``policy_packed(obs, *packed)``, of the whole
``policy.predict(obs)`` and of :func:`_stacked_packed` (the packed pass of stop 34: the members stacked into (K,
width) arrays layer by layer through ``_mlp_nb._layer``), median and mean in microseconds; and that the four
give the same bits. With ``--evict-mb M``, also ``predict`` after writing M MB of other memory before each call,
as an env step between two calls does with its own data (the weights of a 256x256 network, ~260 kB, then come
from further out).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from bench_onnx_latency import DEFAULT, _observations  # the sibling script's policies and observations
from numba import njit

from baselines import _mlp_nb
from baselines.actors import _rule_actor


@njit(cache=True)
def _stacked_packed(obs, weights, stats, layout):
    """The packed pass of stop 34: the K members stacked into (K, width) arrays, each layer allocating its
    output (:func:`baselines._mlp_nb._layer`), then clipped and averaged."""
    K, D, A = layout[0], layout[1], layout[4]
    W1, b1, W2, b2, W3, b3, low, high = _mlp_nb._unpacked(weights, layout)
    x = _mlp_nb._normalised(obs, stats[:D], stats[D:2 * D], stats[2 * D])
    h = np.empty((K, D), np.float32)
    for k in range(K):
        h[k] = x
    for W, b, act in ((W1, b1, layout[5]), (W2, b2, layout[6]), (W3, b3, layout[7])):
        h = _mlp_nb._layer(h, W, b.reshape((K, 1, b.shape[1])), act)
    out = np.zeros(A, np.float32)
    for k in range(K):
        for j in range(A):
            out[j] += min(max(h[k, j], low[j]), high[j])
    return out / np.float32(K)


def bench(name: str, n: int, evict_mb: float = 0.0) -> dict:
    obs, policy = _observations(f"training/zoo/{name}")
    unpacked = tuple(policy.normalizer.float64_stats) + tuple(_rule_actor(policy.actors, policy.stacked)._one[2])
    packed_fn, packed = policy._single
    assert packed_fn is _mlp_nb.policy_packed
    same = all(np.array_equal(_mlp_nb.policy_one(o, *unpacked), packed_fn(o, *packed))
               and np.array_equal(_stacked_packed(o, *packed), packed_fn(o, *packed))
               and np.array_equal(policy.predict(o)[0], packed_fn(o, *packed)) for o in obs)
    t = np.empty((4, n))
    for i in range(200):                                           # warm-up
        _mlp_nb.policy_one(obs[i % len(obs)], *unpacked)
        packed_fn(obs[i % len(obs)], *packed)
        policy.predict(obs[i % len(obs)])
        _stacked_packed(obs[i % len(obs)], *packed)
    for i in range(n):
        o = obs[i % len(obs)]
        t0 = time.perf_counter()
        _mlp_nb.policy_one(o, *unpacked)
        t1 = time.perf_counter()
        packed_fn(o, *packed)
        t2 = time.perf_counter()
        policy.predict(o)
        t3 = time.perf_counter()
        _stacked_packed(o, *packed)
        t[:, i] = t1 - t0, t2 - t1, t3 - t2, time.perf_counter() - t3
    keys = ("unpacked_call", "packed_call", "predict", "earlier_stacked_packed_call")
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
              f"{r['predict']['mean_us']:.2f}); the earlier stacked packed call "
              f"{r['earlier_stacked_packed_call']['median_us']:.2f} us (mean "
              f"{r['earlier_stacked_packed_call']['mean_us']:.2f}); same bits: {r['same_bits']}"
              + (f"; predict after writing {args.evict_mb:g} MB: median {r['predict_after_evict']['median_us']:.2f} us"
                 if args.evict_mb > 0 else ""), flush=True)


if __name__ == "__main__":
    main()
