"""python -m training.evaluate / pkm evaluate --suite with --workers, --ray, --resume: the serial JSON."""

import json
from pathlib import Path

import pytest

import training.evaluate as evaluate
from training.cli import main as pkm

#: wall-time keys: the only ones that differ between two runs (serial or not)
TIMING = {"inference_time_s", "inference_time_per_step_s", "reset_time_s", "compute_s", "wall_time_s",
          "mean_compute_s_per_task", "mean_inference_time_per_step_s", "command"}
ARGS = ["ikr", "--suite", "validation", "--n", "4", "--no-progress"]


def _strip(obj):
    if isinstance(obj, dict):
        return {k: _strip(v) for k, v in obj.items() if k not in TIMING}
    if isinstance(obj, list):
        return [_strip(v) for v in obj]
    return obj


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial") / "eval.json"
    assert evaluate.main(ARGS + ["--out", str(out)]) == 0
    res = json.loads(out.read_text())
    assert [(e["task_id"], e["seed"]) for e in res["tasks"]] == [("random", s) for s in range(9000, 9004)]
    assert not (out.parent / "eval.json.tasks").exists()
    return res


def test_two_processes_give_the_serial_json(serial, tmp_path):
    out = tmp_path / "eval.json"
    assert evaluate.main(ARGS + ["--out", str(out), "--workers", "2"]) == 0
    assert _strip(json.loads(out.read_text())) == _strip(serial)


def test_ray_gives_the_serial_json(serial, tmp_path, ray_local):
    out = tmp_path / "eval.json"
    assert evaluate.main(ARGS + ["--out", str(out), "--ray"]) == 0
    assert _strip(json.loads(out.read_text())) == _strip(serial)


def test_pkm_evaluate_suite_on_ray(serial, capsys, ray_local):
    assert pkm(["evaluate", "--planner", "ikr", "--suite", "validation", "--n", "4", "--ray", "--json"]) == 0
    assert _strip(json.loads(capsys.readouterr().out)["tasks"]) == _strip(serial["tasks"])
    assert pkm(["evaluate", "--planner", "ikr", "--suite", "validation", "--task", "random"]) == 2
    assert "either --task ID or --suite NAME" in capsys.readouterr().err


def test_resume_after_an_interruption(serial, tmp_path, monkeypatch, ray_local, capsys):
    out, calls, real = tmp_path / "eval.json", [], evaluate.evaluate_task

    def interrupted(*args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(evaluate, "evaluate_task", interrupted)
    with pytest.raises(KeyboardInterrupt):
        evaluate.main(ARGS + ["--out", str(out)])
    assert sorted(p.name for p in (tmp_path / "eval.json.tasks").iterdir()) == ["000000.pkl", "000001.pkl"]
    monkeypatch.setattr(evaluate, "evaluate_task", real)
    assert evaluate.main(ARGS + ["--out", str(out), "--resume", "--ray"]) == 0
    assert _strip(json.loads(out.read_text())) == _strip(serial)
    assert not (tmp_path / "eval.json.tasks").exists()
    # a resume with other arguments is refused, not mixed in
    calls.clear()
    monkeypatch.setattr(evaluate, "evaluate_task", interrupted)
    with pytest.raises(KeyboardInterrupt):
        evaluate.main(ARGS + ["--out", str(out), "--force"])
    assert evaluate.main(["ddp"] + ARGS[1:] + ["--out", str(out), "--force", "--resume"]) == 2
    assert "holds the result of another task" in capsys.readouterr().err


def test_a_saved_policy_folder_on_ray_gives_the_serial_entries(tmp_path, ray_local):
    folder = str(Path(evaluate.__file__).parent / "zoo" / "bc-ensemble128-ddp-effort-mix")
    if not (Path(folder) / "meta.json").is_file():
        pytest.skip("no shipped policy folder")
    tasks, kw = [("line-singular", None)], evaluate.policy_env_kwargs(folder)
    serial = evaluate.evaluate_policy(folder, tasks, env_kwargs=kw)
    on_ray = evaluate.evaluate_policy(folder, tasks, env_kwargs=kw, ray_address="local")
    assert json.dumps(_strip(on_ray["tasks"])) == json.dumps(_strip(serial["tasks"]))     # NaN as written


def test_a_planner_follows_the_action_mode_of_the_env_kwargs():
    """A planner spec commands in the env's action mode: in acceleration mode its replay is still feasible."""
    policy = evaluate.resolve_policy("ddp-effort", env_kwargs={"action_mode": "acceleration"})
    assert policy.action_mode == "acceleration"
    assert evaluate.resolve_policy("ddp-effort").action_mode == "velocity"
    res = evaluate.evaluate_policy("ddp-effort", [("rotate-singular", None)],
                                   env_kwargs={"action_mode": "acceleration"})
    entry = res["tasks"][0]
    assert entry["success"] and not entry["terminated"]
