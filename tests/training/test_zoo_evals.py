"""Every shipped policy's ``eval.json`` entries for the two benchmark tasks are reproduced by a fresh rollout."""

import json
from pathlib import Path

import pytest

ZOO = Path(__file__).resolve().parents[2] / "training" / "zoo"
#: relative tolerance of an entry that is infeasible or close to a singularity (min kappa_inv < 0.05): the
#: float32 networks' actions differ by round-off between CPUs (AVX-512 vs AVX2 kernels), which an effort
#: spike over the limit or a near-singular pose amplifies (seen: 2.6e-4 on a peak effort ratio of 1.17,
#: 4e-5 on a min rigidity of 0.013, an eval.json of a Xeon re-run on an AMD EPYC); feasible, well-conditioned
#: entries agree to 1e-5
SENSITIVE_REL = 1e-3


def _rel(want: dict, meta: dict | None = None) -> float:
    if _plans_with_optimal(meta or {}):
        return SENSITIVE_REL
    return SENSITIVE_REL if (not want["feasible"] or want["min_rigidity"] < 0.05) else 1e-5


def _plans_with_optimal(meta: dict) -> bool:
    """A fallback folder whose executed plans come from ``optimal``: IPOPT may stop at its "acceptable" level
    (``ipopt.acceptable_tol`` 1e-3, planners/optimal.py), and which iterate that is depends on round-off, so
    its peak effort ratio reproduces to a few 1e-4 only (seen: 5.3e-4 on a feasible task, min rigidity to 1e-7,
    a fresh venv on 2026-12-23 against the eval.json of 2026-12-20)."""
    return "optimal" in ((meta.get("fallback") or {}).get("planners") or [])


FOLDERS = sorted(p for p in ZOO.iterdir() if (p / "meta.json").is_file() and (p / "eval.json").is_file()) \
    if ZOO.is_dir() else []


@pytest.mark.parametrize("folder", FOLDERS, ids=[f.name for f in FOLDERS])
def test_eval_json_benchmark_entries_are_reproduced(folder):
    from baselines.policies import load_policy
    from training.evaluate import evaluate_task, make_eval_env, trained_env_kwargs

    policy = load_policy(folder)
    shipped = {e["task_id"]: e for e in json.loads((folder / "eval.json").read_text())["tasks"]
               if e["task_id"] != "random"}
    assert set(shipped) == {"rotate-singular", "line-singular"}
    env = make_eval_env(trained_env_kwargs(policy.meta))      # as eval.json: the nominal robot
    for task_id, want in shipped.items():
        got = evaluate_task(env, policy, task_id, None)
        assert (got["feasible"], got["terminated"], got["steps"]) == (want["feasible"], want["terminated"],
                                                                     want["steps"]), task_id
        if want["peak_effort_ratio"] > 2.0:      # close to a singularity the motion is ill-conditioned: round-off
            assert got["peak_effort_ratio"] > 1.0   # in the actions (numba vs numpy) moves the peak; it stays
            assert got["min_rigidity"] == pytest.approx(want["min_rigidity"], abs=1e-2)   # infeasible, near-singular
            assert got["mean_rigidity"] == pytest.approx(want["mean_rigidity"], rel=1e-3)
            continue
        for key in ("peak_effort_ratio", "min_rigidity", "mean_rigidity"):
            assert got[key] == pytest.approx(want[key], rel=_rel(want, policy.meta), abs=1e-9), (task_id, key)
    env.close()


@pytest.mark.parametrize("folder", FOLDERS, ids=[f.name for f in FOLDERS])
def test_eval_json_heldout_entries_are_reproduced(folder):
    """10 of the held-out random tasks (seeds 10000-10009) of each ``eval.json``, by a fresh rollout."""
    from baselines.policies import load_policy
    from training.evaluate import evaluate_task, make_eval_env, trained_env_kwargs

    policy = load_policy(folder)
    shipped = [e for e in json.loads((folder / "eval.json").read_text())["tasks"] if e["task_id"] == "random"][:10]
    assert [e["seed"] for e in shipped] == list(range(10000, 10010))
    env = make_eval_env(trained_env_kwargs(policy.meta))      # as eval.json: the nominal robot
    for want in shipped:
        got = evaluate_task(env, policy, "random", want["seed"])
        assert (got["success"], got["terminated"], got["steps"]) == (want["success"], want["terminated"],
                                                                    want["steps"]), want["seed"]
        if want["peak_effort_ratio"] > 2.0 or want["terminated"]:   # ill-conditioned near a singularity
            assert got["min_rigidity"] == pytest.approx(want["min_rigidity"], abs=1e-2), want["seed"]
            continue
        for key in ("peak_effort_ratio", "min_rigidity", "mean_rigidity"):
            assert got[key] == pytest.approx(want[key], rel=_rel(want, policy.meta), abs=1e-9), (want["seed"], key)
    env.close()
