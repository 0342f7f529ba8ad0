"""``benchmarks/results/optimal_vs_ipopt.json`` (issue 13's figures) against the planner and the docs.

The JSON is written by ``benchmarks/bench_planners.py --optimal-only --heldout 30 --json FILE``; its
table is quoted in ``docs/planners.md`` ("Final figures of issue 13"). These tests notice when either
goes stale: the planner of today reproduces the stored min kappa_inv on both benchmark tasks, and every
row of the docs table carries the JSON's numbers.
"""

import json
import re
from pathlib import Path

import pytest

from pkm_env.scores import score_motion

pytest.importorskip("casadi")

ROOT = Path(__file__).resolve().parents[2]
RESULTS = json.loads((ROOT / "benchmarks" / "results" / "optimal_vs_ipopt.json").read_text())["tasks"]


@pytest.mark.parametrize("task_id", ["rotate-singular", "line-singular"])
def test_the_planner_reproduces_the_stored_figures(planned, task_id):
    robot, task, res = planned("optimal", task_id)
    scores = score_motion(robot, task, res.t, res.zeta, res.zetadot, res.zetaddot, disturbance=False)
    row = RESULTS[task_id]
    assert scores.min_rigidity == pytest.approx(row["optimal"], abs=2e-4)
    assert bool(scores.feasible) == row["optimal_feasible"]
    assert row["optimal"] >= 0.98 * row["reference"] and row["reference_feasible"]


def test_the_docs_table_quotes_the_json():
    doc = (ROOT / "docs" / "planners.md").read_text()
    section = doc[doc.index("**Final figures of issue 13"):doc.index("**Second pass (issue 13")]
    rows = {m.group(1): m.group(2, 3) for m in re.finditer(r"^\| ((?:random \d+)|[a-z-]+) \| ([0-9.]+) \| yes \| "
                                                          r"[0-9.]+ / [0-9.]+ \| ([0-9.]+) ", section, re.M)}
    assert set(rows) == set(RESULTS), "docs/planners.md lists other tasks than the JSON"
    for key, (opt, ref) in rows.items():
        assert float(opt) == pytest.approx(RESULTS[key]["optimal"], abs=5e-5), key
        assert float(ref) == pytest.approx(RESULTS[key]["reference"], abs=5e-5), key
