"""``benchmarks/results/warm_start_test_2026-12-25f.json`` (issue 27, item 5) against the planner and the docs.

Written by ``taskset -c 1 python benchmarks/bench_warm_start.py --n 1000 --json FILE``; docs/planners.md
("A learned warm start") quotes its summary. These tests notice when either goes stale: the summary is that
of its rows, today's planner and policy reproduce the first task's row (success, min rigidity and IPOPT
iterations; the times are the machine's), and the paragraph carries the summary's numbers.
"""

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("casadi")

ROOT = Path(__file__).resolve().parents[2]
DATA = json.loads((ROOT / "benchmarks" / "results" / "warm_start_test_2026-12-25f.json").read_text())


def test_the_summary_is_that_of_the_rows():
    rows, s = DATA["rows"], DATA["summary"]
    assert s["n"] == len(rows) == 1000 and [r["seed"] for r in rows] == list(range(20000, 21000))
    for key in ("default", "warm"):
        assert s[f"{key}_median_s"] == pytest.approx(np.median([r[key]["time_s"] for r in rows]), rel=1e-12)
        assert s[f"{key}_median_nit"] == np.median([r[key]["nit"] for r in rows])
        assert s[f"{key}_success"] == sum(r[key]["success"] for r in rows)
    assert s["lost_by_warm"] == [r["seed"] for r in rows if r["default"]["success"] and not r["warm"]["success"]]


def test_the_planner_reproduces_the_first_row():
    import pkm_env
    import planners
    from baselines.rollout import run_episode
    from pkm_env.execution import Motion
    from pkm_env.scores import score_motion
    from training.evaluate import make_eval_env, policy_env_kwargs, resolve_policy

    row, folder = DATA["rows"][0], DATA["summary"]["policy"]
    robot, task = pkm_env.Robot(), pkm_env.make_task("random", seed=row["seed"])
    env = make_eval_env(policy_env_kwargs(folder) | {"episode_scores": "exact"})
    run_episode(env, resolve_policy(folder), "random", row["seed"])
    rollout = Motion(*env.unwrapped.motion())
    env.close()
    own = {"warm_iter": DATA["summary"]["warm_iter"]} if DATA["summary"].get("warm_iter") else {}
    for key, kw in (("default", {}), ("warm", {"warm": rollout, **own})):
        p = planners.plan("optimal", robot, task, **kw)
        s = score_motion(robot, task, p.t, p.zeta, p.zetadot, p.zetaddot, disturbance=False)
        assert (bool(s.feasible), int(p.nit)) == (row[key]["success"], row[key]["nit"]), key
        assert float(s.min_rigidity) == pytest.approx(row[key]["min_rigidity"], abs=1e-6), key


def test_the_docs_quote_the_summary():
    doc = (ROOT / "docs" / "planners.md").read_text()
    para = " ".join(doc[doc.index("warm_start_test_2026-12-25f.json"):doc.index("The earlier runs started")].split())
    s = DATA["summary"]
    both = [r for r in DATA["rows"] if r["default"]["success"] and r["warm"]["success"]]
    quoted = [f"{s['warm_median_s']:.3f} s median against {s['default_median_s']:.3f}",
              f"faster on {s['warm_faster']} tasks", f"mean {s['warm_mean_s']:.3f} s against {s['default_mean_s']:.3f}",
              f"iterations {s['warm_median_nit']:.0f} against {s['default_median_nit']:.0f}",
              f"solves {s['warm_success']} against {s['default_success']}",
              "loses " + (" and ".join(map(str, s["lost_by_warm"])) or "none"), f"the {len(both)} both solve",
              f"({s['min_rigidity_warm_both']:.4f} against {s['min_rigidity_default_both']:.4f})"]
    missing = [q for q in quoted if q not in para]
    assert not missing, f"docs/planners.md's warm-start paragraph does not quote {missing}"
