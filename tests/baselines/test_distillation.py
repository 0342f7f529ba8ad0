import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
from stable_baselines3 import PPO  # noqa: E402

from baselines.distillation import distil  # noqa: E402
from baselines.normalization import ObsNormalizer  # noqa: E402

TASKS = [("random", 3), ("random", 11)]


class LinearTeacher:
    """A deterministic teacher whose action is a fixed smooth function of the observation; counts its calls."""

    def __init__(self, dim):
        self.W = np.random.default_rng(5).normal(0.0, 0.3, (dim, 3))
        self.seen = []

    def predict(self, obs, deterministic=True):
        obs = np.asarray(obs, np.float32)
        self.seen.append(obs.reshape(-1, obs.shape[-1]).copy())
        return np.tanh(obs @ self.W).astype(np.float32), None


@pytest.fixture
def accel_env():
    e = gym.make("pkm_env/Redundant3PRRR-v0", task="random", action_mode="acceleration", episode_scores=None)
    yield e
    e.close()


def _rollout(env, teacher, task):
    obs, _ = env.reset(seed=0, options={"task": task[0], "task_seed": task[1]})
    states = []
    while True:
        states.append(obs)
        obs, _, terminated, truncated, _ = env.step(teacher.predict(obs)[0])
        if terminated or truncated:
            return np.asarray(states, np.float32)


def test_round_zero_rolls_out_the_teacher_and_the_student_approaches_it(accel_env):
    """Round 0 (beta_0 = 1) holds exactly the teacher's own rollouts, labelled by the teacher; the refits
    bring the student's actions closer to the teacher's on the states it visits."""
    dim = accel_env.observation_space.shape[0]
    teacher = LinearTeacher(dim)
    own = [_rollout(accel_env, teacher, t) for t in TASKS]
    model = PPO("MlpPolicy", accel_env, seed=0, device="cpu", policy_kwargs=dict(net_arch=[32, 32]))
    norm = ObsNormalizer.identity(dim)
    teacher.seen.clear()
    res = distil(model, norm, teacher, accel_env, TASKS, iterations=3, epochs=15, beta=0.5, batch_size=64,
                 learning_rate=1e-3, seed=0)
    assert res.beta == [1.0, 0.5, 0.25]
    assert res.added[0] == sum(len(o) for o in own)
    assert all(0.0 <= c <= 1.0 for c in res.completed)
    # round 0's batched label calls are made on the teacher's own states, in order
    batched = [s for s in teacher.seen if len(s) > 1]
    np.testing.assert_array_equal(batched[0], own[0])
    np.testing.assert_array_equal(batched[1], own[1])
    assert res.gap_before[1] < 0.5 * res.gap_before[0] and res.gap_before[2] < res.gap_before[0]
    assert res.train_loss[-1] < res.gap_before[0]
    assert set(res.as_dict()) >= {"beta", "completed", "added", "gap_before", "train_loss", "validation_loss"}


@pytest.mark.parametrize("kwargs, match", [({"beta": 1.5}, "beta"), ({"beta": float("nan")}, "beta"),
                                           ({"noise_std": -0.1}, "noise_std"), ({"iterations": 0}, "iterations"),
                                           ({"tasks": []}, "tasks")])
def test_bad_arguments_are_named(accel_env, kwargs, match):
    dim = accel_env.observation_space.shape[0]
    model = PPO("MlpPolicy", accel_env, seed=0, device="cpu", policy_kwargs=dict(net_arch=[8]))
    args = {"tasks": TASKS} | kwargs
    tasks = args.pop("tasks")
    with pytest.raises(ValueError, match=match):
        distil(model, ObsNormalizer.identity(dim), LinearTeacher(dim), accel_env, tasks, **args)


def test_a_failing_student_is_relabelled_by_fresh_plans_before_its_failure(accel_env):
    """A student that always pushes every carriage back (action -1) loses task 9060 to an unreachable pose
    on its 70th step (index 69); round 1 re-plans from steps 29 and 49, and the re-planned steps enter the aggregate
    ``failure_weight`` times with labels other than the teacher's."""
    pytest.importorskip("casadi")
    import torch

    dim = accel_env.observation_space.shape[0]
    teacher = LinearTeacher(dim)
    model = PPO("MlpPolicy", accel_env, seed=0, device="cpu", policy_kwargs=dict(net_arch=[8]))
    with torch.no_grad():
        model.policy.action_net.weight.zero_()
        model.policy.action_net.bias.fill_(-5.0)
    task = ("random", 9060)
    res = distil(model, ObsNormalizer.identity(dim), teacher, accel_env, [task], iterations=2, epochs=1, beta=0.0,
                 batch_size=64, learning_rate=1e-12, seed=0, failure_replans=2, failure_replan_every=20,
                 failure_weight=3)
    assert res.beta == [1.0, 0.0]
    assert res.failed == [0, 1] and res.replans == [0, 2] and res.replans_failed[1] < 2
    n = 70                                        # steps 0..69 of the failing episode
    first = 29 if res.replans_failed[1] == 0 else 49
    assert res.replanned[1] == n - first
    assert res.added[1] == n + 2 * (n - first)
    with pytest.raises(ValueError, match="failure_weight"):
        distil(model, ObsNormalizer.identity(dim), teacher, accel_env, [task], failure_weight=0)


def test_a_student_over_an_effort_limit_is_relabelled_only_with_failure_effort(accel_env):
    """A student that always pushes every carriage back completes task 9032 (122 steps) but exceeds an effort
    limit first on step 67 (index 66). Without ``failure_effort`` nothing is re-planned; with it round 1
    re-plans from steps 26 and 46, and the re-planned steps enter the aggregate ``failure_weight`` times."""
    pytest.importorskip("casadi")
    import torch

    from pkm_env.limits import LIMIT_FACTOR

    dim = accel_env.observation_space.shape[0]
    task = ("random", 9032)
    obs, _ = accel_env.reset(seed=0, options={"task": task[0], "task_seed": task[1]})
    peaks = []
    while True:                                   # the env's own account of the motion, independent of distil
        obs, _, terminated, truncated, info = accel_env.step(-np.ones(3, np.float32))
        peaks.append(info["peak_effort_ratio"])
        if terminated or truncated:
            break
    assert truncated and not terminated and len(peaks) == 122
    assert int(np.argmax(np.asarray(peaks) > LIMIT_FACTOR)) == 66

    def pushing_back():
        model = PPO("MlpPolicy", accel_env, seed=0, device="cpu", policy_kwargs=dict(net_arch=[8]))
        with torch.no_grad():
            model.policy.action_net.weight.zero_()
            model.policy.action_net.bias.fill_(-5.0)
        return model

    kw = dict(iterations=2, epochs=1, beta=0.0, batch_size=64, learning_rate=1e-12, seed=0, failure_replans=2,
              failure_replan_every=20, failure_weight=3)
    off = distil(pushing_back(), ObsNormalizer.identity(dim), LinearTeacher(dim), accel_env, [task], **kw)
    assert off.failed == [0, 0] and off.effort_failed == [0, 0] and off.replans == [0, 0]
    assert off.added == [122, 122]
    res = distil(pushing_back(), ObsNormalizer.identity(dim), LinearTeacher(dim), accel_env, [task],
                 failure_effort=True, **kw)
    assert res.failed == [0, 0] and res.effort_failed == [0, 1] and res.replans == [0, 2]
    assert res.replans_failed[1] < 2
    n = 122
    first = 26 if res.replans_failed[1] == 0 else 46
    assert res.replanned[1] == n - first
    assert res.added[1] == n + 2 * (n - first)
    with pytest.raises(ValueError, match="failure_effort"):
        distil(pushing_back(), ObsNormalizer.identity(dim), LinearTeacher(dim), accel_env, [task], failure_effort=1)


def test_a_student_below_its_rigidity_fraction_is_relabelled_by_a_more_rigid_plan(accel_env):
    """A student that holds every carriage (action 0) completes task 9008 (183 steps) within the limits, least
    rigid on its last step (index 182) at 0.489, below 0.8 of the path-wise bound 0.852. With
    ``rigidity_fraction=0.8`` round 1 re-plans once, from step 182 - 2 * 20 = 142; the plan, scored
    independently here by ``score_motion`` at 1 ms, is more rigid than the student over those steps, so they
    are relabelled and enter the aggregate ``rigidity_weight`` times. Without the fraction nothing is re-planned."""
    pytest.importorskip("casadi")
    import torch

    import planners
    from pkm_env import Robot
    from pkm_env.execution import State
    from pkm_env.scores import score_motion
    from pkm_env.tasks import make_task

    dim = accel_env.observation_space.shape[0]
    task = ("random", 9008)
    obs, _ = accel_env.reset(seed=0, options={"task": task[0], "task_seed": task[1]})
    rig, states = [], []
    while True:                                   # the env's own account of the motion, independent of distil
        core = accel_env.unwrapped._core
        states.append((np.array(core.zeta[0], float), np.array(core.zd[0], float)))
        obs, _, terminated, truncated, info = accel_env.step(np.zeros(3, np.float32))
        rig.append(info["min_rigidity"])
        if terminated or truncated:
            break
    bound = accel_env.unwrapped.task.branch_bound
    assert truncated and not terminated and len(rig) == 183 and int(np.argmin(rig)) == 182
    assert min(rig) < 0.8 * bound
    robot, t9008 = Robot(), make_task(task[0], seed=task[1])
    plan = planners.plan("optimal", robot, t9008, start=State(142 * 0.01, *states[142]))
    assert plan.success
    scored = score_motion(robot, t9008, plan.t, plan.zeta, plan.zetadot, plan.zetaddot, disturbance=False,
                          start_time=1.42)
    assert scored.min_rigidity > min(rig[142:]) + 0.01

    def holding():
        model = PPO("MlpPolicy", accel_env, seed=0, device="cpu", policy_kwargs=dict(net_arch=[8]))
        with torch.no_grad():
            model.policy.action_net.weight.zero_()
            model.policy.action_net.bias.zero_()
        return model

    kw = dict(iterations=2, epochs=1, beta=0.0, batch_size=64, learning_rate=1e-12, seed=0, failure_replans=2,
              failure_replan_every=20, failure_weight=3)
    off = distil(holding(), ObsNormalizer.identity(dim), LinearTeacher(dim), accel_env, [task], **kw)
    assert off.replans == [0, 0] and off.rigidity_low == [0, 0] and off.added == [183, 183]
    res = distil(holding(), ObsNormalizer.identity(dim), LinearTeacher(dim), accel_env, [task],
                 rigidity_fraction=0.8, rigidity_weight=2, **kw)
    assert res.failed == [0, 0] and res.effort_failed == [0, 0]
    assert res.rigidity_low == [0, 1] and res.replans == [0, 1] and res.replans_failed == [0, 0]
    assert res.rigidity_kept == [0, 1] and res.replanned == [0, 183 - 142]
    assert res.added[1] == 183 + (183 - 142)
    for bad in ({"rigidity_fraction": 1.5}, {"rigidity_fraction": float("nan")}, {"rigidity_weight": 0}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            distil(holding(), ObsNormalizer.identity(dim), LinearTeacher(dim), accel_env, [task], **bad)
