"""Determinism (issue 26): every planner's scores are bitwise the same serially, with --workers and on Ray,
whatever the thread count of the numeric libraries.

Held-out tasks 10005 and 10007 are where ``truncated`` once gave min rigidity 0.449 against 0.489 (and 0.302
against 0.437) depending on OpenBLAS's thread count (SLSQP's dense algebra); :func:`planners.plan` now runs
every planner with one BLAS thread (``threadpoolctl``) and CasADi's own OpenBLAS is set to one thread.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from training.evaluate import evaluate_policy

pytest.importorskip("casadi")

ROOT = Path(__file__).resolve().parents[2]
TASKS = [("random", 10005), ("random", 10007)]
PLANNERS = ("truncated", "ddp-effort", "optimal")
#: wall-time keys: the only ones that may differ between two runs
TIMING = {"inference_time_s", "inference_time_per_step_s", "reset_time_s", "compute_s"}


def _scores(result) -> str:
    """The entries without their wall times, as JSON (exact float repr; NaN compares as text)."""
    return json.dumps([{k: v for k, v in e.items() if k not in TIMING} for e in result["tasks"]], sort_keys=True)


@pytest.fixture(scope="module")
def serial():
    return {p: _scores(evaluate_policy(p, TASKS)) for p in PLANNERS}


@pytest.mark.parametrize("planner", PLANNERS)
def test_two_processes_give_the_serial_scores(serial, planner):
    assert _scores(evaluate_policy(planner, TASKS, workers=2)) == serial[planner]


@pytest.mark.parametrize("planner", PLANNERS)
def test_ray_gives_the_serial_scores(serial, planner, ray_local):
    assert _scores(evaluate_policy(planner, TASKS, ray_address="local")) == serial[planner]


_SCRIPT = """
import json, sys, numpy as np, pkm_env, planners
robot = pkm_env.Robot()
out = {}
for name in sys.argv[1].split(","):
    for seed in (10005, 10007):
        r = planners.plan(name, robot, pkm_env.make_task("random", seed=seed, robot=robot))
        out[f"{name} {seed}"] = [r.actions.tobytes().hex(), r.zeta.tobytes().hex()]
print(json.dumps(out))
"""


def test_the_thread_count_of_the_numeric_libraries_changes_nothing(serial):
    """The same plans, bit for bit, in a process with 1 and with 2 BLAS / OpenMP threads."""
    runs = []
    for threads in ("1", "2"):
        env = dict(os.environ, OMP_NUM_THREADS=threads, OPENBLAS_NUM_THREADS=threads, MKL_NUM_THREADS=threads,
                   PYTHONPATH=str(ROOT))
        done = subprocess.run([sys.executable, "-c", _SCRIPT, ",".join(PLANNERS)], env=env, capture_output=True,
                              text=True, check=True, cwd=ROOT)
        runs.append(json.loads(done.stdout.strip().splitlines()[-1]))
    assert runs[0] == runs[1]
