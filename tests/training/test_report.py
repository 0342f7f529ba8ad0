"""Smoke and consistency tests of the comparison report (``pkm report``), on a reduced setting."""

import json
import math
import re
import struct

import numpy as np
import pytest

pytest.importorskip("matplotlib")

import pkm_env  # noqa: E402
import training.cli  # noqa: E402
from pkm_env.scores import SCORE_KEYS, score_motion  # noqa: E402
from pkm_env.tasks import make_task  # noqa: E402
from training.report import MARKER, ReportOutputError, build_report  # noqa: E402
from training.report.compose import SUMMARY_COLUMNS  # noqa: E402
from training.report.document import Bullets, Figure, Heading, Paragraph, Table, fmt, to_html, to_markdown  # noqa: E402
from training.report.figures import FIGURE_SIZES_PX  # noqa: E402
from training.report.findings import judge_findings  # noqa: E402
from training.report.methods import FixedMethod, Method, Motion, available_methods  # noqa: E402

TIME_KEYS = {"compute_time_s", "wall_time_s"}


class ConstantRate(Method):
    """A cheap stand-in planner: zeta moves at a small constant acceleration then holds (deterministic)."""

    name, label, kind = "const-rate", "constant rate (test)", "planner"

    def run(self, robot, task, shared=None):
        t = task.sample_times()
        u = np.where(t[:, None] < 0.1, 0.2, 0.0) * np.array([1.0, -1.0, 0.5])     # [m/s^2] for 0.1 s
        zd = np.cumsum(np.vstack([np.zeros((1, 3)), u[:-1] * np.diff(t)[:, None]]), axis=0)
        z = task.start_zeta + np.cumsum(np.vstack([np.zeros((1, 3)), (zd[:-1] + 0.5 * u[:-1] * np.diff(t)[:, None])
                                                   * np.diff(t)[:, None]]), axis=0)
        return Motion(self.name, t, z, zd, u, 0.0, "planning", True, "test", 0)


def _reduced_methods():
    """The test setting: the constant-zeta reference, the stand-in, and the IKR planner when it exists."""
    ms, _ = available_methods(["ikr"], include_fixed=False)
    return [FixedMethod(), ConstantRate()] + ms


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep") / "report"
    res = build_report(out, quick=True, methods=_reduced_methods(), progress=False)
    return res


def _png_size(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    w, h = struct.unpack(">II", data[16:24])    # IHDR width, height
    return w, h


def test_quick_writes_every_file(quick_report):
    folder = quick_report.folder
    for name in ("report.md", "report.html", "scores.json", "scores.csv", MARKER):
        assert (folder / name).is_file(), name
    for tid in ("rotate-singular", "line-singular"):
        for kind in ("workspace", "efforts", "rigidity", "disturbance"):
            assert (folder / f"{kind}_{tid}.png").is_file(), (kind, tid)
    assert not (folder / "heldout.png").exists()              # --quick: no held-out suite
    assert sorted(json.loads((folder / MARKER).read_text())["files"]) == sorted(quick_report.files)
    md = (folder / "report.md").read_text()
    html = (folder / "report.html").read_text()
    pngs = sorted(p.name for p in folder.glob("*.png"))
    for name in pngs:
        assert f"]({name})" in md
    assert html.count("data:image/png;base64,") == len(pngs)
    assert "<img src=\"" in html and "src=\"workspace" not in html      # embedded, never linked
    for f in quick_report.findings:
        assert f.title in md


def test_figures_are_nonblank_pngs_of_the_stated_size(quick_report):
    import matplotlib.image as mpimg

    pngs = sorted(quick_report.folder.glob("*.png"))
    assert len(pngs) >= 8
    for p in pngs:
        kind = p.stem.split("_")[0]
        assert _png_size(p) == FIGURE_SIZES_PX[kind], p.name
        img = mpimg.imread(p)[..., :3]
        assert img.shape[:2] == FIGURE_SIZES_PX[kind][::-1]
        not_white = np.mean(np.any(img < 0.95, axis=-1))
        assert not_white > 0.03, (p.name, not_white)          # drawn on, not an empty canvas
        assert float(np.std(img[::4, ::4])) > 0.03, p.name                 # not a flat colour


def _same(a, b):
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return a == b


def test_table_numbers_equal_the_score_function(quick_report):
    robot = pkm_env.Robot()
    records = json.loads((quick_report.folder / "scores.json").read_text())
    md = (quick_report.folder / "report.md").read_text()
    rows = {}
    for line in md.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 2 + len(SUMMARY_COLUMNS) and cells[0] in ("rotate-singular", "line-singular"):
            rows[(cells[0], cells[1])] = cells[2:]
    assert len(records) == len(rows) == len(quick_report.entries)
    for e in quick_report.entries:
        task = make_task(e.task.task_id)
        # the same plan, scored again here by the one score function
        if e.method.name == "fixed":
            t = task.sample_times()
            z = np.tile(task.start_zeta, (t.size, 1))
            ref = score_motion(robot, task, t, z, 0 * z, 0 * z).as_dict()
        elif e.method.name == "ikr":
            import planners

            p = planners.plan("ikr", robot, task).native          # the paper's method: its own motion
            ref = score_motion(robot, task, p.t, p.zeta, p.zetadot, p.zetaddot).as_dict()
        else:
            m = e.motion
            ref = score_motion(robot, task, m.t, m.zeta, m.zetadot, m.zetaddot).as_dict()
        rec = next(r for r in records if r["method"] == e.method.name and r["task_id"] == task.task_id)
        for k in SCORE_KEYS:
            assert _same(rec[k], ref[k]), (e.method.name, task.task_id, k, rec[k], ref[k])
        cells = rows[(task.task_id, e.method.label)]
        for (key, _), cell in zip(SUMMARY_COLUMNS, cells):
            if key in ref:
                assert cell == fmt(ref[key]), (key, cell, ref[key])
            elif key == "peak_zeta_force_N":
                s = score_motion(robot, task, e.motion.t, e.motion.zeta, e.motion.zetadot, e.motion.zetaddot,
                                 disturbance=False)
                assert cell == fmt(float(np.max(np.abs(s.efforts[:, 3:]))))


def test_refuses_to_overwrite_a_foreign_folder_and_rewrites_its_own(tmp_path, quick_report):
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("keep me")
    with pytest.raises(ReportOutputError, match="--force"):
        build_report(foreign, quick=True, methods=[FixedMethod()], progress=False)
    assert sorted(p.name for p in foreign.iterdir()) == ["notes.txt"]
    assert training.cli.main(["report", "--out", str(foreign), "--quick", "--methods", "fixed",
                             "--no-progress"]) == 2
    with pytest.raises(ReportOutputError, match="is a file"):
        build_report(foreign / "notes.txt", quick=True, methods=[FixedMethod()], progress=False)
    # with --force it writes, and leaves the foreign file alone
    assert training.cli.main(["report", "--out", str(foreign), "--quick", "--methods", "fixed", "--force",
                             "--no-progress", "--no-disturbance"]) == 0
    assert (foreign / "notes.txt").read_text() == "keep me"
    assert (foreign / "report.md").is_file()
    # its own folder is rewritten without --force, deterministically (all but wall times), in 2 processes
    import shutil

    own = tmp_path / "own"
    shutil.copytree(quick_report.folder, own)
    again = build_report(own, quick=True, methods=_reduced_methods(), progress=False, jobs=2,
                         task_ids=("line-singular",))
    assert not (own / "workspace_rotate-singular.png").exists()     # the old report's files are gone
    new = json.loads((again.folder / "scores.json").read_text())
    old = [e.record for e in quick_report.entries if e.task.task_id == "line-singular"]
    assert len(new) == len(old)
    for a, b in zip(old, new):
        for k in a:
            if k not in TIME_KEYS:
                assert _same(a[k], b[k]), k


def test_findings_verdicts_follow_the_thresholds():
    base = {k: 0.0 for k in SCORE_KEYS}

    def rec(**kw):
        r = dict(base, peak_zeta_force_ratio=0.0, peak_theta_torque_ratio=0.0)
        r.update(kw)
        return r

    results = {
        ("truncated", "rotate-singular"): rec(peak_effort_ratio=0.5, feasible=True, min_rigidity=0.01,
                                              disturbed_final_error_mm=50.0, disturbed_final_error_deg=20.0),
        ("ikr", "rotate-singular"): rec(peak_effort_ratio=2.0, feasible=False, min_rigidity=0.9,
                                        peak_zeta_force_ratio=2.0, disturbed_final_error_mm=0.1,
                                        disturbed_final_error_deg=0.1),
        ("ddp", "rotate-singular"): rec(peak_effort_ratio=0.9, feasible=False, min_rigidity=0.9,
                                        disturbed_final_error_mm=0.1, disturbed_final_error_deg=0.1),
    }
    f1, f2, f3 = judge_findings(results)
    assert (f1.verdict, f2.verdict, f3.verdict) == ("reproduces", "reproduces", "does not reproduce")
    results[("ddp", "line-singular")] = dict(results[("ddp", "rotate-singular")], feasible=True)
    assert judge_findings(results)[2].verdict == "partly reproduces"
    assert judge_findings({})[0].verdict == "not tested"
    results[("truncated", "random")] = [results[("truncated", "rotate-singular")],
                                        dict(results[("truncated", "rotate-singular")], min_rigidity=0.5)]
    f1 = judge_findings(results)[0]
    assert f1.heldout == (1, 2) and "holds on 1 of 2" in f1.sentence()


def test_document_renders_the_same_content_twice(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(2, 1), dpi=50)
    fig.savefig(tmp_path / "a.png")
    plt.close(fig)
    blocks = [Heading("T", 1), Paragraph("x < y and **bold** `code`"), Bullets(("one", "two")),
              Table(("k", "v"), (("a|b", fmt(math.inf)), ("c", fmt(math.nan)))), Figure("a.png", "cap")]
    md = to_markdown(blocks)
    assert "# T" in md and "| a\\|b | inf |" in md and "| c | n/a |" in md and "![cap](a.png)" in md
    html = to_html(blocks, tmp_path)
    assert "x &lt; y" in html and "<strong>bold</strong>" in html and "<code>code</code>" in html
    assert re.search(r"data:image/png;base64,[A-Za-z0-9+/=]{40,}", html)
    assert [fmt(v) for v in (True, False, 3, 0.123456, 1e-12, None)] == ["yes", "no", "3", "0.1235", "1e-12", "n/a"]


def test_a_policy_is_rolled_out_in_the_env_and_scored_on_its_recorded_motion():
    from baselines.planner_policy import PlannerPolicy
    from training.report.build import run_entries
    from training.report.methods import PolicyMethod

    robot = pkm_env.Robot()
    task = make_task("rotate-singular")
    m = PolicyMethod.from_policy(PlannerPolicy("ikr"), "planner-ikr")
    (e,) = run_entries(robot, [m], [task], disturbance=False, progress=False)
    assert not e.error, e.error
    assert e.record["compute_kind"] == "inference per task (predict + reset)" and e.record["nit"] > 10
    assert e.record["group"] == "learned" and e.record["filter_overrides"] is None     # no filter around it
    assert e.motion.t[0] == 0.0 and abs(e.motion.t[-1] - task.duration) < 1e-9
    env_scores = e.motion.diagnostics["env_scores"]       # what the env itself computed on the episode
    for k in ("peak_effort_ratio", "min_rigidity", "mean_rigidity", "feasible"):
        assert e.record[k] == pytest.approx(env_scores[k], rel=1e-12), k


def test_zoo_folders_are_discovered_and_broken_ones_reported(tmp_path):
    from training.report.methods import zoo_folders

    good = tmp_path / "zoo" / "a-policy"
    good.mkdir(parents=True)
    (good / "meta.json").write_text("{}")
    (tmp_path / "zoo" / "not-a-policy").mkdir()
    assert [p.name for p in zoo_folders(tmp_path / "zoo")] == ["a-policy"]
    methods, unavailable = available_methods(["fixed", "policy:a-policy"], zoo_dir=tmp_path / "zoo")
    assert [m.name for m in methods] == ["fixed"]
    assert unavailable and unavailable[0][0] == "policy:a-policy" and "policy.zip" in unavailable[0][1]


def test_bad_input_is_refused_before_any_folder_is_made(tmp_path):
    out = tmp_path / "never"
    with pytest.raises(pkm_env.errors.InvalidInputError, match="valid: truncated, ikr"):
        build_report(out, quick=True, methods=["nonsense"], progress=False)
    with pytest.raises(pkm_env.errors.InvalidInputError, match="jobs"):
        build_report(out, quick=True, methods=["fixed"], jobs=0, progress=False)
    with pytest.raises(pkm_env.errors.InvalidInputError, match="benchmark task"):
        build_report(out, quick=True, methods=["fixed"], task_ids=["random"], progress=False)
    assert not out.exists()
    assert training.cli.main(["report", "--out", str(out), "--methods", "nonsense", "--no-progress"]) == 2
    assert not out.exists()


def test_sharing_the_ikr_reference_gives_the_ddp_plan_it_would_make_alone():
    import planners
    from training.report.methods import PlannerMethod

    robot = pkm_env.Robot()
    task = make_task("rotate-singular")
    shared = {}
    ikr = PlannerMethod("ikr").run(robot, task, shared)
    ddp = PlannerMethod("ddp").run(robot, task, shared)
    alone = planners.plan("ddp", robot, task)
    np.testing.assert_array_equal(ddp.zeta, alone.native.zeta)        # the report scores the planner's own motion
    np.testing.assert_array_equal(ddp.zetaddot, alone.native.zetaddot)
    assert np.array_equal(ikr.zeta, shared["ikr"].native.zeta)
    assert ddp.compute_time_s >= ikr.compute_time_s             # the reference's planning time is counted
    # and it is the reference drawn in Fig. 5: the IKR's own motion (its plan before it became env actions)
    np.testing.assert_array_equal(ddp.reference[1], shared["ikr"].native.zeta)
