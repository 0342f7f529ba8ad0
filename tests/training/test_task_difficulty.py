"""``training.task_difficulty``: training tasks only, and the table against a direct count."""

import pathlib

import numpy as np
import pytest

from pkm_env import start_search, tasks
from pkm_env.errors import InvalidInputError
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
