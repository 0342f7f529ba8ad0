"""``task_sampling``: a share of the ``random`` draws from the bank's hard tasks (a training curriculum)."""

import numpy as np
import pytest

from pkm_env import start_search, task_bank
from pkm_env.envs.redundant_3prrr import Redundant3PRRR, check_task_sampling, sampled_rows
from pkm_env.envs.vector import Redundant3PRRRVectorEnv
from pkm_env.errors import InvalidInputError

BOUND = task_bank.COLUMNS.index("branch_bound")
SAMPLING = {"bound_below": 0.6, "share": 0.5}


needs_bank = pytest.mark.skipif(start_search.BACKEND != "numba",
                                reason="task_sampling needs the compiled task bank (numba)")


def _env(tmp_path):
    return Redundant3PRRR(task="random", task_bank=256, task_bank_dir=tmp_path, task_sampling=SAMPLING)


def test_sampled_rows_is_the_stated_mixture():
    """Against a direct computation of the mixture's probabilities: hard row r gets s / h + (1 - s) / n,
    any other (1 - s) / n; share 0 is the uniform draw of the env without sampling."""
    hard = np.array([3, 7, 8])
    n, rng = 10, np.random.default_rng(0)
    u = rng.random(400000)
    freq = np.bincount(sampled_rows(u, 0.4, hard, n), minlength=n) / len(u)
    expected = np.full(n, 0.6 / n)
    expected[hard] += 0.4 / len(hard)
    np.testing.assert_allclose(freq, expected, atol=3e-3)
    np.testing.assert_array_equal(sampled_rows(u[:1000], 0.0, hard, n), (u[:1000] * n).astype(np.int64))
    assert set(sampled_rows(u[:1000], 1.0, hard, n).tolist()) == set(hard.tolist())
    edge = sampled_rows(np.array([0.0, 0.4 - 1e-17, 0.4, 1.0 - 1e-16]), 0.4, hard, n)
    assert edge.min() >= 0 and edge.max() <= n - 1


@needs_bank
def test_env_draws_hard_tasks_at_the_asked_share(tmp_path):
    env = _env(tmp_path)
    bound = np.asarray(env._tasks.bank.array[:, BOUND])
    env.reset(seed=3)
    seeds = [env.reset()[1]["task_seed"] for _ in range(600)]
    hard = np.array([bound[task_bank.training_index(s)] < 0.6 for s in seeds])
    base = (bound < 0.6).mean()
    assert 0.05 < base < 0.6                                        # the bank has both kinds
    # 600 draws: the hard share is s + (1 - s) base, within 4.5 standard deviations
    p = 0.5 + 0.5 * base
    assert abs(hard.mean() - p) < 4.5 * np.sqrt(p * (1 - p) / 600)
    again = _env(tmp_path)
    again.reset(seed=3)
    assert [again.reset()[1]["task_seed"] for _ in range(600)] == seeds


@needs_bank
def test_vector_env_draws_as_single_envs(tmp_path):
    kw = dict(task="random", task_bank=256, task_bank_dir=tmp_path, task_sampling=SAMPLING)
    venv = Redundant3PRRRVectorEnv(6, autoreset_mode="same_step", **kw)
    venv.reset(seed=10)
    singles = [Redundant3PRRR(**kw) for _ in range(6)]
    for i, e in enumerate(singles):
        e.reset(seed=10 + i)
    assert [t.seed for t in venv._core.tasks] == [e.task.seed for e in singles]
    for _ in range(3):                     # autoresets draw the next tasks of each env's stream
        venv._reset_envs(np.arange(6))
        for e in singles:
            e.reset()
        assert [t.seed for t in venv._core.tasks] == [e.task.seed for e in singles]


@needs_bank
def test_explicit_task_seeds_ignore_the_sampling(tmp_path):
    env = _env(tmp_path)
    _, info = env.reset(seed=0, options={"task_seed": 10005})
    assert info["task_seed"] == 10005


@pytest.mark.parametrize("bad, match", [
    ({"bound_below": 0.5}, "exactly the keys"),
    ({"bound_below": 0.5, "share": 0.5, "x": 1}, "exactly the keys"),
    ([0.5, 0.5], "exactly the keys"),
    ({"bound_below": 0.0, "share": 0.5}, r"bound_below.*\(0, 1\]"),
    ({"bound_below": float("nan"), "share": 0.5}, r"bound_below.*\(0, 1\]"),
    ({"bound_below": 0.5, "share": 1.5}, r"share.*\[0, 1\]"),
    ({"bound_below": 0.5, "share": True}, r"share.*\[0, 1\]"),
])
def test_bad_task_sampling_names_the_argument(bad, match):
    with pytest.raises(InvalidInputError, match=match):
        check_task_sampling(bad, None, 4096)
    with pytest.raises(InvalidInputError, match="task_sampling"):
        Redundant3PRRR(task="random", task_sampling=bad)


def test_task_sampling_needs_the_bank_and_no_pool():
    with pytest.raises(InvalidInputError, match="task_pool"):
        check_task_sampling(SAMPLING, 40, 4096)
    with pytest.raises(InvalidInputError, match="task_bank"):
        check_task_sampling(SAMPLING, None, 0)


@needs_bank
def test_a_bound_below_every_bank_task_is_a_clear_error(tmp_path):
    with pytest.raises(InvalidInputError, match="bound_below"):      # no task of the bank is that hard
        Redundant3PRRR(task="random", task_bank=256, task_bank_dir=tmp_path,
                       task_sampling={"bound_below": 1e-9, "share": 0.5}).reset(seed=0)


def test_without_the_compiled_bank_task_sampling_is_a_clear_error(monkeypatch):
    monkeypatch.setattr(start_search, "BACKEND", "numpy")
    with pytest.raises(InvalidInputError, match="compiled task bank"):
        Redundant3PRRR(task="random", task_sampling=SAMPLING)
