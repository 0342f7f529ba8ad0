"""``pkm demos`` fanned out: serial against Ray (and the local process pool), one run each (by hand, never a test).

    python benchmarks/bench_demos.py                        # 40 random tasks, ddp expert, 2 workers
    python benchmarks/bench_demos.py --episodes 40 --workers 2 --modes serial,ray,process --json out.json
    python benchmarks/bench_demos.py --cli                  # whole commands in fresh processes instead

In-process (default): one Python process calls :func:`baselines.recording.record_demonstrations`
serially, then on a local Ray instance with ``--workers`` CPUs (``ray.init`` timed separately: a running
cluster does not pay it), then on ``--workers`` local processes (their start-up included). With
``--cli`` every mode is the command ``python -m training.cli demos ...`` in a fresh process, Ray's start
included (what a user of one machine sees). Every mode's dataset is checked equal to the serial one
(every array, the wall-time column ``planning_time_s`` aside). The load average before and after each
mode is printed: other work on the machine makes the figures noisy.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from baselines.demonstrations import find_dataset
from baselines.recording import record_demonstrations


def _arrays(root):
    import minari

    ds = minari.MinariDataset(find_dataset(root))
    return [ep for ep in ds.iterate_episodes()]


def _same(a, b) -> bool:
    ea, eb = _arrays(a), _arrays(b)
    if len(ea) != len(eb):
        return False
    for x, y in zip(ea, eb):
        for f in ("observations", "actions", "rewards", "terminations", "truncations"):
            if not np.array_equal(getattr(x, f), getattr(y, f)):
                return False
        for k in set(x.infos) - {"planning_time_s"}:
            if not np.array_equal(np.asarray(x.infos[k]), np.asarray(y.infos[k]), equal_nan=True):
                return False
    return True


def _in_process(mode, args, out):
    extra = {"serial": {}, "process": {"workers": args.workers}, "ray": {"ray_address": "local",
                                                                        "workers": args.workers}}[mode]
    setup = 0.0
    if mode == "ray":
        import ray

        t0 = time.perf_counter()
        ray.init(num_cpus=args.workers, include_dashboard=False, log_to_driver=False)
        setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    record_demonstrations(args.expert, "random", args.episodes, out, seed=args.seed, progress=False, **extra)
    wall = time.perf_counter() - t0
    if mode == "ray":
        import ray

        ray.shutdown()
    return wall, setup


def _cli(mode, args, out):
    flags = {"serial": [], "process": ["--workers", str(args.workers)],
             "ray": ["--ray", "--workers", str(args.workers)]}[mode]
    cmd = [sys.executable, "-m", "training.cli", "demos", "--expert", args.expert, "--task", "random",
           "--episodes", str(args.episodes), "--seed", str(args.seed), "--out", str(out), "--no-progress", *flags]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    return time.perf_counter() - t0, 0.0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--expert", default="ddp")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--modes", default="serial,ray,process", help="comma-separated: serial, ray, process")
    parser.add_argument("--cli", action="store_true", help="time whole commands in fresh processes")
    parser.add_argument("--json", default=None, help="also write the rows here")
    args = parser.parse_args(argv)
    modes = [m.strip() for m in args.modes.split(",") if m.strip()]
    if modes[0] != "serial":
        modes = ["serial"] + [m for m in modes if m != "serial"]
    rows, tmp = [], Path(tempfile.mkdtemp(prefix="bench-demos-"))
    print(f"{args.episodes} random tasks, expert {args.expert}, {args.workers} workers, "
          f"{len(os.sched_getaffinity(0))} usable CPUs, {'whole commands' if args.cli else 'in-process'}")
    for mode in modes:
        load0 = os.getloadavg()[0]
        wall, setup = (_cli if args.cli else _in_process)(mode, args, tmp / mode)
        rows.append({"mode": mode, "wall_s": wall, "ray_init_s": setup, "load_before": load0,
                     "load_after": os.getloadavg()[0], "same_as_serial": mode == "serial" or
                     _same(tmp / "serial", tmp / mode)})
    base = rows[0]["wall_s"]
    print("| mode | wall [s] | speed-up | + ray.init [s] | speed-up incl. init | load 1 min before / after | same |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        r["speedup"] = base / r["wall_s"]
        r["speedup_incl_init"] = base / (r["wall_s"] + r["ray_init_s"])
        print(f"| {r['mode']} | {r['wall_s']:.1f} | {r['speedup']:.2f}x | {r['ray_init_s']:.1f} | "
              f"{r['speedup_incl_init']:.2f}x | {r['load_before']:.1f} / {r['load_after']:.1f} | "
              f"{'yes' if r['same_as_serial'] else 'NO'} |")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1) + "\n")
    return 0 if all(r["same_as_serial"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
