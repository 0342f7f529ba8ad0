"""``training.task_difficulty``: training tasks only, and the table against a direct count."""

import json
import pathlib

import numpy as np
import pytest

from baselines.policies import load_policy
from pkm_env import start_search, tasks
from pkm_env.errors import InvalidInputError
from training.evaluate import evaluate_policy
from training.task_difficulty import BINS, difficulty_table, main, training_sample

POLICY = str(pathlib.Path(__file__).resolve().parents[2] / "training" / "zoo" / "ppo-accel-minrig")


def test_sample_is_training_tasks_only_and_seeded():
    if start_search.BACKEND != "numba":
        pytest.skip("the task bank is built lazily without numba")
    seeds, bound = training_sample(300, 1)
    assert len(set(seeds.tolist())) == 300
    assert not set(seeds.tolist()) & (set(tasks.HELDOUT_SEEDS) | set(tasks.VALIDATION_SEEDS))
    for s, b in list(zip(seeds, bound))[:3]:                  # the bound is the task's own
        assert tasks.make_task("random", seed=int(s)).branch_bound == pytest.approx(b, abs=1e-12)
    again, _ = training_sample(300, 1)
    np.testing.assert_array_equal(seeds, again)
    with pytest.raises(InvalidInputError, match="n must be"):
        training_sample(0, 1)


def test_table_counts_each_bin():
    bound = np.array([0.1, 0.5, 0.52, 0.7, 0.9, 0.95])
    entries = [{"success": s, "terminated": t, "min_rigidity": r} for s, t, r in
               [(True, False, 0.2), (False, True, 0.3), (True, False, 0.4), (True, False, 0.6),
                (False, False, 0.01), (True, False, 0.8)]]
    rows = difficulty_table(entries, bound)
    assert [r["n"] for r in rows] == [1, 2, 0, 1, 2] and len(rows) == len(BINS) - 1
    assert rows[1]["success_rate"] == 0.5 and rows[1]["mean_min_rigidity"] == pytest.approx(0.2)  # terminated: 0
    assert np.isnan(rows[2]["success_rate"])
    assert rows[4]["success_rate"] == 0.5 and rows[4]["mean_min_rigidity"] == pytest.approx(0.405)
    with pytest.raises(InvalidInputError, match="same length"):
        difficulty_table(entries, bound[:3])


def test_command_line(tmp_path, capsys):
    if start_search.BACKEND != "numba":
        pytest.skip("the task bank is built lazily without numba")
    out = tmp_path / "d.json"
    assert main([POLICY, "--n", "4", "--out", str(out)]) == 0
    assert "branch_bound bin" in capsys.readouterr().out and out.exists()
    assert main([POLICY, "--n", "0"]) == 2


ROOT = pathlib.Path(__file__).resolve().parents[2]
RESULT = ROOT / "training" / "evaluations" / "task-difficulty-ppo-accel-minrig.json"
DOC = ROOT / "docs" / "history.md"


def _saved():
    return json.loads(RESULT.read_text())


def test_saved_table_is_its_tasks_and_the_docs_quote_it():
    """The committed table of docs/history.md ("Hard paths first") = its JSON's rows = a recount of its tasks."""
    saved = _saved()
    entries = [{"success": t["success"], "terminated": t["terminated"], "min_rigidity": t["min_rigidity"]}
               for t in saved["tasks"]]
    rows = difficulty_table(entries, np.array([t["branch_bound"] for t in saved["tasks"]]))
    assert rows == saved["rows"]
    text = DOC.read_text()
    start = text.index("| `branch_bound` | tasks | success | mean min rigidity |")
    table = [line for line in text[start:].splitlines()[2:8]]
    for line, row in zip(table, rows + [None]):
        cells = [c.strip() for c in line.strip("|").split("|")]
        n, success, rig = (int(cells[1]), cells[2], cells[3])
        if row is None:                                        # the "all" row: the summary
            row = {"n": saved["n"], "success_rate": saved["summary"]["success_rate"],
                   "mean_min_rigidity": saved["summary"]["mean_min_rigidity"]}
        assert n == row["n"] and success == f"{100 * row['success_rate']:.0f} %", line
        assert rig == f"{row['mean_min_rigidity']:.3f}", line


def test_saved_tasks_are_reproduced():
    """Eight of the saved training tasks, run again (the policy in its meta.json's env settings)."""
    if start_search.BACKEND != "numba":
        pytest.skip("the task bank is built lazily without numba")
    saved = _saved()
    seeds, bound = training_sample(saved["n"], saved["seed"])
    assert seeds.tolist() == [t["seed"] for t in saved["tasks"]]
    policy = load_policy(POLICY)
    picks = saved["tasks"][:8]
    got = evaluate_policy(policy, [("random", t["seed"]) for t in picks])["tasks"]   # in its meta.json's env
    for g, want in zip(got, picks):
        assert g["success"] == want["success"] and g["terminated"] == want["terminated"], want["seed"]
        tol = 1e-2 if (not want["success"] or want["min_rigidity"] < 0.05) else 1e-5
        assert g["min_rigidity"] == pytest.approx(want["min_rigidity"], rel=tol, abs=1e-9), want["seed"]


def test_tried_horizon_table_quotes_its_record():
    """docs/history.md's "A longer horizon" table = training/evaluations/tried-horizon.json, row by row."""
    record = json.loads((ROOT / "training" / "evaluations" / "tried-horizon.json").read_text())
    ref = record["reference"]
    assert ref["training_tasks"]["success_rate"] == _saved()["summary"]["success_rate"]   # the table above
    assert ref["training_tasks"]["hard_bins_success"] == [r["success_rate"] for r in _saved()["rows"][:2]]
    want = [("`ppo-accel-minrig` itself", ref)] + [(f"`{r['run']}`, {c['steps']}", c)
                                                  for r in record["runs"] for c in r["checkpoints"]]
    text = DOC.read_text()
    start = text.index("| checkpoint | 100 validation tasks: success / mean min rigidity |")
    lines = text[start:].splitlines()[2:2 + len(want)]

    def pct(x):
        return f"{100 * x:.0f} %"

    for line, (label, c) in zip(lines, want, strict=True):
        cells = [x.strip() for x in line.strip("|").split("|")]
        v, t = c["validation"], c["training_tasks"]
        assert cells[0] == label
        assert cells[1] == f"{pct(v['success_rate'])} / {v['mean_min_rigidity']:.3f}", label
        hard = ", ".join(pct(x) for x in t["hard_bins_success"])
        assert cells[2] == f"{pct(t['success_rate'])} / {t['mean_min_rigidity']:.3f}; {hard}", label
        assert v["n"] == 100 and (c is ref or (t["n"] == 400 and "--suite validation" in v["command"]))
    assert not text[start:].splitlines()[2 + len(want)].startswith("|"), "the table has rows the record lacks"
    for r in record["runs"]:
        assert (ROOT / r["config"]).is_file() and r["config"] in r["command"]
