"""The task bank: seeds, cache file (key, corruption, concurrent builds), and the envs drawing from it."""

import multiprocessing as mp
import os
import time
import warnings
import zlib

import numpy as np
import pytest

from pkm_env import Robot, start_search, task_bank, task_rule, tasks
from pkm_env.envs.redundant_3prrr import Redundant3PRRR, draw_training_seed
from pkm_env.envs.vector import Redundant3PRRRVectorEnv
from pkm_env.errors import InvalidInputError
from pkm_env.params import RobotParams
from pkm_env.scores import SCORE_KEYS
from pkm_env.task_bank import TaskBank, training_index, training_seeds

PARAMS = RobotParams.prototype()
EXCLUDED = set(tasks.HELDOUT_SEEDS) | set(tasks.VALIDATION_SEEDS)


def row_of(task):
    return [task.seed, task.duration, *task.X_start, *task.X_end, *task.start_zeta, task.branch_sign,
            task.branch_bound, task.other_branch_bound]


def fake_rows(params, seeds):
    """A stand-in builder (the storage tests need big banks, not real tasks)."""
    out = np.zeros((len(seeds), len(task_bank.COLUMNS)))
    out[:, 0], out[:, 1], out[:, 11] = seeds, 1.0, 1.0
    return out


# ------------------------------------------------------------------ seeds
def test_training_seeds_skip_exactly_the_validation_and_held_out_seeds():
    seeds = training_seeds(np.arange(20000))
    assert not EXCLUDED & set(seeds.tolist())
    assert np.all(np.diff(seeds) >= 1)
    assert set(range(seeds[-1] + 1)) - set(seeds.tolist()) == EXCLUDED       # nothing else skipped
    assert [training_index(int(s)) for s in seeds[::97]] == list(range(0, 20000, 97))
    assert training_index(9050) == training_index(10000) == -1
    rng = np.random.default_rng(1)
    assert not EXCLUDED & {draw_training_seed(rng, pool=12000) for _ in range(3000)}


def test_validation_range_is_the_one_training_uses():
    evaluate = pytest.importorskip("training.evaluate")
    assert evaluate.VALIDATION_SEEDS == tasks.VALIDATION_SEEDS


def test_a_bank_past_the_excluded_ranges_holds_none_of_them(tmp_path, monkeypatch):
    monkeypatch.setattr(start_search, "random_task_rows", fake_rows)
    bank = TaskBank(size=10300, cache_dir=tmp_path, progress=False)
    assert not EXCLUDED & set(bank.seeds.tolist()) and len(set(bank.seeds.tolist())) == 10300
    assert bank.task_for_seed(9050) is None and bank.task_for_seed(10099) is None
    assert bank.task(9000).seed == 9100


# ------------------------------------------------------------------ content, file
def test_bank_rows_are_the_tasks_of_their_seeds(tmp_path):
    bank = TaskBank(size=40, cache_dir=tmp_path, progress=False)
    assert isinstance(bank.rows, np.memmap) and not bank.rows.flags.writeable
    assert bank.path.parent == tmp_path and bank.path.name == f"task-bank-{task_bank.bank_key(PARAMS)}.npy"
    for i in (0, 17, 39):
        t = bank.task(i)
        assert t is bank.task(i)                                    # built once
        np.testing.assert_array_equal(row_of(t), row_of(tasks.make_task("random", seed=i)))
        ref = tasks.reference_random_task(PARAMS, i)               # the independent grid search
        assert t.branch_sign == ref.branch_sign and t.branch_bound == pytest.approx(ref.branch_bound, abs=1e-3)
    # a smaller request uses the file's first rows, a larger one grows it (same first rows)
    small = TaskBank(size=10, cache_dir=tmp_path, progress=False)
    np.testing.assert_array_equal(small.rows, bank.rows[:10])
    big = TaskBank(size=60, cache_dir=tmp_path, progress=False)
    np.testing.assert_array_equal(big.rows[:40], bank.rows)
    assert np.load(bank.path).shape == (61, len(task_bank.COLUMNS))


def test_cache_folder_argument_environment_and_default(tmp_path, monkeypatch):
    assert task_bank.resolve_cache_dir(tmp_path / "x") == tmp_path / "x"
    monkeypatch.setenv(task_bank.CACHE_ENV, str(tmp_path / "env"))
    assert task_bank.resolve_cache_dir() == tmp_path / "env"
    monkeypatch.delenv(task_bank.CACHE_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert task_bank.resolve_cache_dir() == tmp_path / "xdg" / "pkm-env"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert task_bank.resolve_cache_dir() == tmp_path / "home" / ".cache" / "pkm-env"


def test_the_key_follows_geometry_and_rule_and_a_new_key_rebuilds(tmp_path, monkeypatch):
    key = task_bank.bank_key(PARAMS)
    assert task_bank.bank_key(RobotParams.with_friction()) == key          # masses, friction: same tasks
    assert task_bank.bank_key(PARAMS.replace(l2=0.2)) != key
    monkeypatch.setattr(task_rule, "_RANDOM_MIN_BOUND", 0.06)          # the rule (pkm_env.task_rule)
    assert task_bank.bank_key(PARAMS) != key
    monkeypatch.undo()
    a = TaskBank(size=8, cache_dir=tmp_path, progress=False)
    monkeypatch.setattr(start_search, "RULE_VERSION", start_search.RULE_VERSION + 1)
    b = TaskBank(size=8, cache_dir=tmp_path, progress=False)
    assert a.path != b.path and a.path.exists() and b.path.exists()
    # a file of another key under this key's name is not used
    os.replace(a.path, b.path)
    with pytest.warns(RuntimeWarning, match="header"):
        c = TaskBank(size=8, cache_dir=tmp_path, progress=False)
    np.testing.assert_array_equal(c.rows, a.rows)


@pytest.mark.parametrize("damage", ["truncate", "flip", "garbage", "seeds"])
def test_a_corrupt_file_is_rebuilt_with_a_warning_and_never_used(tmp_path, damage):
    good = np.array(TaskBank(size=12, cache_dir=tmp_path, progress=False).rows)
    path = tmp_path / f"task-bank-{task_bank.bank_key(PARAMS)}.npy"
    data = bytearray(path.read_bytes())
    if damage == "truncate":
        data = data[: len(data) - 50]
    elif damage == "flip":
        data[-30] ^= 0x40                               # one bit of a task's row
    elif damage == "garbage":
        data = bytearray(b"not a bank at all" * 10)
    else:                                               # a consistent file whose seeds are wrong
        arr = np.load(path)
        arr[1:, 0] += 9000
        arr[0, 3] = zlib.crc32(np.ascontiguousarray(arr[1:]).tobytes())
        np.save(path, arr)
        data = bytearray(path.read_bytes())
    path.write_bytes(bytes(data))
    task_bank._BANKS.clear()
    with pytest.warns(RuntimeWarning, match="corrupt"):
        bank = TaskBank(size=12, cache_dir=tmp_path, progress=False)
    np.testing.assert_array_equal(bank.rows, good)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        np.testing.assert_array_equal(TaskBank(size=12, cache_dir=tmp_path, progress=False).rows, good)


def _build_in_process(args):
    folder, barrier = args
    barrier.wait()
    bank = TaskBank(size=300, cache_dir=folder, progress=False)
    return zlib.crc32(np.ascontiguousarray(bank.rows).tobytes()), str(bank.path)


def test_two_processes_building_at_once_end_with_the_same_valid_bank(tmp_path):
    ctx = mp.get_context("spawn")
    with ctx.Manager() as manager:
        barrier = manager.Barrier(2)
        with ctx.Pool(2) as pool:
            out = pool.map(_build_in_process, [(str(tmp_path), barrier)] * 2)
    assert out[0] == out[1]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        bank = TaskBank(size=300, cache_dir=tmp_path, progress=False)
    assert zlib.crc32(np.ascontiguousarray(bank.rows).tobytes()) == out[0][0]
    assert not list(tmp_path.glob("*.tmp")) and not list(tmp_path.glob("*.lock"))


def test_a_held_lock_is_waited_for_a_bounded_time_and_a_stale_one_removed(tmp_path):
    lock = tmp_path / f"task-bank-{task_bank.bank_key(PARAMS)}.npy.lock"
    lock.write_text("")                                 # a live builder that never finishes
    t0 = time.monotonic()
    bank = TaskBank(size=6, cache_dir=tmp_path, progress=False, lock_timeout=0.5)
    assert 0.4 < time.monotonic() - t0 < 30 and len(bank.rows) == 6
    bank.path.unlink()
    lock.write_text("")
    os.utime(lock, (time.time() - 100, time.time() - 100))   # a builder that died long ago
    TaskBank(size=6, cache_dir=tmp_path, progress=False, lock_timeout=5.0)
    assert not lock.exists()


def test_bad_arguments(tmp_path):
    with pytest.raises(InvalidInputError, match="size"):
        TaskBank(size=0, cache_dir=tmp_path)
    with pytest.raises(InvalidInputError, match="task_bank"):
        Redundant3PRRR(task="random", task_bank=-1)
    with pytest.raises(InvalidInputError, match="task_bank_dir"):
        Redundant3PRRR(task="random", task_bank_dir=3)


def test_command_line_builds_a_bank(tmp_path, capsys):
    task_bank.main(["--size", "5", "--cache-dir", str(tmp_path)])
    assert "5 tasks" in capsys.readouterr().out
    assert TaskBank(size=5, cache_dir=tmp_path, progress=False).path.exists()


# ------------------------------------------------------------------ envs
def test_random_resets_draw_from_the_bank_deterministically(tmp_path):
    env = Redundant3PRRR(task="random", task_bank=32, task_bank_dir=tmp_path)
    env.reset(seed=4)
    if env._tasks.lazy:            # PKM_ENV_BACKEND=numpy: the same draws, built one by one (the test below)
        pytest.skip("no compiled task bank (no numba): every task is built at its draw")
    bank = env._tasks.bank
    seen = []
    for _ in range(20):
        _, info = env.reset()
        assert env.task is bank.task(training_index(info["task_seed"]))       # the bank's object: no build
        seen.append(info["task_seed"])
    assert set(seen) <= set(bank.seeds.tolist()) and len(set(seen)) > 5
    other = Redundant3PRRR(task="random", task_bank=32, task_bank_dir=tmp_path)
    other.reset(seed=4)
    assert [other.reset()[1]["task_seed"] for _ in range(20)] == seen


def test_every_task_option_still_builds_its_own_task(tmp_path):
    env = Redundant3PRRR(task="random", task_bank=16, task_bank_dir=tmp_path)
    _, info = env.reset(seed=0, options={"task_seed": 10005})          # held-out: outside the bank
    assert info["task_seed"] == 10005
    np.testing.assert_array_equal(row_of(env.task), row_of(tasks.make_task("random", seed=10005)))
    _, info = env.reset(options={"task": "line-singular"})
    assert env.task is tasks.make_task("line-singular")
    pooled = Redundant3PRRR(task="random", task_bank=16, task_bank_dir=tmp_path, task_pool=40)
    pooled.reset(seed=1)
    seeds = {pooled.reset()[1]["task_seed"] for _ in range(150)}
    assert seeds <= set(training_seeds(np.arange(40)).tolist()) and max(seeds) >= 16   # past the bank too
    for s in seeds:
        np.testing.assert_array_equal(row_of(pooled._tasks.get("random", s)),
                                      row_of(tasks.make_task("random", seed=s)))
    nobank = Redundant3PRRR(task="random", task_bank=0)
    _, info = nobank.reset(seed=2)
    assert nobank._tasks.bank is None and info["task_seed"] not in EXCLUDED
    assert nobank.task.start_zeta.shape == (3,)


def test_vector_env_draws_as_single_envs(tmp_path):
    kw = dict(task="random", task_bank=64, task_bank_dir=tmp_path)
    venv = Redundant3PRRRVectorEnv(6, **kw)
    venv.reset(seed=10)
    singles = [Redundant3PRRR(**kw) for _ in range(6)]
    for i, e in enumerate(singles):
        e.reset(seed=10 + i)
    assert [t.seed for t in venv._core.tasks] == [e.task.seed for e in singles]


# ------------------------------------------------------------------ scores after a termination
def _run_to_termination(env):
    obs, _ = env.reset(seed=0)
    towards_end = np.sign(obs[:3]).astype(np.float32)
    for _ in range(300):
        obs, _, te, tr, info = env.step(towards_end)
        if te or tr:
            return te, info
    raise AssertionError("no termination")


@pytest.mark.parametrize("mode", ["fast", "exact"])
def test_episode_scores_after_a_termination(mode):
    env = Redundant3PRRR(task="rotate-singular", episode_scores="exact")     # records the motion
    te, info = _run_to_termination(env)
    assert te
    t, z, zd, zdd = env.motion()
    keep = t <= env._core.step_idx[0] * env.dt + 1e-9                        # the motion performed
    t, z, zd, zdd = t[keep], z[keep], zd[keep], zdd[keep]
    robot = Robot()
    X, Xd, Xdd = env.task.pose(t)
    reach = np.all(robot.reachability_margin(X, z) >= 0, -1)
    kappa = np.zeros(len(t))
    kappa[reach] = robot.rigidity(X[reach], z[reach])
    ratio = np.abs(robot.inverse_dynamics(X[reach], Xd[reach], Xdd[reach], z[reach], zd[reach],
                                          zdd[reach])) / robot.params.effort_limit_array
    peak = ratio.max() if reach.all() else np.inf
    if mode == "fast":
        env = Redundant3PRRR(task="rotate-singular", episode_scores="fast")
        te, info = _run_to_termination(env)
    s = info["episode_scores"]
    assert set(s) == {k for k in SCORE_KEYS if not k.startswith("disturbed_")}
    assert s["feasible"] is False and s["stroke_ok"] == (info["termination_reason"] != "stroke")
    assert s["min_rigidity"] == pytest.approx(kappa.min(), abs=1e-7)
    assert s["mean_rigidity"] == pytest.approx(kappa.mean(), abs=1e-7)
    assert s["peak_effort_ratio"] == pytest.approx(peak, rel=1e-7)


def test_vector_env_scores_after_a_termination_equal_the_single_env():
    env = Redundant3PRRR(task="rotate-singular")
    _, sinfo = _run_to_termination(env)
    venv = Redundant3PRRRVectorEnv(2, task="rotate-singular")
    obs, _ = venv.reset(seed=0)
    a = np.sign(obs[:, :3]).astype(np.float32)
    for _ in range(300):
        _, _, te, tr, info = venv.step(a)
        if te.any() or tr.any():
            break
    assert te[0] and info["_episode_scores"][0]
    for key, v in sinfo["episode_scores"].items():
        assert info["episode_scores"][key][0] == pytest.approx(v, rel=1e-12), key
    assert not any(k.startswith("disturbed_") for k in info["episode_scores"])


def test_sb3_adapter_passes_the_scores_after_a_termination():
    pytest.importorskip("stable_baselines3")
    from pkm_env.envs.sb3 import make_sb3_vec_env

    venv = make_sb3_vec_env(2, task="rotate-singular")
    venv.seed(0)
    obs = venv.reset()
    for _ in range(300):
        obs_next, _, dones, infos = venv.step(np.sign(obs[:, :3]))
        if dones.any():
            break
        obs = obs_next
    i = int(np.flatnonzero(dones)[0])
    assert "termination_reason" in infos[i]
    s = infos[i]["episode_scores"]
    assert s["feasible"] is False and not any(k.startswith("disturbed_") for k in s)


def test_a_random_env_pickles_with_its_bank(tmp_path):
    import pickle

    env = Redundant3PRRR(task="random", task_bank=32, task_bank_dir=tmp_path)
    env.reset(seed=3)
    blob = pickle.dumps(env)
    assert len(blob) < 200_000                                  # the bank travels by reference, not by value
    clone = pickle.loads(blob)
    a = np.full(3, 0.2, np.float32)
    np.testing.assert_array_equal(env.step(a)[0], clone.step(a)[0])
    assert [env.reset()[1]["task_seed"] for _ in range(5)] == [clone.reset()[1]["task_seed"] for _ in range(5)]


def test_without_the_compiled_search_the_bank_seeds_are_built_at_their_draw(tmp_path, monkeypatch):
    kw = dict(task="random", task_bank=32, task_bank_dir=tmp_path)
    banked = Redundant3PRRR(**kw)
    banked.reset(seed=6)
    seeds = [banked.reset()[1]["task_seed"] for _ in range(6)]
    (tmp_path / "lazy").mkdir()
    monkeypatch.setattr(start_search, "BACKEND", "numpy")
    lazy = Redundant3PRRR(**{**kw, "task_bank_dir": tmp_path / "lazy"})
    lazy.reset(seed=6)
    assert [lazy.reset()[1]["task_seed"] for _ in range(6)] == seeds       # the same draws
    assert lazy._tasks.bank is None and not list((tmp_path / "lazy").iterdir())
