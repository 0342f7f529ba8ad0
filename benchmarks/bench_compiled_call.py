"""One observation through a shipped network: the packed compiled call against the unpacked one, the earlier pass
and the int16 pass.

python benchmarks/bench_compiled_call.py [POLICY ...] [--n 20000] [--evict-mb 4]      (run by hand)

``policy.predict(obs)`` runs :func:`baselines._mlp_nb.policy_packed` on the three arrays of
:func:`baselines._mlp_nb.pack_policy` (a network shipped with ``--int16``: :func:`baselines._mlp_nb.policy_packed_int16`
on the four of :func:`baselines._mlp_nb.pack_policy_int16`); before, it called :func:`baselines._mlp_nb.policy_one`
with the 14 arrays and codes one by one, each checked and unboxed by numba's dispatcher per call. On the
observations of 20 validation episodes (cycled to ``n`` calls), interleaved per observation so that all see the
same load: the wall time of ``policy_one(obs, *unpacked)``, of ``policy_packed(obs, *packed)``, of
``policy_packed_int16`` (on the network's int16 steps; for a float32 network on its weights rounded to them, for
the timing only), of the whole ``policy.predict(obs)`` and of :func:`_stacked_packed` (the packed pass of stop 34:
the members stacked into (K, width) arrays layer by layer through ``_mlp_nb._layer``), median and mean in
microseconds; and that the float32 passes give the same bits. With ``--evict-mb M``, also the float32 and int16
packed calls and ``predict`` after writing M MB of other memory before each call, as an env step between two calls
does with its own data (the weights of a 256x256 network, ~260 kB in float32, then come from further out).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from bench_onnx_latency import DEFAULT, _observations  # the sibling script's policies and observations
from numba import njit

from baselines import _mlp_nb
from baselines.actors import _rule_actor
from baselines.int16_weights import quantize_rows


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


def _int16_pack(packed):
    """:func:`baselines._mlp_nb.pack_policy_int16`'s arrays for ``packed`` (its weights rounded if off the grid)."""
    weights, stats, layout = packed
    try:
        return _mlp_nb.pack_policy_int16(weights, stats, layout)
    except ValueError:                              # a float32 network: round a copy to time the int16 pass
        w = weights.copy()
        for W in _mlp_nb._unpacked(w, layout)[0:6:2]:            # W1, W2, W3: views of the copy
            Q, s = quantize_rows(W)
            W[...] = Q.astype(np.float32) * s[..., None]
        return _mlp_nb.pack_policy_int16(w, stats, layout)


def bench(name: str, n: int, evict_mb: float = 0.0) -> dict:
    obs, policy = _observations(f"training/zoo/{name}")
    actor = _rule_actor(policy.actors, policy.stacked)
    unpacked = tuple(policy.normalizer.float64_stats) + tuple(actor._one[2])
    packed_fn, packed = _mlp_nb.policy_packed, _mlp_nb.pack_policy(*policy.normalizer.float64_stats, *actor._one[2])
    int16_fn, int16 = _mlp_nb.policy_packed_int16, _int16_pack(packed)
    assert policy._single[0] in (packed_fn, int16_fn)
    same = all(np.array_equal(_mlp_nb.policy_one(o, *unpacked), packed_fn(o, *packed))
               and np.array_equal(_stacked_packed(o, *packed), packed_fn(o, *packed))
               and np.array_equal(policy.predict(o)[0], policy._single[0](o, *policy._single[1])) for o in obs)
    calls = (("unpacked_call", lambda o: _mlp_nb.policy_one(o, *unpacked)),
             ("packed_call", lambda o: packed_fn(o, *packed)),
             ("int16_packed_call", lambda o: int16_fn(o, *int16)),
             ("predict", lambda o: policy.predict(o)),
             ("earlier_stacked_packed_call", lambda o: _stacked_packed(o, *packed)))
    for i in range(200):                                           # warm-up
        for _, call in calls:
            call(obs[i % len(obs)])
    t = np.empty((len(calls), n))
    for i in range(n):
        o = obs[i % len(obs)]
        for k, (_, call) in enumerate(calls):
            t0 = time.perf_counter()
            call(o)
            t[k, i] = time.perf_counter() - t0
    out = {"policy": name, "calls": n, "same_bits": bool(same), "weight_format": policy.meta.get("weight_format",
                                                                                               "float32"),
           **{k: {"median_us": float(np.median(r) * 1e6), "mean_us": float(r.mean() * 1e6)}
              for (k, _), r in zip(calls, t)}}
    if evict_mb > 0:
        junk = np.zeros(int(evict_mb * 2**20) // 8)
        evicted = [c for c in calls if c[0] in ("packed_call", "int16_packed_call", "predict")]
        te = np.empty((len(evicted), n))
        for i in range(n):
            o = obs[i % len(obs)]
            for k, (_, call) in enumerate(evicted):
                junk += 1.0                                        # other data through the caches
                t0 = time.perf_counter()
                call(o)
                te[k, i] = time.perf_counter() - t0
        for (k, _), r in zip(evicted, te):
            out[f"{k}_after_evict"] = {"median_us": float(np.median(r) * 1e6), "mean_us": float(r.mean() * 1e6),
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
        keys = ("unpacked_call", "packed_call", "int16_packed_call", "predict", "earlier_stacked_packed_call")
        line = ", ".join(f"{k.replace('_', ' ')} {r[k]['median_us']:.2f} us" for k in keys)
        evicted = ", ".join(f"{k.removesuffix('_after_evict').replace('_', ' ')} {v['median_us']:.2f} us"
                            for k, v in r.items() if k.endswith("_after_evict"))
        print(f"{name} ({r['weight_format']}): medians {line}; same bits: {r['same_bits']}"
              + (f"; after writing {args.evict_mb:g} MB: {evicted}" if evicted else ""), flush=True)

if __name__ == "__main__":
    main()
