import json

import pytest

pytest.importorskip("matplotlib")

from pkm_env.errors import InvalidInputError  # noqa: E402
from training.learning_curve import find_history, main, read_history  # noqa: E402


def test_learning_curve_png_from_a_run_folder_and_its_best_subfolder(tmp_path):
    run = tmp_path / "run"
    (run / "best").mkdir(parents=True)
    hist = [{"step": s, "n": 5, "success_rate": r, "mean_min_rigidity": k} for s, r, k in
            [(1000, 0.2, 0.1), (2000, 0.6, 0.3), (3000, 0.8, 0.4)]]
    (run / "validation.json").write_text(json.dumps(hist))
    assert find_history(run / "best") == run / "validation.json"
    assert read_history(run / "validation.json") == hist
    assert main([str(run)]) == 0
    png = (run / "learning_curve.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000


def test_learning_curve_rejects_a_corrupt_history(tmp_path, capsys):
    (tmp_path / "validation.json").write_text("[{\"step\": 1}]")
    with pytest.raises(InvalidInputError, match="success_rate"):
        read_history(tmp_path / "validation.json")
    (tmp_path / "validation.json").write_text("{not json")
    with pytest.raises(InvalidInputError, match="not a readable"):
        read_history(tmp_path / "validation.json")
    empty = tmp_path / "a" / "b" / "c" / "run"
    empty.mkdir(parents=True)
    assert main([str(empty)]) == 2 and "no validation.json" in capsys.readouterr().err


def test_dagger_and_distillation_curves_count_rounds_and_rl_curves_env_steps():
    from training.learning_curve import x_label_for

    assert x_label_for("bc+dagger").startswith("DAgger round")
    assert x_label_for("bc+dagger+ppo").startswith("PPO env steps")
    assert x_label_for("bc+dagger+ppo-ensemble2") == x_label_for("bc+dagger+ppo")   # an ensemble of such runs
    assert x_label_for("bc+dagger-ensemble3") == x_label_for("bc+dagger")
    assert x_label_for("ppo") == x_label_for("tqc") == x_label_for("") == "env steps"
    assert x_label_for("distil").startswith("distillation round")
    assert x_label_for("distil+ppo") == "PPO env steps (at 0: the distilled network)"
