"""``benchmarks/results/env_step.json`` (issue 12's figures) against ``docs/environment.md``.

The JSON is written by ``benchmarks/bench_env_step.py --action-mode velocity acceleration --out FILE``
(timing is never a test: this only notices when the docs' table no longer quotes the stored run, or
when the docs call a target met that the stored run does not meet).
"""

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
RECORD = json.loads((ROOT / "benchmarks" / "results" / "env_step.json").read_text())
FIGURES = RECORD["figures"]
SECTION_START = "**Final figures of issue 12"
ROWS = {"single env, `episode_scores=\"fast\"`": "single_fast_scores",
        "single env, `episode_scores=\"exact\"`": "single_exact_scores",
        "`SyncVectorEnv` of 64 single envs": "sync_64",
        "native vector env, 64 envs": "native_64",
        "native vector env, 256 envs": "native_256",
        "native vector env, 1024 envs": "native_1024"}
COLUMNS = ["rotate-singular/velocity", "random/velocity", "rotate-singular/acceleration", "random/acceleration"]


def _section() -> str:
    doc = (ROOT / "docs" / "environment.md").read_text()
    start = doc.index(SECTION_START)
    end = doc.find("\n**", start + len(SECTION_START))
    return doc[start:end if end > 0 else None]


def _number(cell: str) -> float:
    return float(re.match(r"\s*([0-9][0-9,.]*)", cell).group(1).replace(",", ""))


def test_the_record_says_where_it_was_measured():
    machine = RECORD["machine"]
    for key in ("cpu", "date_utc", "commit", "command", "numba"):
        assert machine.get(key), key
    assert "bench_env_step.py" in machine["command"] and "--out" in machine["command"]
    assert FIGURES["backend"] == "numba"


def test_the_docs_table_quotes_the_json():
    section = _section()
    seen = set()
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if cells[0] in ROWS:
            key = ROWS[cells[0]]
            for column, cell in zip(COLUMNS, cells[1:], strict=True):
                want = FIGURES[f"{column}/{key}"]
                assert _number(cell) == pytest.approx(want, abs=500.0), (cells[0], column)
            seen.add(cells[0])
        elif cells[0].startswith("first `gym.make"):
            value = next(c for c in cells[1:] if c)
            assert _number(value) == pytest.approx(FIGURES["first_make_random_empty_cache_s"], abs=0.05)
            seen.add("first make")
    assert seen == set(ROWS) | {"first make"}, "docs/environment.md's final table misses rows"
    assert RECORD["machine"]["date_utc"][:10] in section and RECORD["machine"]["cpu"] in section


def test_the_targets_called_met_are_met_by_the_stored_run():
    random_1024 = FIGURES["random/velocity/native_1024"]
    assert random_1024 >= 1_000_000
    assert FIGURES["random_over_rotate-singular/velocity/native_1024"] >= 0.70
    assert FIGURES["random/velocity/single_fast_scores"] >= 20_000
    assert FIGURES["first_make_random_empty_cache_s"] <= 10.0
    assert "met" in _section()


def test_the_observation_cost_quoted_in_the_docs_is_the_stored_run():
    """docs/environment.md's horizon-set paragraph against ``benchmarks/results/env_step_observations.json``."""
    record = json.loads((ROOT / "benchmarks" / "results" / "env_step_observations.json").read_text())
    fig = record["figures"]
    doc = (ROOT / "docs" / "environment.md").read_text()
    part = doc[doc.index("## Observation Space, horizon set"):]
    part = " ".join(part[:part.index("\n## ")].split())
    m = re.search(r"\(([0-9-]+), random paths, acceleration mode\) measured ([0-9,]+) env-steps/s for `\"horizon\"` "
                  r"against ([0-9,]+) for `\"lookahead\"` at 1024 native envs, and ([0-9,]+) against ([0-9,]+) "
                  r"steps/s for the single env", part)
    assert m, "the horizon paragraph no longer quotes the benchmark"
    assert m.group(1) == record["machine"]["date_utc"][:10]
    for got, key in zip(m.groups()[1:], ("horizon/native_1024", "lookahead/native_1024", "horizon/single_no_scores",
                                         "lookahead/single_no_scores")):
        want = fig[f"random/acceleration/{key}"]
        assert _number(got) == pytest.approx(want, rel=0.01), key
