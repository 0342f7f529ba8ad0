"""``training/evaluations/optimal-accept097-test.json.gz`` (``optimal`` with ``accept_fraction=0.97`` on the test
set) against the planner, the default's test-set file and docs/planners.md.

Written by ``python -m training.evaluate optimal:accept_fraction=0.97 --suite test --workers 2 --no-progress --out
FILE`` (then ``gzip -n``); docs/planners.md ("The path-wise bound as a stopping rule") compares it with
``training/evaluations/test/optimal.json.gz``. These tests notice when either goes stale: the file is of that
command on the 1000 test tasks, today's planner reproduces a row where the option changes the plan, and the
paragraph carries the comparison's numbers.
"""

import gzip
import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("casadi")

ROOT = Path(__file__).resolve().parents[2]
EVALS = ROOT / "training" / "evaluations"


def _tasks(path):
    data = json.loads(gzip.open(path).read())
    return data, {t["seed"]: t for t in data["tasks"]}


WIDER, WIDER_ROWS = _tasks(EVALS / "optimal-accept097-test.json.gz")
DEFAULT, DEFAULT_ROWS = _tasks(EVALS / "test" / "optimal.json.gz")


def test_the_file_is_of_the_command_on_the_test_set():
    assert WIDER["policy"] == "optimal:accept_fraction=0.97" and WIDER["suite"] == "test"
    assert "optimal:accept_fraction=0.97 --suite test" in WIDER["command"] and "--n " not in WIDER["command"]
    assert sorted(WIDER_ROWS) == sorted(DEFAULT_ROWS) == list(range(20000, 21000))


def test_the_planner_reproduces_a_row_the_option_changes():
    import pkm_env
    import planners
    from pkm_env.scores import score_motion

    seed = 20756
    assert WIDER_ROWS[seed]["min_rigidity"] > DEFAULT_ROWS[seed]["min_rigidity"] + 1e-3
    robot, task = pkm_env.Robot(), pkm_env.make_task("random", seed=seed)
    p = planners.plan("optimal", robot, task, accept_fraction=0.97)
    s = score_motion(robot, task, p.t, p.zeta, p.zetadot, p.zetaddot, disturbance=False)
    assert bool(s.feasible) == WIDER_ROWS[seed]["success"]
    assert float(s.min_rigidity) == pytest.approx(WIDER_ROWS[seed]["min_rigidity"], abs=1e-6)


def test_the_docs_quote_the_comparison():
    seeds = sorted(DEFAULT_ROWS)
    ok_d = np.array([DEFAULT_ROWS[k]["success"] for k in seeds])
    ok_w = np.array([WIDER_ROWS[k]["success"] for k in seeds])
    rig_d = np.array([DEFAULT_ROWS[k]["min_rigidity"] for k in seeds])
    rig_w = np.array([WIDER_ROWS[k]["min_rigidity"] for k in seeds])
    c_d = np.array([DEFAULT_ROWS[k]["compute_s"] for k in seeds])
    c_w = np.array([WIDER_ROWS[k]["compute_s"] for k in seeds])
    both = ok_d & ok_w
    gain = rig_w[both] - rig_d[both]
    doc = (ROOT / "docs" / "planners.md").read_text()
    start = doc.index("**The path-wise bound as a stopping rule**")
    para = " ".join(doc[start:doc.index("**A learned warm start**")].split())
    quoted = [f"solves the same {ok_w.sum()} tasks" if ok_w.sum() == ok_d.sum() else f"solves {ok_w.sum()}",
              f"gains {'none' if not (ok_w & ~ok_d).any() else int((ok_w & ~ok_d).sum())}",
              f"loses {'none' if not (ok_d & ~ok_w).any() else int((ok_d & ~ok_w).sum())}",
              f"on the {both.sum()} both solve", f"{gain.mean():.4f} more rigid on average",
              f"({rig_w[both].mean():.4f} against {rig_d[both].mean():.4f};",
              f"{(gain > 1e-3).sum()} tasks more than 1e-3 better, {(gain < -1e-3).sum() or 'none'} worse",
              f"{np.median(c_w):.3f} s median against {np.median(c_d):.3f}",
              f"(mean {c_w.mean():.3f} s against {c_d.mean():.3f} s)"]
    missing = [q for q in quoted if q not in para]
    assert not missing, f"docs/planners.md's accept_fraction paragraph does not quote {missing}"
