import csv
import json

import numpy as np
import pytest

import pkm_env
import planners
from pkm_env.errors import InvalidInputError
from planners.export import epos2_points, write_epos2_csv
from training.cli import main

SPEC_KEYS = ["peak_effort_ratio", "feasible", "min_rigidity", "mean_rigidity", "stroke_ok", "speed_ok",
             "singularity_crossing", "disturbed_final_error_mm", "disturbed_final_error_deg",
             "disturbed_max_error_mm", "disturbed_max_error_deg"]


def test_evaluate_json_and_save_plan(tmp_path, capsys):
    path = tmp_path / "plan.npz"
    rc = main(["evaluate", "--planner", "ikr", "--task", "rotate-singular", "--json", "--no-disturbance",
               "--save-plan", str(path)])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert list(out) == SPEC_KEYS + ["planning_time_s"]
    data = np.load(path)
    task = pkm_env.make_task("rotate-singular")
    np.testing.assert_allclose(data["t"], task.sample_times())
    X, Xd, Xdd = task.pose(data["t"])
    np.testing.assert_allclose(data["X"], X)
    np.testing.assert_allclose(data["Xddot"], Xdd)
    for k in ("zeta", "zetadot", "zetaddot"):
        assert data[k].shape == (data["t"].size, 3)
    # the stored motion is the one that was scored
    s = pkm_env.scores.score_motion(pkm_env.Robot(), task, data["t"], data["zeta"], data["zetadot"],
                                    data["zetaddot"], disturbance=False)
    assert s.peak_effort_ratio == pytest.approx(out["peak_effort_ratio"], rel=1e-12)
    # never overwrite without --force
    before = path.read_bytes()
    rc = main(["evaluate", "--planner", "ikr", "--task", "rotate-singular", "--no-disturbance",
               "--save-plan", str(path)])
    assert rc == 2 and "exists" in capsys.readouterr().err and path.read_bytes() == before


@pytest.mark.parametrize("argv, message", [
    (["--planner", "ikr", "--task", "nope"], "rotate-singular, line-singular, random"),
    (["--planner", "nope", "--task", "rotate-singular"], "truncated, ikr, ddp, ddp-effort"),
    (["--planner", "ikr", "--task", "random"], "seed"),
    (["--planner", "ikr", "--task", "rotate-singular", "--option", "gian=2"], "unknown option"),
    (["--planner", "ikr", "--task", "rotate-singular", "--option", "gain"], "KEY=VALUE"),
])
def test_evaluate_errors(capsys, argv, message):
    assert main(["evaluate", *argv, "--no-disturbance"]) == 2
    assert message in capsys.readouterr().err


def test_plan_command_writes_npz_and_csv(tmp_path, capsys):
    npz, csv_path = tmp_path / "p.npz", tmp_path / "p.csv"
    rc = main(["plan", "--planner", "ikr", "--task", "line-singular", "--out", str(npz), "--epos2-csv",
               str(csv_path), "--period-ms", "20"])
    assert rc == 0 and npz.exists() and csv_path.exists()
    with open(csv_path) as fh:
        rows = list(csv.reader(fh))
    assert rows[0][:4] == ["t_s", "theta1_position_rad", "theta1_velocity_rad_per_s", "theta1_time_step_ms"]
    assert len(rows) - 1 == 1500 // 20 + 1
    assert main(["plan", "--planner", "ikr", "--task", "line-singular", "--out", str(npz)]) == 2


def test_epos2_points_against_the_model(robot):
    task = pkm_env.make_task("rotate-singular")
    plan = planners.plan("truncated", robot, task)        # within the speed limit: a smooth executed motion
    pts = epos2_points(robot, task, plan, period_ms=10)
    assert pts["t"].size == 151 and np.sum(pts["time_step_ms"]) == 1500 and pts["time_step_ms"][-1] == 0
    X, _, _ = task.pose(pts["t"])
    z = plan.zeta[::10]
    theta, _ = robot.inverse_kinematics(X, z)
    np.testing.assert_allclose(np.angle(np.exp(1j * (pts["position"][:, :3] - theta))), 0, atol=1e-12)
    np.testing.assert_allclose(pts["position"][:, 3:], z)
    # velocities consistent with the positions (central differences at the period, interior points)
    fd = np.gradient(pts["position"], pts["t"], axis=0)
    np.testing.assert_allclose(pts["velocity"][2:-2], fd[2:-2], atol=2e-3 * np.max(np.abs(pts["velocity"])))
    m = epos2_points(robot, task, plan, period_ms=10, motor_units=True, counts_per_turn=4000)
    np.testing.assert_allclose(m["position"][:, 3], np.round(z[:, 0] * 3.5 / 0.010 * 4000), atol=0.5)
    np.testing.assert_allclose(m["velocity"][:, 0], pts["velocity"][:, 0] * 3.5 / (2 * np.pi) * 60)
    for bad in (0, 256, 2.5):
        with pytest.raises(InvalidInputError, match="period_ms"):
            epos2_points(robot, task, plan, period_ms=bad)


def test_epos2_end_off_the_period_grid(robot, tmp_path):
    task = pkm_env.make_task("random", seed=0)          # 2.213 s: the end is not on a 10 ms grid
    plan = planners.plan("ddp-effort", robot, task)
    pts = epos2_points(robot, task, plan, period_ms=10)
    assert pts["t"][-1] == pytest.approx(task.duration)
    assert np.sum(pts["time_step_ms"]) == round(task.duration * 1000)
    assert write_epos2_csv(tmp_path / "r.csv", robot, task, plan, period_ms=10) == pts["t"].size
