"""pkm report --workers / --ray / --resume: the serial scores.json, in the same order."""

import json

import pytest

pytest.importorskip("matplotlib")

import training.report.build as build  # noqa: E402
from training.cli import main  # noqa: E402

ARGS = ["report", "--quick", "--methods", "ikr,fixed", "--no-disturbance", "--no-progress"]


def _scores(folder):
    rows = json.loads((folder / "scores.json").read_text())
    return [{k: v for k, v in r.items() if k not in build.TIME_KEYS} for r in rows]


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    assert main(ARGS + ["--out", str(out), "--force", "--workers", "1"]) == 0
    rows = _scores(out)
    assert [(r["task_id"], r["method"]) for r in rows] == [(t, m) for t in build.BENCHMARK_TASKS
                                                          for m in ("ikr", "fixed")]
    assert not (out / build.TASKS_DIR).exists()
    return rows


def test_ray_gives_the_serial_scores(serial, tmp_path, ray_local):
    assert main(ARGS + ["--out", str(tmp_path / "r"), "--ray"]) == 0
    assert json.dumps(_scores(tmp_path / "r")) == json.dumps(serial)       # NaN compared as written


def test_resume_after_an_interruption(serial, tmp_path, monkeypatch, ray_local):
    calls, real = [], build._run_one_task

    def interrupted(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(build, "_run_one_task", interrupted)
    out = tmp_path / "r"
    with pytest.raises(KeyboardInterrupt):
        main(ARGS + ["--out", str(out), "--workers", "1"])
    assert [p.name for p in (out / build.TASKS_DIR).iterdir()] == ["000000.pkl"]
    monkeypatch.setattr(build, "_run_one_task", real)
    assert main(ARGS + ["--out", str(out), "--resume", "--ray"]) == 0
    assert json.dumps(_scores(out)) == json.dumps(serial)
    assert not (out / build.TASKS_DIR).exists()
