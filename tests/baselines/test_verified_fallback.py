"""The verified-fallback policy: only verified plans run, and what runs is what was verified.

Independent checks: the executed motion is re-scored by ``pkm_env.scores.score_motion`` on the eval env's
1 ms record (the verification used the env's running scores of the model), the observations the env
returns are compared bit for bit with the plan's prediction, and the acceleration-mode inverse is checked
against ``map_action``. The planners are memoised per task (one ddp-effort call per benchmark task).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import baselines.verified_fallback as vf
from baselines.errors import CheckpointError
from baselines.policies import load_policy
from baselines.rollout import run_episode
from baselines.verified_fallback import (
    EnvMismatchError,
    FallbackConfig,
    VerifiedFallback,
    action_for_acceleration,
    save_fallback_policy,
)
from pkm_env.envs.action_modes import Interval, map_action
from pkm_env.errors import InvalidInputError
from pkm_env.scores import score_motion
from training.evaluate import make_eval_env, resolve_policy

BENCH = ["rotate-singular", "line-singular"]
ZOO_CLONE = "training/zoo/bc-ensemble128-ddp-effort-mix"
_PLANS: dict = {}


@pytest.fixture(autouse=True)
def memoised_planner(monkeypatch):
    """One planner call per (planner, task) for the whole module."""
    real = vf.plan

    def cached(name, robot, task, **options):
        key = (name, task.task_id, task.seed)
        if key not in _PLANS:
            _PLANS[key] = real(name, robot, task, **options)
        return _PLANS[key]

    monkeypatch.setattr(vf, "plan", cached)


class MaxActions:
    """A reckless proposal network: full positive command on every axis."""

    meta = {"env_kwargs": {}}

    def predict(self, obs, deterministic=True):
        return np.ones(3, np.float32), None


class RandomActions:
    """A reckless proposal network: uniform random commands from an explicit seed."""

    meta = {"env_kwargs": {}}

    def __init__(self, seed=0):
        self.rng = np.random.default_rng(seed)

    def predict(self, obs, deterministic=True):
        return self.rng.uniform(-1, 1, 3).astype(np.float32), None


class PlanReplay:
    """A stateless network that replays the ddp-effort plan (the step from the progress entry, obs[21]).

    Reckless (max actions) while the progress is below ``reckless_until``.
    """

    meta = {"env_kwargs": {}}

    def __init__(self, task, reckless_until=0.0, dt=0.01):
        self.res = _PLANS[("ddp-effort", task.task_id, task.seed)]
        self.T, self.dt, self.reckless_until = task.duration, dt, reckless_until

    def predict(self, obs, deterministic=True):
        if obs[21] < self.reckless_until - 1e-6:
            return np.ones(3, np.float32), None
        k = int(round(float(obs[21]) * self.T / self.dt))
        t1 = (k + 1) * self.dt
        zd = np.array([np.interp(t1, self.res.t, self.res.zetadot[:, i]) for i in range(3)])
        return np.clip(zd / 0.17, -1, 1).astype(np.float32), None


class RecordingEnv:
    """The eval env with every action it receives kept (the instrument of the tests)."""

    def __init__(self, env):
        self.env, self.actions = env, []

    def __getattr__(self, name):
        return getattr(self.env, name)

    def reset(self, **kw):
        self.actions = []
        return self.env.reset(**kw)

    def step(self, action):
        self.actions.append(np.array(action, np.float32))
        return self.env.step(action)


@pytest.fixture(scope="module")
def eval_env():
    env = make_eval_env({})
    yield env
    env.close()


def _rescore(env):
    t, z, zd, zdd = env.unwrapped.motion()
    return score_motion(env.unwrapped.robot, env.unwrapped.task, t, z, zd, zdd, disturbance=False)


def _executed_plan_actions(policy):
    return np.array([policy.plans[i].actions[k - policy.plans[i].k0] for k, (i, _) in enumerate(policy.executed)])


@pytest.mark.parametrize("task_id", BENCH)
@pytest.mark.parametrize("net", [MaxActions, RandomActions])
def test_reckless_network_still_ends_feasible(eval_env, task_id, net):
    env = RecordingEnv(eval_env)
    policy = VerifiedFallback(net(), {"planners": ("ddp-effort",)})
    ep = run_episode(env, policy, task_id)
    assert not ep.terminations.any() and ep.truncations[-1]
    assert ep.final_info["episode_scores"]["feasible"]
    assert _rescore(env).feasible                                   # score_motion on the 1 ms record
    rep = policy.episode_report()
    assert rep["unverified_steps"] == 0 and rep["first_plan"] == "planner:ddp-effort"
    # never an unverified command: each executed action is its (verified) plan's action of that step
    assert all(verified for _, verified in policy.executed) and len(policy.executed) == len(ep)
    assert all(policy.plans[i].verified for i, _ in policy.executed)
    np.testing.assert_array_equal(np.array(env.actions), _executed_plan_actions(policy))
    assert rep["fallback_share"] == pytest.approx(rep["fallback_steps"] / len(ep))
    if net is MaxActions:
        assert rep["fallback_share"] == 1.0 and rep["proposals_accepted"] == 0


@pytest.mark.parametrize("task_id", BENCH)
def test_executed_motion_equals_verified_plan(eval_env, task_id):
    policy = VerifiedFallback(MaxActions(), {"planners": ("ddp-effort",)})
    ep = run_episode(eval_env, policy, task_id)
    (p,) = policy.plans
    assert p.k0 == 0 and p.verified and len(p.actions) == len(ep)
    np.testing.assert_array_equal(ep.observations, p.observations)   # the model predicted every observation
    exact = _rescore(eval_env)
    for key in ("peak_effort_ratio", "min_rigidity", "mean_rigidity"):
        assert getattr(exact, key) == pytest.approx(p.scores[key], rel=1e-7)     # fast vs exact: 1e-7


def test_proposals_take_over_when_they_verify(eval_env):
    """A network reckless for the first 20 % of the path and the expert after: it takes over at a proposal."""
    policy = VerifiedFallback(MaxActions(), {"planners": ("ddp-effort",), "propose_every": 10})
    run_episode(eval_env, policy, "rotate-singular")                # fills the planner cache
    task = eval_env.unwrapped.task
    policy = VerifiedFallback(PlanReplay(task, reckless_until=0.2), {"planners": ("ddp-effort",),
                                                                     "propose_every": 10})
    ep = run_episode(eval_env, policy, "rotate-singular")
    assert [p.source for p in policy.plans] == ["planner:ddp-effort", "network"]
    assert policy.plans[1].k0 == 30                                 # progress 0.2 of 150 steps
    rep = policy.episode_report()
    assert rep["fallback_steps"] == 30 and rep["fallback_share"] == pytest.approx(0.2)
    assert rep["proposals"] == 3 and rep["proposals_accepted"] == 1 and rep["unverified_steps"] == 0
    assert ep.final_info["episode_scores"]["feasible"] and _rescore(eval_env).feasible
    # the good network from the start: accepted without planning (accept_fraction 0)
    policy = VerifiedFallback(PlanReplay(task), {"planners": ("ddp-effort",), "accept_fraction": 0.0})
    ep = run_episode(eval_env, policy, "rotate-singular")
    rep = policy.episode_report()
    assert rep["first_plan"] == "network" and rep["planner_calls"] == 0 and rep["fallback_share"] == 0.0
    assert rep["verifications"] == 1 and ep.final_info["episode_scores"]["feasible"]


def test_unverified_steps_until_a_first_plan_verifies(eval_env):
    """No planner, max actions: the start (a jump to full speed: ~7 kN) never verifies; the network runs
    live and unverified until its proposal at step 10 (at full speed, coasting) verifies; from then on
    every step is verified."""
    policy = VerifiedFallback(MaxActions(), {"planners": (), "propose_every": 10})
    ep = run_episode(eval_env, policy, "rotate-singular")
    rep = policy.episode_report()
    assert rep["first_plan"] == "none" and rep["unverified_steps"] == 10
    assert [v for _, v in policy.executed] == [False] * 10 + [True] * (len(ep) - 10)
    assert [p.k0 for p in policy.plans] == [10] and policy.plans[0].verified
    assert not ep.final_info["episode_scores"]["feasible"]           # the unverified start broke the limit
    rest = _rescore(eval_env)
    assert rest.effort_ratio[rest.t > 0.0105].max() <= 1.0            # ... and only the start


def test_env_mismatch_is_an_error():
    env = make_eval_env({"dt": 0.02})                               # the model assumes dt = 0.01
    policy = VerifiedFallback(MaxActions(), {"planners": ("ddp-effort",)})
    with pytest.raises(EnvMismatchError, match="env_kwargs"):
        run_episode(env, policy, "rotate-singular")
    env.close()


def test_action_for_acceleration_inverts_map_action():
    rng = np.random.default_rng(3)
    lo = rng.uniform(-3, 1, (500, 3))
    hi = lo + rng.uniform(0.0, 4, (500, 3))
    hi[:20] = lo[:20]                                               # degenerate intervals
    a = rng.uniform(-1, 1, (500, 3))
    acc = map_action(a, Interval(lo, hi))
    back = action_for_acceleration(acc, lo, hi)
    np.testing.assert_allclose(map_action(back, Interval(lo, hi)), acc, rtol=0, atol=1e-12)
    ok = (hi - lo) > 1e-6
    pivot = np.clip(0.0, lo, hi)
    ok &= np.where(a >= 0, hi > pivot, pivot > lo)
    np.testing.assert_allclose(back[ok], a[ok], atol=1e-9)
    assert np.all(np.abs(action_for_acceleration(hi + 1.0, lo, hi)[~(hi == lo)]) <= 1.0)


@pytest.mark.parametrize("bad", [{"planners": ("nope",)}, {"accept_fraction": -1}, {"propose_every": 0},
                                 {"effort_margin": 1.5}, {"propose_every": 2.5},
                                 {"planner_options": {"optimal": 3}}])
def test_config_errors_name_the_setting(bad):
    with pytest.raises(InvalidInputError, match=next(iter(bad))):
        FallbackConfig(**bad)


def test_folder_round_trip_and_spec(tmp_path):
    out = tmp_path / "fb"
    out.mkdir()
    save_fallback_policy(ZOO_CLONE, out, config={"propose_every": 5}, command="test")
    meta = json.loads((out / "meta.json").read_text())
    assert meta["kind"] == "verified_fallback" and meta["fallback"]["propose_every"] == 5
    policy = load_policy(out)
    assert isinstance(policy, VerifiedFallback) and policy.config.propose_every == 5
    assert policy.name == "fb" and policy.meta["env_kwargs"] == meta["env_kwargs"]
    spec = resolve_policy("fallback:" + ZOO_CLONE)
    assert isinstance(spec, VerifiedFallback) and spec.config == FallbackConfig()
    (out / "meta.json").write_text(json.dumps(dict(meta, fallback={"propose_every": -3})))
    with pytest.raises(CheckpointError, match="invalid fallback settings"):
        load_policy(out)
    with pytest.raises(CheckpointError, match="not a policy folder"):
        save_fallback_policy(tmp_path, out)


def test_cli_and_evaluation_report_the_fallback(capsys):
    """``pkm evaluate --planner fallback:FOLDER`` and the suite summary (the clone on rotate-singular)."""
    from training.cli import main
    from training.evaluate import evaluate_policy

    assert main(["evaluate", "--planner", "fallback:" + ZOO_CLONE, "--task", "rotate-singular", "--json",
                 "--no-disturbance"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["feasible"] and out["planning_time_s"] > 0
    assert main(["evaluate", "--planner", "fallback:hold", "--task", "line-singular", "--json",
                 "--no-disturbance"]) == 0                        # the filter alone: a planner call in reset
    out = json.loads(capsys.readouterr().out)
    assert out["feasible"] and out["planning_time_s"] > 0
    res = evaluate_policy(resolve_policy("fallback:" + ZOO_CLONE), [("rotate-singular", None)])
    (entry,) = res["tasks"]
    summary = res["summary"]["rotate-singular"]
    assert entry["success"] and entry["unverified_steps"] == 0
    assert summary["fallback_share"] == pytest.approx(entry["fallback_steps"] / entry["steps"])
    assert summary["unverified_share"] == 0.0 and "mean_planner_calls" in summary
