"""DAgger with the re-planning expert: fresh ``optimal`` plans from the visited states label them."""

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("casadi")
from stable_baselines3 import PPO  # noqa: E402

from baselines.acceleration_labels import AccelerationLabeler  # noqa: E402
from baselines.behaviour_cloning import behaviour_cloning  # noqa: E402
from baselines.dagger import dagger, tracking_experts  # noqa: E402
from baselines.normalization import ObsNormalizer  # noqa: E402
from baselines.planner_policy import PlannerPolicy  # noqa: E402
from baselines.replanning_expert import ReplanSpec, episode_labels, replan_task, visited_state  # noqa: E402
from baselines.rollout import run_episode  # noqa: E402

from .test_dagger import _transitions  # noqa: E402

TASKS = [9016, 9060]           # two short validation tasks (about 1 s, 100 steps)


@pytest.fixture(scope="module")
def accel_env():
    e = gym.make("pkm_env/Redundant3PRRR-v0", task="random", episode_scores="fast", action_mode="acceleration")
    yield e
    e.close()


@pytest.fixture(scope="module")
def demos(accel_env):
    """The optimal plans of the two tasks replayed in the acceleration mode: the demonstrations."""
    policy = PlannerPolicy("optimal", action_mode="acceleration", tracking_time_s=0.1)
    return [run_episode(accel_env, policy, "random", s) for s in TASKS]


def test_a_replan_label_executes_the_fresh_plan_from_an_off_plan_state(accel_env, demos):
    """Off the demonstration (the carriages pushed for 20 steps), the label at the re-plan step is the
    first action of a plan from there: the env executing it reaches the plan's own next step end."""
    base = accel_env.unwrapped
    p = base.robot.params
    obs, _ = accel_env.reset(seed=0, options={"task": "random", "task_seed": TASKS[0]})
    for _ in range(20):
        obs, *_ = accel_env.step(np.array([0.6, -0.6, 0.3], np.float32))
    k, zeta, zetadot = visited_state(accel_env)
    assert k == 20
    (plan,) = replan_task(ReplanSpec("random", TASKS[0], p, base.dt, ((k, tuple(zeta), tuple(zetadot)),)))
    assert plan is not None
    zh, vh = plan
    np.testing.assert_allclose(zh[0], zeta, atol=1e-12)
    demo = tracking_experts(_transitions(demos[:1]), dt=base.dt, tau=0.1, zeta_max=p.zeta_max,
                            v_max=p.zeta_speed_limit, action_mode="acceleration")[("random", TASKS[0])]
    labeler = AccelerationLabeler(p, base.dt)
    ep_obs = np.zeros((k + 1, 32)) + obs                    # the episode's steps 0..k (only step k matters here)
    labels, _, replanned = episode_labels(demo, [0, k], [None, plan], ep_obs, labeler=labeler, task=base.task)
    assert labels.shape == (k + 1, 3) and replanned == 1
    labels, _, replanned = episode_labels(demo, [0, k], [None, plan], ep_obs[:k], labeler=labeler, task=base.task)
    assert replanned == 0                                   # no visited step at or after the re-plan: unused
    labels, *_ = episode_labels(demo, [0, k], [None, plan], ep_obs, labeler=labeler, task=base.task)
    accel_env.step(labels[k])
    _, zeta1, zetadot1 = visited_state(accel_env)
    # the observation is float32: the state it carries is within ~1e-7 of the exact one the plan started from
    np.testing.assert_allclose(zeta1, zh[1], atol=1e-6)
    np.testing.assert_allclose(zetadot1, vh[1], atol=1e-4)
    # the demonstration's label at the same state is another action (it steers back to the old plan)
    other = demo.acceleration_label(labeler, base.task, k, obs).action
    assert np.abs(other - labels[k]).max() > 1e-3


def test_a_dagger_round_with_the_replanning_labeller_on_two_tasks(accel_env, demos):
    """A smoke test: one round on two tasks; each episode re-planned every 50 steps, the labels counted."""
    tr = _transitions(demos)
    model = PPO("MlpPolicy", accel_env, seed=0, device="cpu", policy_kwargs=dict(net_arch=[32, 32]))
    norm = ObsNormalizer.identity(32)
    behaviour_cloning(model, tr.observations, tr.labels, normalizer=norm, epochs=2, batch_size=64, seed=0)
    res = dagger(model, norm, tr, accel_env, iterations=1, epochs=2, batch_size=64, expert="replan",
                 replan_every=50)
    assert res.expert == "replan" and len(res.replans) == 1
    assert 2 <= res.replans[0] <= sum(-(-len(e) // 50) for e in demos) and 0 <= res.replans_failed[0] <= res.replans[0]
    assert 0.0 < res.replanned_share[0] <= 1.0
    assert res.as_dict()["replans"] == res.replans
    with pytest.raises(ValueError, match="expert"):
        dagger(model, norm, tr, accel_env, iterations=1, expert="oracle")
    with pytest.raises(ValueError, match="replan_every"):
        dagger(model, norm, tr, accel_env, iterations=1, expert="replan", replan_every=0)


def test_fallback_labels_keep_the_steps_without_a_fresh_plan(accel_env, demos):
    """Without a demonstration (a distillation's teacher): the given labels stay before the first re-plan
    and after one that found no plan; a fresh plan's steps get the same labels as with a demonstration."""
    base = accel_env.unwrapped
    p = base.robot.params
    obs, _ = accel_env.reset(seed=0, options={"task": "random", "task_seed": TASKS[0]})
    ep_obs = []
    for _ in range(40):
        ep_obs.append(obs)
        obs, *_ = accel_env.step(np.array([0.6, -0.6, 0.3], np.float32))
    k, zeta, zetadot = visited_state(accel_env)
    (plan,) = replan_task(ReplanSpec("random", TASKS[0], p, base.dt, ((k, tuple(zeta), tuple(zetadot)),)))
    assert plan is not None
    for _ in range(10):
        ep_obs.append(obs)
        obs, *_ = accel_env.step(np.array([0.6, -0.6, 0.3], np.float32))
    ep_obs = np.asarray(ep_obs)
    fallback = np.random.default_rng(0).uniform(-1, 1, (len(ep_obs), 3)).astype(np.float32)
    labeler = AccelerationLabeler(p, base.dt)
    tracking = dict(dt=base.dt, tau=0.1, zeta_max=p.zeta_max, v_max=p.zeta_speed_limit)
    labels, _, replanned = episode_labels(None, [30, k, 45], [None, plan, None], ep_obs, labeler=labeler,
                                          task=base.task, fallback=fallback, tracking=tracking)
    assert labels.shape == (50, 3) and replanned == 5
    np.testing.assert_array_equal(labels[:k], fallback[:k])
    np.testing.assert_array_equal(labels[45:], fallback[45:])
    assert np.abs(labels[k:45] - fallback[k:45]).max() > 1e-3
    demo = tracking_experts(_transitions(demos[:1]), dt=base.dt, tau=0.1, zeta_max=p.zeta_max,
                            v_max=p.zeta_speed_limit, action_mode="acceleration")[("random", TASKS[0])]
    with_demo, *_ = episode_labels(demo, [0, k], [None, plan], ep_obs[:45], labeler=labeler, task=base.task)
    np.testing.assert_array_equal(labels[k:45], with_demo[k:45])
    with pytest.raises(ValueError, match="fallback"):
        episode_labels(None, [k], [plan], ep_obs, labeler=labeler, task=base.task)
    with pytest.raises(ValueError, match="step 0"):
        episode_labels(demo, [k], [plan], ep_obs, labeler=labeler, task=base.task)
