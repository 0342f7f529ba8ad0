"""The single env: API checkers, motion, scores, determinism, pickling, rendering."""

import math
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest

import pkm_env
from pkm_env.envs import ENV_ID, SafetyCostWrapper, register_envs
from pkm_env.envs.redundant_3prrr import Redundant3PRRR, draw_training_seed
from pkm_env.errors import InvalidInputError
from pkm_env.scores import score_motion
from pkm_env.tasks import HELDOUT_SEEDS, make_task


def smooth_actions(n, seed, amp=0.6):
    """A smooth, seeded action sequence (n, 3) in [-amp, amp]."""
    rng = np.random.default_rng(seed)
    t = np.arange(n)[:, None] * 0.01
    f, ph = rng.uniform(0.3, 1.5, 3), rng.uniform(0, 2 * np.pi, 3)
    return (amp * np.sin(2 * np.pi * f * t + ph)).astype(np.float32)


def run_episode(env, actions, **reset_kw):
    obs, _ = env.reset(**reset_kw)
    out = [obs]
    for a in actions:
        obs, r, te, tr, info = env.step(a)
        out.append((obs, r, te, tr, info))
        if te or tr:
            break
    return out


# ------------------------------------------------------------------ checkers
def test_gymnasium_check_env_no_warnings():
    from gymnasium.utils.env_checker import check_env

    env = gym.make(ENV_ID, task="random", render_mode="rgb_array")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert [str(w.message) for w in caught] == []


def test_sb3_check_env_no_warnings():
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = Redundant3PRRR(task="random")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_checker.check_env(env, warn=True)
    assert [str(w.message) for w in caught] == []


def test_registration_idempotent_and_spec():
    register_envs()
    register_envs()
    spec = gym.spec(ENV_ID)
    assert spec.max_episode_steps == 300
    assert spec.vector_entry_point == "pkm_env.envs.vector:Redundant3PRRRVectorEnv"
    env = gym.make(ENV_ID)
    # the longest random task fits the registered limit at the default dt
    assert math.ceil(3.0 / env.unwrapped.dt) <= spec.max_episode_steps


# ------------------------------------------------------------------ motion and physics
def test_zeta_motion_is_smooth_and_efforts_are_inverse_dynamics():
    env = Redundant3PRRR(task="line-singular", episode_scores="exact")       # records the motion
    robot = env.robot
    env.reset(seed=0)
    actions = smooth_actions(40, 3)
    actions[5] = [1.0, -1.0, 0.5]             # a command jump: zetadot must still ramp
    infos = [env.step(a)[4] for a in actions]
    t, zeta, zd, zdd = env.motion()
    n = 40 * 10 + 1
    t, zeta, zd, zdd = t[:n], zeta[:n], zd[:n], zdd[:n]
    # zetadot is continuous (no jump larger than one ramp sample) and zeta integrates it
    vmax, dt = robot.params.zeta_speed_limit, env.dt
    assert np.max(np.abs(np.diff(zd, axis=0))) <= 2 * vmax * 1e-3 / dt + 1e-12
    np.testing.assert_allclose(np.diff(zeta, axis=0) / 1e-3, 0.5 * (zd[1:] + zd[:-1]), atol=1e-12)
    np.testing.assert_allclose(np.diff(zd, axis=0) / 1e-3, zdd[1:], atol=1e-9)
    # each step's peak effort ratio is the max of robot.inverse_dynamics over its 10 sub-samples
    X, Xd, Xdd = env.task.pose(t)
    eff = robot.inverse_dynamics(X, Xd, Xdd, zeta, zd, zdd)
    ratio = np.abs(eff) / robot.params.effort_limit_array
    for k, info in enumerate(infos):
        peak = ratio[10 * k + 1: 10 * k + 11].max()
        if k == 0:
            peak = max(peak, ratio[0].max())
        assert info["peak_effort_ratio"] == pytest.approx(min(peak, 10.0), rel=1e-9)
        kap = robot.rigidity(X[10 * k + 1: 10 * k + 11], zeta[10 * k + 1: 10 * k + 11]).min()
        assert info["min_rigidity"] == pytest.approx(kap, abs=1e-7)


def test_reward_terms_and_cost():
    env = Redundant3PRRR(task="rotate-singular", reward_weights={"effort_shaping": 0.5})
    env.reset(seed=0)
    for a in smooth_actions(50, 5, amp=1.0):
        _, r, te, tr, info = env.step(a)
        terms = [v for k, v in info.items() if k.startswith("reward_")]
        assert len(terms) == 10           # the 10 terms of the docstring table
        assert r == pytest.approx(sum(terms), abs=1e-12)
        assert info["cost"] >= 0.0
        assert info["cost"] == pytest.approx(info["cost_effort"] + info["cost_rigidity"])
        assert info["reward_effort_shaping"] == pytest.approx(-0.5 * info["peak_effort_ratio"] ** 2)
        if te or tr:
            break


def test_truncation_at_path_end_and_exact_scores():
    env = Redundant3PRRR(task="rotate-singular", episode_scores="exact")
    out = run_episode(env, np.zeros((400, 3), np.float32), seed=0)
    assert len(out) - 1 == 150
    _, _, te, tr, info = out[-1]
    assert tr and not te
    t, zeta, zd, zdd = env.motion()
    assert t[-1] == pytest.approx(1.5) and np.all(zd == 0)
    ref = score_motion(env.robot, env.task, t, zeta, zd, zdd, disturbance=False).as_dict()
    assert info["episode_scores"] == pytest.approx(ref, nan_ok=True)
    with pytest.raises(InvalidInputError, match="exact"):
        Redundant3PRRR().motion()


def reconstruct(task, start_zeta, actions, vmax, dt=0.01):
    """The 1 ms motion of piecewise-linear zetadot commands, written independently of the env."""
    t = task.sample_times(1e-3)
    v = np.vstack([np.zeros(3), np.clip(actions, -1, 1) * vmax])      # command at each step boundary
    acc = np.diff(v, axis=0) / dt
    k = np.clip(np.ceil(np.round(t / dt, 9)).astype(int) - 1, 0, len(acc) - 1)
    z_start = start_zeta + np.vstack([np.zeros(3), np.cumsum(0.5 * (v[1:] + v[:-1]) * dt, axis=0)])
    tau = (t - k * dt)[:, None]
    return t, z_start[k] + v[k] * tau + 0.5 * acc[k] * tau**2, v[k] + acc[k] * tau, acc[k]


@pytest.mark.parametrize("task_id", ["rotate-singular", "random"])
def test_episode_scores_equal_score_motion(task_id):
    opts = {"task_seed": 77} if task_id == "random" else None
    actions = smooth_actions(300, 11, amp=0.35)
    results = {}
    for mode in ("exact", "fast"):
        env = Redundant3PRRR(task=task_id, episode_scores=mode)
        out = run_episode(env, actions, seed=0, options=opts)
        _, _, te, tr, info = out[-1]
        assert tr and not te, info.get("termination_reason")
        results[mode] = info["episode_scores"]
        n_steps = len(out) - 1
    task = env.task
    assert n_steps == math.ceil(task.duration / 0.01 - 1e-9)
    t, zeta, zd, zdd = reconstruct(task, task.start_zeta, actions[:n_steps], env.robot.params.zeta_speed_limit)
    ref = score_motion(env.robot, task, t, zeta, zd, zdd, disturbance=False).as_dict()
    for mode, got in results.items():
        assert set(got) == set(ref)
        for key, v in ref.items():
            if isinstance(v, bool):
                assert got[key] == v, (mode, key)
            elif math.isnan(v):
                assert math.isnan(got[key])
            else:
                assert got[key] == pytest.approx(v, rel=1e-7, abs=1e-8), (mode, key)


def test_termination_on_stroke_exit():
    env = Redundant3PRRR(task="rotate-singular")
    obs, _ = env.reset(seed=0)
    towards_end = np.sign(obs[:3]).astype(np.float32)      # drive every zeta towards its nearest stroke end
    for _ in range(200):
        obs, r, te, tr, info = env.step(towards_end)
        if te or tr:
            break
    assert te and not tr
    assert info["termination_reason"] in ("stroke", "unreachable")
    assert info["reward_termination"] == -20.0
    assert info["episode_scores"]["feasible"] is False       # the scores of the motion so far (test_task_bank.py)


# ------------------------------------------------------------------ actions
def test_bad_and_clipped_actions():
    env = Redundant3PRRR()
    env.reset(seed=0)
    for bad in ([np.nan, 0, 0], [0, np.inf, 0], [0, 0], "abc"):
        with pytest.raises((InvalidInputError, ValueError), match="action"):
            env.step(bad)
    _, _, _, _, info = env.step(np.array([2.0, -3.0, 0.5], np.float32))
    assert info["action_clipped"] == 2 and info["action_clipped_total"] == 2
    assert env.get_state()["zd"] == pytest.approx(np.array([1.0, -1.0, 0.5]) * env.robot.params.zeta_speed_limit)
    _, _, _, _, info = env.step(np.array([1.5, 0.0, 0.0], np.float32))
    assert info["action_clipped"] == 1 and info["action_clipped_total"] == 3


@pytest.mark.parametrize("kwargs, match", [({"task": "nope"}, "task"), ({"dt": 0.0105}, "dt"),
                                           ({"reward_weights": {"speeed": 1.0}}, "reward_weights"),
                                           ({"episode_scores": "approx"}, "episode_scores"),
                                           ({"crosscheck": "mujoco"}, "crosscheck"),
                                           ({"render_mode": "ansi"}, "render_mode")])
def test_bad_arguments(kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        Redundant3PRRR(**kwargs)


def test_reset_options_and_training_seeds():
    env = Redundant3PRRR(task="rotate-singular")
    _, info = env.reset(seed=0, options={"task": "random", "task_seed": 10005})
    assert info["task_id"] == "random" and info["task_seed"] == 10005
    with pytest.raises(InvalidInputError, match="options"):
        env.reset(options={"tsk": "random"})
    rng = np.random.default_rng(0)
    seeds = [draw_training_seed(rng) for _ in range(2000)]
    assert not any(s in HELDOUT_SEEDS for s in seeds)
    task = make_task("line-singular")
    _, info = env.reset(options={"task": task})
    assert env.task is task
    pooled = Redundant3PRRR(task="random", task_pool=3)
    pooled.reset(seed=0)
    tasks = {pooled.reset()[1]["task_seed"]: pooled.task for _ in range(12)}
    assert set(tasks) <= {0, 1, 2}
    assert pooled.task is pooled._tasks.get("random", pooled.task.seed)       # built once, then reused
    with pytest.raises(InvalidInputError, match="task_pool"):
        Redundant3PRRR(task_pool=0)


# ------------------------------------------------------------------ determinism, state, pickle
def test_seeded_determinism():
    actions = smooth_actions(300, 2, amp=0.5)
    a = run_episode(Redundant3PRRR(task="random"), actions, seed=42)
    b = run_episode(Redundant3PRRR(task="random"), actions, seed=42)
    c = run_episode(Redundant3PRRR(task="random"), actions, seed=43)
    np.testing.assert_array_equal(a[0], b[0])
    assert not np.array_equal(a[0], c[0])
    assert len(a) == len(b)
    for x, y in zip(a[1:], b[1:]):
        np.testing.assert_array_equal(x[0], y[0])
        assert x[1:4] == y[1:4]
        assert x[4].keys() == y[4].keys()


def test_get_set_state_and_pickle_round_trip():
    env = Redundant3PRRR(task="random")
    env.reset(seed=3)
    actions = smooth_actions(60, 4)
    for a in actions[:20]:
        env.step(a)
    state = env.get_state()
    clone = pickle.loads(pickle.dumps(env))
    first = [env.step(a)[:4] for a in actions[20:]]
    env.set_state(state)
    again = [env.step(a)[:4] for a in actions[20:]]
    cloned = [clone.step(a)[:4] for a in actions[20:]]
    for x, y, z in zip(first, again, cloned):
        np.testing.assert_array_equal(x[0], y[0])
        np.testing.assert_array_equal(x[0], z[0])
        assert x[1:] == y[1:] == z[1:]


# ------------------------------------------------------------------ wrappers, rendering
def test_safety_cost_wrapper_six_tuple():
    env = SafetyCostWrapper(gym.make(ENV_ID))
    env.reset(seed=0)
    out = env.step(np.array([0.3, -0.2, 0.1], np.float32))
    assert len(out) == 6
    obs, reward, cost, te, tr, info = out
    assert cost == info["cost"] and cost >= 0.0


def test_rgb_array_frame():
    pytest.importorskip("pygame")
    from pkm_env.envs.rendering import HEIGHT, WIDTH

    env = Redundant3PRRR(task="line-singular", render_mode="rgb_array")
    env.reset(seed=0)
    f0 = env.render()
    for a in smooth_actions(30, 1, amp=1.0):
        env.step(a)
    f1 = env.render()
    assert f0.shape == (HEIGHT, WIDTH, 3) and f0.dtype == np.uint8
    assert len(np.unique(f0.reshape(-1, 3), axis=0)) >= 6          # background, guides, links, end-effector...
    assert np.mean(np.any(f0 != 255, axis=-1)) > 0.02               # not blank
    assert np.any(f0 != f1)                                        # the robot moved
    clone = pickle.loads(pickle.dumps(env))
    assert clone.render().shape == f0.shape
    env.close()


# ------------------------------------------------------------------ backends, cross-check
def test_numba_trig_free_helpers():
    """The compiled step's replacements of cos(acos(r) / 3) and of cos/sin along a step are accurate."""
    pytest.importorskip("numba")
    from numba import njit

    from pkm_env.evaluator import numba_backend as nb

    @njit
    def run(r, a_ref, a):
        y = np.empty(r.size)
        u = np.empty(a.size, np.complex128)
        for i in range(r.size):
            y[i] = nb.cos_acos_3(r[i])
        ex, ey = math.cos(a_ref), math.sin(a_ref)
        for i in range(a.size):
            x, z = nb.rotate(ex, ey, a[i] - a_ref)
            u[i] = complex(x, z)
        return y, u

    r = np.concatenate([np.linspace(-1, 1, 20001), -1 + np.logspace(-16, -1, 100), 1 - np.logspace(-16, -1, 100)])
    a = 0.7 + np.linspace(-0.1, 0.1, 2001)                  # the Taylor range (the step uses cos/sin beyond)
    y, u = run(r, 0.7, a)
    np.testing.assert_allclose(y, np.cos(np.arccos(r) / 3), rtol=0, atol=1e-13)
    np.testing.assert_allclose(u, np.exp(1j * a), rtol=0, atol=1e-15)


def test_numba_and_numpy_backends_agree():
    pytest.importorskip("numba")
    from pkm_env.envs import numba_available

    if not numba_available():
        pytest.skip("numba backend disabled (PKM_ENV_BACKEND=numpy)")
    envs = [Redundant3PRRR(task="random", episode_scores="fast") for _ in range(2)]
    envs[1]._core.backend = "numpy"
    assert envs[0]._core.backend == "numba"
    actions = smooth_actions(400, 8, amp=1.2)                # saturating: clipping, high efforts, terminations
    obs = [e.reset(seed=21)[0] for e in envs]
    np.testing.assert_allclose(obs[0], obs[1], rtol=1e-6, atol=1e-7)
    ends = 0
    for a in actions:
        r = [e.step(a) for e in envs]
        np.testing.assert_allclose(r[0][0], r[1][0], rtol=1e-5, atol=1e-6)      # float32 observations
        assert r[0][1] == pytest.approx(r[1][1], rel=1e-9, abs=1e-9)
        assert r[0][2:4] == r[1][2:4]
        for key, v in r[1][4].items():
            if isinstance(v, float):
                assert r[0][4][key] == pytest.approx(v, rel=1e-9, abs=1e-8), key
            elif not isinstance(v, dict):
                assert r[0][4][key] == v, key
        if r[0][2] or r[0][3]:
            ends += 1
            for e in envs:
                e.reset()
    assert ends >= 2


@pytest.mark.parametrize("task_id", ["rotate-singular", "line-singular"])
def test_pymunk_crosscheck_in_the_env(task_id):
    """The efforts the pymunk engine needs along the agent's motion agree with the model (5e-4 of peak)."""
    env = gym.make(ENV_ID, task=task_id, crosscheck="pymunk")
    env.reset(seed=0)
    for k in range(30):
        a = np.array([0.5 * np.sin(0.1 * k), -0.4, 0.3 * np.cos(0.2 * k)], np.float32)
        *_, info = env.step(a)
    assert "crosscheck_error" not in info
    assert info["crosscheck_effort_rel_diff"].shape == (6,)
    assert info["crosscheck_effort_rel_diff_max"] < 5e-4, info["crosscheck_effort_rel_diff"]
    assert info["crosscheck_pose_gap_mm"] < 0.01 and info["crosscheck_pose_gap_deg"] < 0.01
    # the check can fail: an engine whose reflected zeta drive mass is 1 % off is seen
    from pkm_env.envs._crosscheck import PymunkCrossCheck

    wrong = Redundant3PRRR(task=task_id, crosscheck="pymunk")
    p = wrong.robot.params
    engine = pkm_env.Robot(p.replace(drive_mass_zeta=1.01 * p.drive_mass_zeta))
    wrong._crosscheck = PymunkCrossCheck(wrong.robot, wrong._core, engine_robot=engine)
    wrong.reset(seed=0)
    for k in range(30):
        *_, info = wrong.step(np.array([0.5 * np.sin(0.1 * k), -0.4, 0.3 * np.cos(0.2 * k)], np.float32))
    assert info["crosscheck_effort_rel_diff_max"] > 5e-3
