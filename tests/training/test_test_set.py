"""The large test set: its seeds, the table's statistics against scipy and by hand, and the docs' block."""

import json
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from pkm_env.errors import InvalidInputError
from pkm_env.task_bank import training_index
from pkm_env.tasks import HELDOUT_SEEDS, TEST_SEEDS, VALIDATION_SEEDS
from training import BEST_NETWORK, test_set
from training.evaluate import suite_tasks
from training.report.readme import read_block

from .helpers import results_paragraph

ROOT = Path(__file__).resolve().parents[2]


def test_the_test_suite_is_1000_fresh_random_seeds():
    tasks = suite_tasks("test")
    seeds = [s for _, s in tasks]
    assert {t for t, _ in tasks} == {"random"} and len(set(seeds)) == 1000
    assert not set(seeds) & (set(HELDOUT_SEEDS) | set(VALIDATION_SEEDS))
    assert min(training_index(s) for s in seeds) > 4800       # above every seeded pool, bank and demo seed
    assert suite_tasks("test", 3) == [("random", 20000), ("random", 20001), ("random", 20002)]


def test_the_validation_suite_is_100_tasks_unless_more_are_asked_for():
    from pkm_env.errors import InvalidInputError

    assert [s for _, s in suite_tasks("validation")] == list(VALIDATION_SEEDS)          # the default: 100
    seeds = [s for _, s in suite_tasks("validation", 1000)]
    assert seeds[:100] == list(VALIDATION_SEEDS) and seeds[100:] == list(range(30000, 30900))
    assert not set(seeds) & (set(HELDOUT_SEEDS) | set(range(20000, 21000)))
    assert suite_tasks("validation", 0) == []                    # eval_episodes: 0, no periodic evaluation
    for bad in (-1, 1001, 2.5, True):
        with pytest.raises(InvalidInputError, match=r"n \(eval_episodes\) must be an integer in \[0, 1000\]"):
            suite_tasks("validation", bad)


@pytest.mark.parametrize("k, n", [(0, 10), (3, 10), (934, 1000), (990, 1000), (1000, 1000)])
def test_wilson_interval_equals_scipy(k, n):
    ci = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    np.testing.assert_allclose(test_set.wilson_interval(k, n), (ci.low, ci.high), atol=1e-12)


def test_wilson_interval_names_bad_counts():
    with pytest.raises(InvalidInputError, match="successes"):
        test_set.wilson_interval(5, 3)


def _file(tmp_path, name, success, rigidity, policy=None, suite="test"):
    tasks = [{"task_id": "random", "seed": s, "success": bool(ok), "terminated": not ok, "min_rigidity": r}
             for s, ok, r in zip(TEST_SEEDS, success, rigidity)]
    (tmp_path / f"{name}.json").write_text(json.dumps({"policy": policy or name, "suite": suite, "tasks": tasks}))


def test_table_pairs_the_tasks_with_the_expert(tmp_path):
    rng = np.random.default_rng(0)
    expert = rng.random(1000) < 0.98
    mine = expert & (rng.random(1000) < 0.95)
    _file(tmp_path, "optimal", expert, np.full(1000, 0.7))
    _file(tmp_path, "ddp", mine, np.full(1000, 0.63))
    res = test_set.load_results(tmp_path)
    assert res["ddp"]["rigidity"][~mine].max() == 0.0          # a terminated episode counts as rigidity 0
    row = [line for line in test_set.table(res).splitlines() if "`ddp`" in line][0]
    d = mine.astype(float) - expert
    lo, hi = d.mean() - 1.96 * d.std(ddof=1) / np.sqrt(1000), d.mean() + 1.96 * d.std(ddof=1) / np.sqrt(1000)
    assert f"{100 * d.mean():+.1f} [{100 * lo:+.1f}, {100 * hi:+.1f}]" in row
    ratio = 0.63 * mine.mean() / (0.7 * expert.mean())
    assert f"| {100 * ratio:.1f} % [" in row
    assert row.startswith("| planner (expert) |")               # not a zoo folder and not fallback: a planner


def test_load_results_refuses_incomplete_and_corrupt_files(tmp_path):
    _file(tmp_path, "optimal", [True] * 999, [0.7] * 999)
    with pytest.raises(InvalidInputError, match="complete --suite test"):
        test_set.load_results(tmp_path)
    (tmp_path / "optimal.json").write_text("{not json")
    with pytest.raises(InvalidInputError, match="not an evaluation file"):
        test_set.load_results(tmp_path)
    with pytest.raises(InvalidInputError, match="expert 'optimal'"):
        test_set.table({})


def test_docs_block_is_a_fresh_table():
    doc = (ROOT / "docs" / "results.md").read_text()
    block = read_block(doc, "docs/results.md", start=test_set.BEGIN, end=test_set.END)
    assert block == test_set.table(), "rewrite it: python -m training.test_set --update-doc docs/results.md"


def test_gzipped_files_are_read_and_a_name_twice_is_refused(tmp_path):
    import gzip
    _file(tmp_path, "optimal", [True] * 1000, [0.7] * 1000)
    (tmp_path / "optimal.json.gz").write_bytes(gzip.compress((tmp_path / "optimal.json").read_bytes()))
    with pytest.raises(InvalidInputError, match="twice"):
        test_set.load_results(tmp_path)
    (tmp_path / "optimal.json").unlink()
    assert test_set.load_results(tmp_path)["optimal"]["success"].all()
    (tmp_path / "optimal.json.gz").write_bytes(b"\x1f\x8b broken")
    with pytest.raises(InvalidInputError, match="not an evaluation file"):
        test_set.load_results(tmp_path)


def test_readme_test_set_paragraph_quotes_the_files():
    """docs/results.md's test-set paragraph: every "`name` NN.N % / 0.xxx" pair is that policy's test-set result."""
    import re

    para = results_paragraph("On 1000 further random tasks")
    pairs = list(re.finditer(r"`(?P<name>[a-z0-9-]+)`[^`%]*?(?P<succ>\d+\.\d) % / (?P<rig>0\.\d{3})", para))
    res = test_set.load_results()
    assert {"optimal", BEST_NETWORK} <= {m["name"] for m in pairs}
    for m in pairs:
        r = res[m["name"]]
        assert m["succ"] == f"{100 * r['success'].mean():.1f}", m["name"]
        assert m["rig"] == f"{r['rigidity'].mean():.3f}", m["name"]


def test_compute_column_is_median_p99_and_max(tmp_path):
    _file(tmp_path, "optimal", [True] * 1000, [0.7] * 1000)
    data = json.loads((tmp_path / "optimal.json").read_text())
    times = np.r_[np.full(989, 0.2), np.full(10, 1.0), 2.5]            # the 99th percentile lies in the 1.0 s
    for t, c in zip(data["tasks"], times):
        t["compute_s"] = float(c)
    (tmp_path / "optimal.json").write_text(json.dumps(data))
    res = test_set.load_results(tmp_path)
    np.testing.assert_array_equal(np.sort(res["optimal"]["compute_s"]), np.sort(times))
    row = [line for line in test_set.table(res).splitlines() if "`optimal`" in line][0]
    assert row.rstrip().endswith(f"| 0.2 / {np.percentile(times, 99):.3g} / 2.5 |")


def test_a_filtered_row_shows_its_override_rate(tmp_path):
    _file(tmp_path, "optimal", [True] * 1000, [0.7] * 1000)
    _file(tmp_path, "wrapped", [True] * 1000, [0.7] * 1000)
    data = json.loads((tmp_path / "wrapped.json").read_text())
    data["summary"] = {"random": {"override_rate": 0.7415}}
    (tmp_path / "wrapped.json").write_text(json.dumps(data))
    table = test_set.table(test_set.load_results(tmp_path))
    rows = {line.split("|")[2].strip(): line for line in table.splitlines()[2:]}
    assert rows["`wrapped`"].rstrip().endswith("| 74.2 % |  |") and rows["`optimal`"].rstrip().endswith("|  |  |")


@pytest.mark.parametrize("spec, group", [
    ("optimal", "planner"), ("fallback:hold", "filter"), ("shield:hold", "filter"),
    ("fallback:training/zoo/ppo-accel-minrig", "learned+filter"),
    (f"training/zoo/{BEST_NETWORK}", "learned"),
    ("training/zoo/ppo-accel-minrig-fallback-optimal", "learned+filter")])
def test_rows_are_grouped_as_the_report_groups_them(spec, group):
    assert test_set._group(spec) == group


def test_the_docs_reading_of_the_table_quotes_it():
    """Every decimal in docs/results.md's test-set section is in a fresh table (against `optimal` or
    `ddp-effort`), the Wilson interval of 99/100 it cites, or the fallback's held-out share."""
    import re

    doc = (ROOT / "docs" / "results.md").read_text()
    start = doc.index("## The large test set")
    section = doc[start:doc.index("\n## ", start)]
    section = re.sub(r"```.*?```", "", section, flags=re.S)       # the commands hold file names, not figures
    res = test_set.load_results()
    allowed = set(re.findall(r"\d+\.\d+", test_set.table(res) + test_set.table(res, expert="ddp-effort")))
    allowed |= {f"{100 * v:.1f}" for v in test_set.wilson_interval(99, 100)}
    fb = json.loads((ROOT / "training/zoo/ppo-accel-minrig-fallback-optimal/eval.json").read_text())
    allowed.add(f"{100 * fb['summary']['random']['fallback_share']:.1f}")
    quoted = set(re.findall(r"(?<![\w.])\d+\.\d+", section.split(test_set.END, 1)[1]))
    quoted |= set(re.findall(r"(?<![\w.])\d+\.\d+", section.split(test_set.BEGIN, 1)[0]))
    assert quoted and quoted <= allowed, sorted(quoted - allowed)


def test_update_doc_rewrites_only_its_block_and_refuses_a_file_without_it(tmp_path):
    doc = tmp_path / "doc.md"
    doc.write_text(f"before\n{test_set.BEGIN}\nold\n{test_set.END}\nafter\n")
    assert test_set.update_doc(doc, "| new |") is True
    assert doc.read_text() == f"before\n{test_set.BEGIN}\n| new |\n{test_set.END}\nafter\n"
    assert test_set.update_doc(doc, "| new |") is False
    b, e = test_set.BEGIN, test_set.END
    broken = ("no block\n", f"{e}\n{b}\n", f"{b}\n{b}\n{e}\n")
    for text in broken:
        doc.write_text(text)
        with pytest.raises(InvalidInputError, match="generated block"):
            test_set.update_doc(doc, "| new |")
        assert doc.read_text() == text                   # nothing written
