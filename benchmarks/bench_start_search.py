"""The compiled start search of random tasks against the reference grid search: agreement and time per task.

    taskset -c 1 python benchmarks/bench_start_search.py      (run by hand, never as a test)

On the 210 seeds of ``tests/pkm_env/test_start_search.py`` (110 training seeds and the 100 held-out ones):
how many tasks choose the same branch, the largest difference of ``start_zeta`` [m] and of the two branch
bounds, and the CPU time per task of ``start_search.random_task`` (after one warm-up call: numba's cache
load is not timed) and of ``tasks.reference_random_task``. Issue 12's target: <= 1 ms per task.
"""

import time

import numpy as np

from pkm_env import start_search, tasks
from pkm_env.params import RobotParams


def main() -> dict:
    params = RobotParams.prototype()
    seeds = list(range(110)) + list(tasks.HELDOUT_SEEDS)
    start_search.random_task(params, 0)                       # warm-up
    same_branch, dz, db, t_fast, t_ref = 0, 0.0, 0.0, 0.0, 0.0
    for seed in seeds:
        t0 = time.process_time()
        fast = start_search.random_task(params, seed)
        t1 = time.process_time()
        ref = tasks.reference_random_task(params, seed)
        t2 = time.process_time()
        t_fast, t_ref = t_fast + t1 - t0, t_ref + t2 - t1
        same_branch += int(fast.branch_sign == ref.branch_sign)
        dz = max(dz, float(np.max(np.abs(fast.start_zeta - ref.start_zeta))))
        db = max(db, abs(fast.branch_bound - ref.branch_bound), abs(fast.other_branch_bound - ref.other_branch_bound))
    out = dict(seeds=len(seeds), same_branch=same_branch, max_start_zeta_diff_m=dz, max_bound_diff=db,
               fast_ms_per_task=1e3 * t_fast / len(seeds), reference_ms_per_task=1e3 * t_ref / len(seeds))
    for key, v in out.items():
        print(f"{key:24s} {v:.3g}" if isinstance(v, float) else f"{key:24s} {v}")
    return out


if __name__ == "__main__":
    main()
