"""The lookahead shield: its prediction against the robot model, its filter, backends and folders."""

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import baselines.shield as shield_mod
from baselines.errors import CheckpointError
from baselines.rollout import run_episode
from baselines.shield import DIRECTIONS, LookaheadShield, ShieldConfig
from pkm_env import Robot
from pkm_env.params import RobotParams
from pkm_env.tasks import make_task

HAS_NUMBA = shield_mod._nb is not None
BACKENDS = ["numpy"] + (["numba"] if HAS_NUMBA else [])


class Constant:
    """A policy that always commands the same velocities."""

    def __init__(self, action):
        self.action = np.asarray(action, np.float32)
        self.resets = 0

    def reset(self, task):
        self.resets += 1

    def predict(self, obs, deterministic=True):
        return self.action.copy(), None


def _obs(zeta, zetadot, p):
    o = np.zeros(32, np.float32)
    o[0:3] = np.asarray(zeta) / p.zeta_max
    o[3:6] = np.asarray(zetadot) / p.zeta_speed_limit
    return o


def _reference_outcome(robot, task, t0, zeta, v0, v1, horizon, dt):
    """The shield's prediction written out with the public Robot API (an independent computation)."""
    p = robot.params
    unsafe, peak, kmin = False, 0.0, np.inf
    sign_now = np.sign(robot.det_A_hat(task.pose(t0)[0], zeta))
    for s in horizon:
        if s <= dt + 1e-12:
            a = (v1 - v0) / dt
            z, zd, zdd = zeta + v0 * s + 0.5 * a * s * s, v0 + a * s, a
        else:
            z, zd, zdd = zeta + 0.5 * (v0 + v1) * dt + v1 * (s - dt), v1, np.zeros(3)
        X, Xd, Xdd = task.pose(t0 + s)
        if np.any(np.abs(z) > p.zeta_max):
            unsafe = True
        if not robot.is_reachable(X, z):
            unsafe, peak, kmin = True, np.inf, 0.0
            continue
        eff = robot.inverse_dynamics(X, Xd, Xdd, z, zd, zdd)
        peak = max(peak, float(np.max(np.abs(eff) / p.effort_limit_array)))
        kmin = min(kmin, float(robot.rigidity(X, z)))
        if np.sign(robot.det_A_hat(X, z)) != sign_now:
            unsafe = True
    return unsafe, peak, kmin


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("preset", ["prototype", "with_friction"])
def test_prediction_equals_the_robot_model(backend, preset):
    params = getattr(RobotParams, preset)()
    robot = Robot(params)
    sh = LookaheadShield(Constant([0, 0, 0]), robot_params=params)
    sh.backend = backend
    rng = np.random.default_rng(3)
    checked = 0
    for seed in (11, 12):
        task = make_task("random", seed=seed, robot=robot)
        sh.reset(task)
        for k in (0, 40, 90):
            sh.step_index = k
            zeta = np.clip(task.start_zeta + rng.normal(0, 0.02, 3), -0.29, 0.29)
            v0 = rng.uniform(-0.1, 0.1, 3)
            obs = _obs(zeta, v0, params)
            cmds = rng.uniform(-1, 1, (4, 3))
            unsafe, peak, kmin = sh.predict_outcome(obs, cmds)
            z64 = obs[0:3].astype(float) * params.zeta_max
            v64 = obs[3:6].astype(float) * params.zeta_speed_limit
            for c in range(4):
                ru, rp, rk = _reference_outcome(robot, task, k * sh.dt, z64, v64, cmds[c] * params.zeta_speed_limit,
                                                sh.config.horizon_s, sh.dt)
                assert unsafe[c] == ru
                if np.isfinite(rp):
                    assert peak[c] == pytest.approx(rp, rel=1e-8, abs=1e-10)
                    assert kmin[c] == pytest.approx(rk, rel=1e-8, abs=1e-10)
                    checked += 1
    assert checked >= 10


@pytest.mark.parametrize("backend", BACKENDS)
def test_safe_commands_pass_and_unsafe_ones_are_replaced(backend):
    task = make_task("line-singular")
    p = RobotParams()
    assert task.start_zeta[0] == pytest.approx(-p.zeta_max)     # the first guide starts at its stroke end
    sh = LookaheadShield(Constant([0, 0, 0]), {"rigidity_floor": 0.0})
    sh.backend = backend
    sh.reset(task)
    obs = _obs(task.start_zeta, np.zeros(3), p)
    a = np.array([0.01, 0.0, 0.0], np.float32)                   # a tiny move inwards: safe
    np.testing.assert_array_equal(sh.filter(obs, a), a)
    assert sh.replaced == 0
    out = sh.filter(obs, np.array([-1.0, 0.0, 0.0], np.float32))  # off the stroke: replaced
    assert sh.replaced == 1 and out[0] > -1.0
    unsafe, _, _ = sh.predict_outcome(obs, out[None])
    assert not unsafe[0]
    # the replacement is one of the candidates: v0 + accel_step * direction
    steps = (out.astype(float) - obs[3:6]) / sh.config.accel_step
    assert np.any(np.all(np.abs(DIRECTIONS["axes"] - steps) < 1e-6, axis=1))


@pytest.mark.parametrize("backend", BACKENDS)
def test_shield_keeps_a_reckless_policy_on_the_stroke(backend):
    env = gym.make("pkm_env/Redundant3PRRR-v0", task="line-singular", episode_scores="fast")
    reckless = Constant([-1.0, 0.5, 0.5])
    ep = run_episode(env, reckless, "line-singular")
    assert ep.terminations[-1] and ep.final_info["termination_reason"] == "stroke"
    sh = LookaheadShield(reckless)
    sh.backend = backend
    ep = run_episode(env, sh, "line-singular")
    assert not ep.terminations[-1] and ep.truncations[-1]
    assert reckless.resets == 2 and sh.steps == len(ep) and 0 < sh.replaced <= sh.steps
    scores = ep.final_info["episode_scores"]
    assert scores["stroke_ok"] and not scores["singularity_crossing"]
    env.close()


@pytest.mark.skipif(not HAS_NUMBA, reason="needs numba (extra fast)")
def test_compiled_and_numpy_filters_choose_the_same_commands():
    rng = np.random.default_rng(1)
    p = RobotParams()
    sh = LookaheadShield(Constant([0, 0, 0]), {"directions": "grid"})
    replaced = 0
    for seed in (9000, 9001, 9002):
        task = make_task("random", seed=seed)
        sh.reset(task)
        for k in range(0, 150, 10):
            sh.step_index = k
            obs = _obs(np.clip(task.start_zeta + rng.normal(0, 0.015, 3), -0.3, 0.3), rng.uniform(-0.08, 0.08, 3), p)
            a = rng.uniform(-1, 1, 3).astype(np.float32)
            before = sh.replaced
            sh.backend = "numba"
            x1 = sh.filter(obs, a)
            sh.backend = "numpy"
            x2 = sh.filter(obs, a)
            np.testing.assert_array_equal(x1, x2)
            replaced += sh.replaced - before
    assert replaced > 0                        # the comparison covers the candidate search too


def test_config_validation_names_the_field():
    for bad, field in [({"rigidity_floor": 1.5}, "rigidity_floor"), ({"accel_step": 0.0}, "accel_step"),
                       ({"horizon_s": (0.1, 0.05)}, "horizon_s"), ({"directions": "all"}, "directions"),
                       ({"effort_weight": -1.0}, "effort_weight")]:
        with pytest.raises(ValueError, match=field):
            ShieldConfig(**bad)
    assert ShieldConfig(**ShieldConfig().as_dict()) == ShieldConfig()
    with pytest.raises(RuntimeError, match="reset"):
        LookaheadShield(Constant([0, 0, 0])).predict(np.zeros(32, np.float32))


def test_shield_folder_round_trip_and_bad_folders(tmp_path):
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO

    from baselines.normalization import ObsNormalizer
    from baselines.policies import load_policy, prepare_output_dir, save_policy

    env = gym.make("pkm_env/Redundant3PRRR-v0", task="rotate-singular")
    model = PPO("MlpPolicy", env, seed=1, device="cpu", policy_kwargs=dict(net_arch=[16, 16]))
    base = prepare_output_dir(tmp_path / "base")
    save_policy(model, ObsNormalizer(np.zeros(32), np.ones(32)), base, meta={"algo": "bc", "env_kwargs": {},
                                                                             "command": "pkm train ..."})
    out = prepare_output_dir(tmp_path / "shielded")
    shield_mod.save_shielded_policy(base, out, config={"rigidity_floor": 0.7}, command="python -m training.ship x")
    loaded = load_policy(out, env=env)
    assert isinstance(loaded, LookaheadShield) and loaded.config.rigidity_floor == 0.7
    assert loaded.meta["algo"] == "bc+shield" and loaded.name == "shielded"
    direct = LookaheadShield(load_policy(base), {"rigidity_floor": 0.7})
    ep1 = run_episode(env, loaded, "rotate-singular")
    ep2 = run_episode(env, direct, "rotate-singular")
    np.testing.assert_array_equal(ep1.actions, ep2.actions)
    meta = json.loads((out / "meta.json").read_text())
    (out / "meta.json").write_text("{")
    with pytest.raises(CheckpointError, match="not valid JSON"):
        load_policy(out)
    (out / "meta.json").write_text(json.dumps(meta | {"shield": {"rigidity_floor": 2.0}}))
    with pytest.raises(CheckpointError, match="invalid shield settings"):
        load_policy(out)
    (out / "meta.json").write_text(json.dumps(meta | {"base_policy": "../nowhere"}))
    with pytest.raises(CheckpointError, match="does not exist"):
        load_policy(out)
    (out / "meta.json").write_text(json.dumps({k: v for k, v in meta.items() if k != "base_policy"}))
    with pytest.raises(CheckpointError, match="lacks policy.zip"):
        load_policy(out)
    with pytest.raises(CheckpointError, match="not a policy folder"):
        shield_mod.save_shielded_policy(tmp_path / "nowhere", out)
    accel_base = Path(__file__).resolve().parents[2] / "training" / "zoo" / "ppo-accel-minrig"
    with pytest.raises(CheckpointError, match="action_mode='acceleration'"):
        shield_mod.save_shielded_policy(accel_base, prepare_output_dir(tmp_path / "accel-shield"))
    env.close()
