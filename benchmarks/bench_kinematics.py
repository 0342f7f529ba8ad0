"""Inverse dynamics throughput: one batched call on a 1000-sample trajectory against a per-sample loop.

Run by hand: ``python benchmarks/bench_kinematics.py [--samples 1000] [--repeat 50]``. Pin one core with
``taskset -c 0`` to measure "one core". Prints samples/s of both and their ratio (targets: >= 200,000
samples/s batched and >= 50x the loop).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import pkm_env


def trajectory(n: int):
    """A 1.5 s rotate-singular-like quintic with a moving zeta, sampled at n points."""
    t = np.linspace(0.0, 1.5, n)
    s = t / 1.5
    q, qd, qdd = pkm_env.tasks.quintic(s)
    qd, qdd = qd / 1.5, qdd / 1.5**2
    X0, X1 = np.array([0.0, 0.0, np.deg2rad(-20)]), np.array([0.0, 0.0, np.deg2rad(-60)])
    z0, z1 = np.array([0.0, 0.05, -0.05]), np.array([0.1, -0.05, 0.05])
    c = lambda a, b, f: a + f[:, None] * (b - a) if a is not None else f[:, None] * b  # noqa: E731
    return (c(X0, X1, q), c(None, X1 - X0, qd), c(None, X1 - X0, qdd),
            c(z0, z1, q), c(None, z1 - z0, qd), c(None, z1 - z0, qdd))


def best_time(fn, repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--samples", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=50)
    args = ap.parse_args()
    robot = pkm_env.Robot()
    args_traj = trajectory(args.samples)
    batched = best_time(lambda: robot.inverse_dynamics(*args_traj), args.repeat)
    rows = list(zip(*args_traj))
    loop = best_time(lambda: [robot.inverse_dynamics(*r) for r in rows], max(3, args.repeat // 10))
    rig = best_time(lambda: robot.rigidity(args_traj[0], args_traj[3]), args.repeat)
    n = args.samples
    print(f"inverse dynamics, {n} samples")
    print(f"  batched: {batched * 1e3:8.3f} ms  -> {n / batched:12,.0f} samples/s")
    print(f"  loop:    {loop * 1e3:8.3f} ms  -> {n / loop:12,.0f} samples/s")
    print(f"  ratio batched/loop: {loop / batched:.0f}x")
    print(f"rigidity (SVD), batched: {n / rig:12,.0f} samples/s")


if __name__ == "__main__":
    main()
