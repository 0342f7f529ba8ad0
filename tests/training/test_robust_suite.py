"""The robust suite (``training.evaluate --suite robust``) and its document (``training.robustness``)."""

import numpy as np

from training import BEST_NETWORK, robustness


def test_the_robust_suite_with_no_model_error_gives_the_nominal_scores():
    from training.evaluate import evaluate_policy, policy_env_kwargs, suite_tasks

    tasks = suite_tasks("robust", 2, robots=2)
    assert tasks == [("random", 20000, 0), ("random", 20000, 1), ("random", 20001, 0), ("random", 20001, 1)]
    policy = f"training/zoo/{BEST_NETWORK}"
    kw = policy_env_kwargs(policy)
    robust = evaluate_policy(policy, tasks, env_kwargs={**kw, "model_error": 0.0, "disturbance": True})["tasks"]
    nominal = evaluate_policy(policy, [t[:2] for t in tasks[::2]], env_kwargs=kw)["tasks"]
    keys = ("success", "feasible", "min_rigidity", "mean_rigidity", "peak_effort_ratio", "steps", "episode_return")
    for r, k in zip(robust, [0, 1, 0, 1]):
        n = nominal[tasks.index(("random", r["seed"], k)) // 2]
        assert r["robot_seed"] == k and all(r[key] == n[key] for key in keys)
        assert np.isfinite(r["disturbed_max_error_mm"]) or not r["success"]


def test_the_robust_table_and_figure_numbers_match_the_files():
    assert robustness.write(check=True) == [], "run python -m training.robustness"


def test_a_policy_trained_on_sampled_robots_is_evaluated_nominally_by_the_nominal_suites():
    from training.evaluate import trained_env_kwargs

    meta = {"env_kwargs": {"task": "random", "action_mode": "acceleration", "model_error": 0.1,
                           "observation_noise": 0.01}}
    assert trained_env_kwargs(meta) == {"action_mode": "acceleration"}


def test_model_error_belongs_to_the_robust_suite_and_its_robots_are_checked():
    import pytest

    from pkm_env import InvalidInputError
    from training.evaluate import evaluate_suite, suite_tasks

    with pytest.raises(InvalidInputError, match="model_error is an option of the robust suite"):
        evaluate_suite("optimal", "heldout", 1, model_error=0.1, progress=False)
    with pytest.raises(InvalidInputError, match="robots must be an integer >= 1"):
        suite_tasks("robust", 2, robots=0)


def test_a_force_margin_override_runs_the_policy_at_that_margin_and_names_its_row(tmp_path):
    import gzip
    import json

    import pytest

    from pkm_env import InvalidInputError
    from training.evaluate import evaluate_suite

    policy = f"training/zoo/{BEST_NETWORK}"
    out = evaluate_suite(policy, "robust", 1, robots=1, disturbance=False, progress=False, force_margin=0.1)
    assert out["env_kwargs"]["force_margin"] == 0.1 and out["env_overrides"] == {"force_margin": 0.1}
    (tmp_path / "m.json.gz").write_bytes(gzip.compress(json.dumps(out).encode()))
    assert list(robustness.load_robust(tmp_path)) == [(f"{BEST_NETWORK} force_margin=0.1", 0.1)]
    with pytest.raises(InvalidInputError, match="a planner plans at the default margin"):
        evaluate_suite("optimal", "robust", 1, robots=1, progress=False, force_margin=0.1)
    with pytest.raises(InvalidInputError, match=r"force_margin.*\[0, 0\.5\]"):
        evaluate_suite(policy, "robust", 1, robots=1, progress=False, force_margin=0.9)


def test_training_on_sampled_robots_uses_single_envs_with_the_model_error():
    import pytest

    pytest.importorskip("stable_baselines3")
    from training.train import make_vec_env

    venv = make_vec_env(2, {"task": "random", "action_mode": "acceleration", "model_error": 0.1}, seed=0)
    venv.reset()
    robots = [e.unwrapped.true_robot.params for e in venv.envs]
    assert all(p.name.startswith("prototype~") for p in robots) and robots[0] != robots[1]
    venv.close()


def test_the_verified_fallback_runs_open_loop_on_its_model_in_an_env_with_a_model_error():
    import pytest

    from baselines.fallback_plan import EnvMismatchError
    from training.evaluate import evaluate_task, make_eval_env, resolve_policy

    kw = {"model_error": {"drive": 0.2}}
    env = make_eval_env(kw)
    policy = resolve_policy("fallback:hold", env_kwargs=kw)
    assert policy.strict is False and resolve_policy("fallback:hold").strict is True
    entry = evaluate_task(env, policy, "random", 20001, robot_seed=2)
    nominal = evaluate_task(make_eval_env({}), resolve_policy("fallback:hold"), "random", 20001)
    # the same commands (its plan is verified on the nominal model), judged on the true robot
    assert entry["steps"] == nominal["steps"] and entry["min_rigidity"] == nominal["min_rigidity"]
    assert entry["peak_effort_ratio"] != nominal["peak_effort_ratio"]
    policy.strict = True
    with pytest.raises(EnvMismatchError, match="differs from the model's"):
        evaluate_task(env, policy, "random", 20001, robot_seed=2)


def test_the_full_report_shows_the_robust_table_and_figure(tmp_path):
    from training.report.document import Figure, Table

    blocks = robustness.report_blocks(tmp_path)
    robust = robustness.load_robust()
    nominal = robustness.nominal_results(robust)
    header, rows = robustness.robust_rows({k: r for k, r in robust.items() if k[1] > 0}, nominal)
    table = next(b for b in blocks if isinstance(b, Table))
    assert table.header == header and list(table.rows) == rows
    figure = next(b for b in blocks if isinstance(b, Figure))
    png = (tmp_path / figure.filename).read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_pkm_report_gains_the_robust_section_through_its_hook(tmp_path):
    from training.report import build_report

    res = build_report(tmp_path / "r", quick=True, methods=["fixed"], progress=False,
                       extra_sections=(robustness.report_blocks,))
    text = (res.folder / "report.md").read_text()
    assert "## Robustness: sampled true robots" in text and "robustness.png" in res.files
    assert text.index("## Robustness") < text.index("## Reproduce")
    assert (res.folder / "robustness.png").is_file()
