"""The report's groups come from each folder's meta.json, and a filtered row's override rate is counted right."""

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from training.report.groups import (
    FILTERED_GROUPS,
    GROUPS,
    base_name,
    filter_name,
    method_group,
    policy_group,
    policy_label,
)
from training.report.methods import FixedMethod, PlannerMethod, PolicyMethod, zoo_folders

ZOO = Path(__file__).resolve().parents[2] / "training" / "zoo"
SHIELDED = ZOO / "bc-ensemble128-ddp-effort-mix-shield"
PLAIN = ZOO / "bc-ensemble128-ddp-effort-mix"


def _folder(root: Path, name: str, meta: dict) -> Path:
    p = root / name
    p.mkdir(parents=True)
    (p / "meta.json").write_text(json.dumps(meta))
    return p


def test_the_group_is_read_from_meta_not_from_the_name(tmp_path):
    zoo = tmp_path / "zoo"
    cases = {   # folder names chosen to mislead: the group must not follow them
        "shield-looking-plain-net": ({"algo": "ppo"}, "learned", ""),
        "net-a": ({"algo": "bc", "base_policy": "../plain", "shield": {}}, "learned+filter", "shield"),
        "net-b": ({"kind": "verified_fallback", "base_policy": "../plain"}, "learned+filter", "verified fallback"),
        "learned-looking": ({"kind": "shield", "base_policy": "builtin:hold", "shield": {}}, "filter", "shield"),
        "explicit": ({"algo": "x", "group": "filter", "kind": "mpc"}, "filter", "mpc"),
    }
    for name, (meta, _, _) in cases.items():
        _folder(zoo, name, meta)
    methods = {p.name: PolicyMethod(p) for p in zoo_folders(zoo)}
    assert set(methods) == set(cases)
    for name, (meta, group, filt) in cases.items():
        assert policy_group(meta) == group == methods[name].group == method_group(methods[name]), name
        assert filter_name(meta) == filt == methods[name].filter, name
    assert methods["net-b"].label == "net-b (verified fallback around plain)"
    assert methods["learned-looking"].label == "learned-looking (shield around hold)"
    assert methods["shield-looking-plain-net"].label == "shield-looking-plain-net (ppo)"
    assert base_name({"base_policy": "../a/b/"}) == "b" and base_name({}) == ""
    with pytest.raises(ValueError, match="valid: learned, filter, learned\\+filter"):
        policy_group({"group": "planner"})
    assert method_group(PlannerMethod("ikr")) == "planner" and method_group(FixedMethod()) == "reference"
    assert set(FILTERED_GROUPS) < set(GROUPS)


def test_every_shipped_folder_has_a_group_and_the_shield_ones_are_filtered():
    folders = zoo_folders(ZOO)
    assert folders
    for f in folders:
        meta = json.loads((f / "meta.json").read_text())
        g = policy_group(meta)
        assert g in ("learned", "filter", "learned+filter"), f.name
        if "shield" in meta or "base_policy" in meta:       # anything wrapped is never shown as learned alone
            assert g in FILTERED_GROUPS, f.name
    assert PolicyMethod(SHIELDED).group == "learned+filter"
    assert PolicyMethod(ZOO / "shield-hold").group == "filter"
    assert PolicyMethod(PLAIN).group == "learned"
    assert policy_label("x", {"algo": "bc"}) == "x (bc)"


def _independent_override_count(ep, base_actions) -> int:
    """Steps where the executed action differs from the base policy's own (clipped) action."""
    return int(np.sum(np.any(ep.actions != np.clip(base_actions, -1.0, 1.0), axis=-1)))


@pytest.mark.parametrize("task_id", ["rotate-singular", "line-singular"])
def test_override_rate_of_the_shield_alone_is_the_share_of_changed_commands(task_id):
    """shield-hold: the base policy repeats the previous command (obs[3:6]), so the count is recomputable."""
    import pkm_env
    from pkm_env.tasks import make_task
    from training.report.build import run_entries

    m = PolicyMethod(ZOO / "shield-hold")
    (e,) = run_entries(pkm_env.Robot(), [m], [make_task(task_id)], disturbance=False, progress=False)
    assert not e.error, e.error
    # the same episode again, by hand: what HoldPolicy proposed at each observation against what was sent
    from baselines.policies import load_policy
    from baselines.rollout import run_episode
    from training.evaluate import evaluate_task, make_eval_env

    env = make_eval_env({})
    ep = run_episode(env, load_policy(ZOO / "shield-hold"), task_id, None)
    proposals = np.asarray(ep.observations[:-1])[:, 3:6]
    n = _independent_override_count(ep, proposals)
    assert e.record["filter_overrides"] == n and e.record["nit"] == len(ep)
    assert e.record["override_rate"] == pytest.approx(n / len(ep), abs=1e-15)
    assert e.record["group"] == "filter" and e.record["filter"] == "shield"
    entry = evaluate_task(env, load_policy(ZOO / "shield-hold"), task_id, None)    # training.evaluate records it too
    assert entry["filter_overrides"] == n and entry["override_rate"] == pytest.approx(n / len(ep), abs=1e-15)
    assert entry["filter_interventions"] >= n                 # an intervention may keep the command
    from training.evaluate import summarise

    twice = summarise([entry, dict(entry, filter_overrides=0, steps=3 * entry["steps"])])[task_id]
    assert twice["override_rate"] == pytest.approx(n / (4 * entry["steps"]), abs=1e-15)    # steps-weighted
    env.close()


def test_a_network_behind_the_shield_gets_its_override_rate_and_an_unfiltered_one_none():
    import pkm_env
    from baselines.policies import load_policy
    from baselines.rollout import run_episode
    from pkm_env.tasks import make_task
    from training.evaluate import make_eval_env
    from training.report.build import run_entries

    task = make_task("line-singular")
    shielded, plain = PolicyMethod(SHIELDED), PolicyMethod(PLAIN)
    es = run_entries(pkm_env.Robot(), [shielded, plain], [task], disturbance=False, progress=False)
    rec = {e.method.name: e.record for e in es}
    assert rec[plain.name]["filter_overrides"] is None and math.isnan(rec[plain.name]["override_rate"])
    # recount: the base network's own action at each observation the shielded episode visited
    env = make_eval_env({})
    shield = load_policy(SHIELDED)
    ep = run_episode(env, shield, "line-singular", None)
    env.close()
    base = load_policy(SHIELDED.parent / json.loads((SHIELDED / "meta.json").read_text())["base_policy"]
                       .split("/")[-1])
    proposals = np.stack([base.predict(o, deterministic=True)[0] for o in ep.observations[:-1]])
    n = _independent_override_count(ep, proposals)
    r = rec[shielded.name]
    assert r["group"] == "learned+filter" and r["filter_overrides"] == n
    assert r["override_rate"] == pytest.approx(n / len(ep), abs=1e-15) and 0 < n < len(ep)


def test_an_added_zoo_folder_needs_no_code(tmp_path):
    """A new shield folder around a shipped network lands in 'learned + filter' with an override rate."""
    zoo = tmp_path / "zoo"
    zoo.mkdir()
    shutil.copytree(PLAIN, zoo / PLAIN.name)
    meta = json.loads((SHIELDED / "meta.json").read_text())
    meta.update(name="new-one", base_policy=f"../{PLAIN.name}", algo="bc+shield")
    _folder(zoo, "new-one", meta)
    import pkm_env
    from pkm_env.tasks import make_task
    from training.report.build import run_entries
    from training.report.compose import summary_tables
    from training.report.methods import available_methods

    methods, unavailable = available_methods(["policy:new-one", "policy:bc-ensemble128-ddp-effort-mix"], zoo_dir=zoo)
    assert not unavailable
    entries = run_entries(pkm_env.Robot(), methods, [make_task("rotate-singular")], disturbance=False,
                          progress=False)
    tables = dict(summary_tables(entries, ["rotate-singular"]))
    assert set(tables) == {"learned", "learned+filter"}
    assert tables["learned+filter"].header[2] == "override rate"
    assert [r[1] for r in tables["learned+filter"].rows] == ["new-one (shield around bc-ensemble128-ddp-effort-mix)"]
    assert [r[1] for r in tables["learned"].rows] == ["bc-ensemble128-ddp-effort-mix (bc-ensemble5)"]
    assert "override rate" not in tables["learned"].header


def test_the_heldout_table_shows_groups_and_the_suite_override_rate(tmp_path):
    """The held-out table's override rate is overridden steps / steps over the suite, from scores.json."""
    from training.report import build_report
    from training.report.document import fmt_share

    res = build_report(tmp_path / "rep", methods=["fixed", "policy:shield-hold"], heldout_seeds=[10000, 10001],
                       disturbance=False, progress=False)
    records = json.loads((res.folder / "scores.json").read_text())
    mine = [r for r in records if r["method"] == "policy:shield-hold" and r["task_id"] == "random"]
    assert len(mine) == 2 and all(r["group"] == "filter" for r in mine)
    rate = sum(r["filter_overrides"] for r in mine) / sum(r["nit"] for r in mine)
    md = (res.folder / "report.md").read_text()
    rows = [line for line in md.splitlines() if line.startswith("| Model-based filter alone | shield-hold")]
    assert len(rows) == 1 and f"| {fmt_share(rate)} |" in rows[0]
    assert any(line.startswith("| Reference | fixed zeta") and "| n/a |" in line for line in md.splitlines())
    assert "| random #10000 | filter | shield-hold (shield around hold) |" in md      # the appendix, by group
    assert (res.folder / "readme_summary.md").read_text() == res.readme_block
