"""The native vector env against SyncVectorEnv of single envs, autoreset modes, scores, the SB3 adapter."""

import math
import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from pkm_env.envs import ENV_ID
from pkm_env.envs.redundant_3prrr import Redundant3PRRR
from pkm_env.envs.vector import Redundant3PRRRVectorEnv
from pkm_env.errors import InvalidInputError


def actions_for(n_steps, n_envs, seed):
    rng = np.random.default_rng(seed)
    t = np.arange(n_steps)[:, None, None] * 0.01
    f = rng.uniform(0.3, 2.0, (1, n_envs, 3))
    ph = rng.uniform(0, 2 * np.pi, (1, n_envs, 3))
    a = 0.8 * np.sin(2 * np.pi * f * t + ph)
    a[rng.random(a.shape) < 0.05] = 1.3            # some out-of-box entries
    return a.astype(np.float32)


@pytest.mark.parametrize("mode", ["next_step", "same_step"])
def test_native_equals_sync_vector_env(mode):
    n, steps = 3, 420                               # several episodes each, random tasks of 1-3 s
    kw = dict(task="random", episode_scores="fast")
    native = Redundant3PRRRVectorEnv(n, autoreset_mode=mode, **kw)
    sync_mode = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP}[mode]
    sync = SyncVectorEnv([lambda: Redundant3PRRR(**kw) for _ in range(n)], autoreset_mode=sync_mode)
    o1, _ = native.reset(seed=5)
    o2, _ = sync.reset(seed=5)
    np.testing.assert_array_equal(o1, o2)
    ends = 0
    for a in actions_for(steps, n, 9):
        r1, r2 = native.step(a), sync.step(a)
        for x, y in zip(r1[:4], r2[:4]):
            np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(r1[4]["cost"], r2[4]["cost"], rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(r1[4]["_cost"], r2[4]["_cost"])
        done = r1[2] | r1[3]
        ends += int(done.sum())
        if mode == "same_step" and done.any():
            for i in np.flatnonzero(done):
                np.testing.assert_allclose(r1[4]["final_obs"][i], r2[4]["final_obs"][i], rtol=1e-12, atol=1e-12)
            s1, s2 = r1[4]["final_info"], r2[4]["final_info"]
            if "episode_scores" in s2:
                for i in np.flatnonzero(s2["_episode_scores"]):
                    assert s1["episode_scores"]["min_rigidity"][i] == pytest.approx(
                        s2["episode_scores"]["min_rigidity"][i], rel=1e-12)
    assert ends >= 3


@pytest.mark.parametrize("dt, params", [(0.01, "with_friction"), (0.1, None)])
def test_native_blocks_and_vector_lanes_equal_single_envs(dt, params):
    """37 envs: a full block of the compiled step, vector lanes and a scalar tail; at dt = 0.1 s random
    task 0 turns by more than 0.1 rad within a step (the cos/sin fallback of the Taylor rotation). Against
    single envs (the scalar path, and their episode scores) and against the numpy backend, with and
    without joint friction."""
    from pkm_env.envs import numba_available

    n = 37
    kw = dict(task="random", episode_scores="fast", task_pool=8, dt=dt, robot_params=params)
    native = Redundant3PRRRVectorEnv(n, **kw)
    ref = Redundant3PRRRVectorEnv(n, **kw)
    ref._core.backend = "numpy"
    sync = SyncVectorEnv([lambda: Redundant3PRRR(**kw) for _ in range(n)])
    for env in (native, ref, sync):
        env.reset(seed=3)
    ends = scored = 0
    actions = actions_for(int(round(3.0 / dt)), n, 4)
    for a in np.where(actions > 1, actions, 0.1 * actions):    # mild (most episodes end by truncation), some clipped
        r1, r2 = native.step(a), sync.step(a)
        for x, y in zip(r1[:4], r2[:4]):
            np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-12)
        assert ("episode_scores" in r1[4]) == ("episode_scores" in r2[4])
        if "episode_scores" in r2[4]:                   # the batched fast scores = the single envs' ones
            s1, s2 = r1[4]["episode_scores"], r2[4]["episode_scores"]
            assert set(s1) == set(s2)
            np.testing.assert_array_equal(r1[4]["_episode_scores"], r2[4]["_episode_scores"])
            m = r2[4]["_episode_scores"]
            scored += int(m.sum())
            for key in s2:
                assert s1[key].dtype == s2[key].dtype, key
                np.testing.assert_allclose(s1[key][m].astype(float), s2[key][m].astype(float), rtol=1e-12,
                                           atol=1e-12, err_msg=key)
        if numba_available():
            r3 = ref.step(a)
            np.testing.assert_allclose(r1[0], r3[0], rtol=1e-5, atol=1e-6)
            np.testing.assert_allclose(r1[1], r3[1], rtol=1e-9, atol=1e-8)
            for key in ("cost", "peak_effort_ratio", "min_rigidity", "reward_speed", "reward_stroke"):
                np.testing.assert_allclose(r1[4][key], r3[4][key], rtol=1e-9, atol=1e-8, err_msg=key)
        ends += int((r1[2] | r1[3]).sum())
    assert ends >= n and scored >= 10


def test_make_vec_uses_the_native_entry_point():
    envs = gym.make_vec(ENV_ID, num_envs=4, task="line-singular")
    assert isinstance(envs.unwrapped, Redundant3PRRRVectorEnv)
    assert envs.unwrapped.max_episode_steps == 300
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (4, 32) and obs.dtype == np.float32
    assert envs.observation_space.contains(obs)
    obs, r, te, tr, info = envs.step(np.zeros((4, 3), np.float32))
    assert r.shape == (4,) and np.all(info["cost"] >= 0)


def test_truncation_scores_and_next_step_reset():
    env = Redundant3PRRRVectorEnv(2, task="rotate-singular", episode_scores="fast")
    env.reset(seed=0)
    a = np.zeros((2, 3), np.float32)
    for k in range(150):
        obs, r, te, tr, info = env.step(a)
    assert tr.all() and not te.any()
    assert info["_episode_scores"].all() and info["episode_scores"]["feasible"].all()
    single = Redundant3PRRR(task="rotate-singular")
    single.reset(seed=0)
    for k in range(150):
        *_, sinfo = single.step(a[0])
    for key, v in sinfo["episode_scores"].items():
        if isinstance(v, float) and math.isnan(v):
            assert np.isnan(info["episode_scores"][key]).all()
        else:
            assert info["episode_scores"][key][0] == pytest.approx(v, rel=1e-7, abs=1e-8)
    obs, r, te, tr, info = env.step(a)            # next_step: the reset step
    assert np.all(r == 0) and not (te | tr).any()
    assert np.all(obs[:, 21] == 0.0)               # progress back at 0


def test_bad_vector_arguments_and_actions():
    with pytest.raises(InvalidInputError, match="num_envs"):
        Redundant3PRRRVectorEnv(0)
    with pytest.raises(InvalidInputError, match="autoreset_mode"):
        Redundant3PRRRVectorEnv(2, autoreset_mode="disabled")
    env = Redundant3PRRRVectorEnv(2)
    env.reset(seed=0)
    with pytest.raises(InvalidInputError, match="actions"):
        env.step(np.array([[0, 0, np.nan], [0, 0, 0]]))
    with pytest.raises(InvalidInputError, match="actions"):
        env.step(np.zeros((3, 3)))


def test_vector_pickle_round_trip():
    env = Redundant3PRRRVectorEnv(3, task="random")
    env.reset(seed=1)
    acts = actions_for(40, 3, 2)
    for a in acts[:10]:
        env.step(a)
    clone = pickle.loads(pickle.dumps(env))
    for a in acts[10:]:
        x, y = env.step(a), clone.step(a)
        for p, q in zip(x[:4], y[:4]):
            np.testing.assert_array_equal(p, q)


def test_sb3_adapter():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import VecMonitor

    from pkm_env.envs.sb3 import make_sb3_vec_env

    venv = VecMonitor(make_sb3_vec_env(2, task="rotate-singular"), info_keywords=("cost",))
    venv.seed(3)
    obs = venv.reset()
    assert obs.shape == (2, 32)
    for k in range(150):
        obs, rew, dones, infos = venv.step(np.zeros((2, 3), np.float32))
        assert rew.dtype == np.float32 and all("cost" in i for i in infos)
    assert dones.all()
    for i in infos:
        assert i["TimeLimit.truncated"] is True
        assert i["terminal_observation"].shape == (32,) and i["terminal_observation"][21] == 1.0
        assert i["episode_scores"]["feasible"] in (True, False)
        assert "episode" in i                            # VecMonitor saw the episode end
    assert obs[0, 21] == 0.0                             # already reset (same-step)
    with pytest.raises(InvalidInputError, match="same_step"):
        from pkm_env.envs.sb3 import SB3VecEnvAdapter
        SB3VecEnvAdapter(Redundant3PRRRVectorEnv(2))


def test_sb3_ppo_learns_through_the_adapter():
    """A smoke run: SB3's PPO accepts the adapter and collects complete episodes (150 steps) through it."""
    sb3 = pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import VecMonitor

    from pkm_env.envs.sb3 import make_sb3_vec_env

    venv = VecMonitor(make_sb3_vec_env(4, task="rotate-singular"), info_keywords=("cost",))
    model = sb3.PPO("MlpPolicy", venv, n_steps=160, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(640)
    assert model.num_timesteps == 640
    assert len(model.ep_info_buffer) >= 4 and all(e["l"] <= 150 for e in model.ep_info_buffer)
    assert all("cost" in e for e in model.ep_info_buffer)


def test_vector_exact_scores_equal_fast_scores():
    acts = actions_for(150, 2, 4) * 0.3
    infos = {}
    for mode in ("exact", "fast"):
        env = Redundant3PRRRVectorEnv(2, task="rotate-singular", episode_scores=mode)
        env.reset(seed=0)
        for a in acts:
            *_, info = env.step(a)
        assert info["_episode_scores"].all()
        infos[mode] = info["episode_scores"]
    for key, v in infos["exact"].items():
        if key.startswith("_") or key.startswith("disturbed"):
            continue
        np.testing.assert_allclose(infos["fast"][key].astype(float), v.astype(float), rtol=1e-7, atol=1e-8,
                                   err_msg=key)


def _assert_info_equal(i1, i2, path="info"):
    """Every entry of the info dicts ``i1`` and ``i2`` is equal, bit for bit (dtype included)."""
    assert list(i1) == list(i2), path
    for key, v2 in i2.items():
        v1 = i1[key]
        if isinstance(v2, dict):
            _assert_info_equal(v1, v2, f"{path}[{key}]")
        elif key == "final_obs":
            for a, b in zip(v1, v2):
                assert (a is None and b is None) or np.array_equal(a, b), f"{path}[{key}]"
        else:
            assert v1.dtype == v2.dtype, f"{path}[{key}]"
            np.testing.assert_array_equal(v1, v2, err_msg=f"{path}[{key}]")


@pytest.mark.parametrize("backend, mode", [("numba", "next_step"), ("numba", "same_step"), ("numpy", "next_step")])
def test_bank_resets_equal_the_task_resets_bit_for_bit(backend, mode):
    """The vector env resets its envs from the task bank's rows in one call (no Task objects), draws
    their tasks from uniform draws taken ahead and gathers the episode scores in one call. Against the
    same vector env resetting through the rows' Task objects one at a time (``Core.reset``, as the
    single env) with the numpy scores: the same observations, rewards, flags and infos bit for bit over
    many autoresets (uniform random actions: terminations as well as truncations). Against single envs
    with the same seeds (SyncVectorEnv): the same task at every reset (their generators' draws)."""
    from pkm_env.envs import numba_available

    if backend == "numba" and not numba_available():
        pytest.skip("numba backend not available")
    n, steps = (40, 450) if backend == "numba" else (5, 260)
    kw = dict(task="random", episode_scores="fast", autoreset_mode=mode)
    native, ref = Redundant3PRRRVectorEnv(n, **kw), Redundant3PRRRVectorEnv(n, **kw)
    if native._tasks.lazy:
        pytest.skip("no compiled task bank (no numba): every env resets through Task objects")
    rc = ref._core
    rc.reset_rows = lambda idx, bank, rows: rc.reset(idx, [bank.task(int(r)) for r in rows])
    rc._score_blocks = rc._score_blocks_numpy
    if backend == "numpy":
        native._core.backend = rc.backend = "numpy"
    o1, i1 = native.reset(seed=11)
    o2, i2 = ref.reset(seed=11)
    np.testing.assert_array_equal(o1, o2)
    _assert_info_equal(i1, i2)
    seeds = [[t.seed] for t in native._core.tasks]           # each env's sequence of tasks
    rng = np.random.default_rng(0)
    terminations = 0
    for k in range(steps):
        a = rng.uniform(-1, 1, (n, 3)) if k % 4 == 0 else rng.uniform(-0.2, 0.2, (n, 3))
        r1, r2 = native.step(a), ref.step(a)
        for x, y in zip(r1[:4], r2[:4]):
            np.testing.assert_array_equal(x, y)
        _assert_info_equal(r1[4], r2[4])
        for i in np.flatnonzero(native._core.step_idx == 0):  # reset in this step
            seeds[i].append(native._core.tasks[i].seed)
        terminations += int(r1[2].sum())
    assert sum(len(s) - 1 for s in seeds) >= n and terminations >= 3
    for i in range(0, n, 7):            # a single env with the same seed draws the same tasks
        single = Redundant3PRRR(task="random")
        got = [single.reset(seed=11 + i)[1]["task_seed"]] + [single.reset()[1]["task_seed"] for _ in seeds[i][1:]]
        assert got == seeds[i]
    i = int(np.flatnonzero(native._core.tasks.row >= 0)[0])       # a bank row: its Task built on request
    t1, t2 = native._core.tasks[i], rc.tasks[i]
    assert t1.seed == t2.seed
    for f in ("duration", "X_start", "X_end", "start_zeta", "branch_sign", "branch_bound"):
        np.testing.assert_array_equal(getattr(t1, f), getattr(t2, f))
