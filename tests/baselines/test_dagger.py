import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
from stable_baselines3 import PPO  # noqa: E402

from baselines.behaviour_cloning import behaviour_cloning  # noqa: E402
from baselines.dagger import TrackingExpert, dagger, tracking_experts  # noqa: E402
from baselines.demonstrations import Transitions  # noqa: E402
from baselines.normalization import ObsNormalizer  # noqa: E402


def _transitions(episodes):
    obs = np.concatenate([e.observations[:-1] for e in episodes])
    act = np.concatenate([e.actions for e in episodes])
    lab = np.concatenate([e.labels for e in episodes])
    starts = np.concatenate([np.arange(len(e)) == 0 for e in episodes])
    n = len(obs)
    return Transitions(obs, act, lab, np.zeros(n), starts, np.zeros(n, bool),
                       np.concatenate([np.full(len(e), i) for i, e in enumerate(episodes)]), [{}] * len(episodes),
                       len(episodes), [(e.task_id, e.seed) for e in episodes])


def test_tracking_expert_reproduces_the_demonstration_and_corrects_offsets(env, expert_episodes):
    _, episodes = expert_episodes
    clean = episodes[0]
    p = env.unwrapped.robot.params
    ex = TrackingExpert.from_observations(clean.observations, dt=0.01, tau=0.1, zeta_max=p.zeta_max,
                                          v_max=p.zeta_speed_limit)
    labels = np.array([ex.label(k, clean.observations[k]) for k in range(len(clean))])
    # on the reference the label is the demonstrated command (to float32 round-off of the observations)
    np.testing.assert_allclose(labels, clean.actions, atol=2e-4)
    # 1 mm too far along +zeta: the label commands a lower velocity, by dt omega^2 1 mm / v_max
    k = 70
    obs = clean.observations[k].copy()
    obs[0:3] += 1e-3 / p.zeta_max
    diff = ex.label(k, obs) - labels[k]
    w = 2.0 / 0.1
    np.testing.assert_allclose(diff, -0.01 * w * w * 1e-3 / p.zeta_speed_limit, rtol=1e-3)
    # 0.01 m/s too slow: the label removes only a fraction 2 omega dt of the deficit per step (smoothly)
    obs = clean.observations[k].copy()
    obs[3:6] -= 0.01 / p.zeta_speed_limit
    diff = ex.label(k, obs) - labels[k]
    np.testing.assert_allclose(diff, -0.01 * (1 - 2 * w * 0.01) / p.zeta_speed_limit, rtol=1e-3)
    # the experts built from transitions: one per task, from its clean episode only
    experts = tracking_experts(_transitions(episodes), dt=0.01, tau=0.1, zeta_max=p.zeta_max,
                               v_max=p.zeta_speed_limit)
    assert list(experts) == [("rotate-singular", None)]
    np.testing.assert_allclose(experts[("rotate-singular", None)].zeta_ref[:-1], ex.zeta_ref[:-1])


def test_dagger_round_adds_the_visited_states(env, expert_episodes):
    _, episodes = expert_episodes
    tr = _transitions(episodes[:1])
    model = PPO("MlpPolicy", env, seed=0, device="cpu", policy_kwargs=dict(net_arch=[32, 32]))
    norm = ObsNormalizer.identity(32)
    behaviour_cloning(model, tr.observations, tr.labels, normalizer=norm, epochs=5, batch_size=64, seed=0)
    res = dagger(model, norm, tr, env, iterations=2, epochs=3, batch_size=64)
    assert len(res.completed) == 2 and all(0.0 <= c <= 1.0 for c in res.completed)
    assert all(1 <= a <= len(episodes[0]) for a in res.added)
    with pytest.raises(ValueError, match="tau"):
        TrackingExpert(np.zeros((3, 3)), np.zeros((3, 3)), dt=0.01, tau=0.01, zeta_max=0.3, v_max=0.17)


@pytest.fixture(scope="module")
def accel_episodes(expert_episodes):
    """The ddp-effort plan of rotate-singular replayed in action_mode="acceleration": one clean episode."""
    import gymnasium as gym

    from baselines.planner_policy import PlannerPolicy
    from baselines.rollout import run_episode

    planned, _ = expert_episodes
    env = gym.make("pkm_env/Redundant3PRRR-v0", task="rotate-singular", episode_scores="fast",
                   action_mode="acceleration")
    policy = PlannerPolicy("ddp-effort", action_mode="acceleration", tracking_time_s=0.1)
    policy.plan_result, policy._cache_key = planned.plan_result, planned._cache_key
    ep = run_episode(env, policy, "rotate-singular")
    return env, [ep]


def test_acceleration_tracking_labels_reproduce_the_demonstration_and_correct_offsets(accel_episodes):
    from baselines.acceleration_labels import AccelerationLabeler
    from pkm_env.envs.action_modes import map_action

    env, episodes = accel_episodes
    base = env.unwrapped
    p = base.robot.params
    labeler = AccelerationLabeler(p, base.dt)
    experts = tracking_experts(_transitions(episodes), dt=base.dt, tau=0.1, zeta_max=p.zeta_max,
                               v_max=p.zeta_speed_limit, action_mode="acceleration")
    ex = experts[("rotate-singular", None)]
    clean = episodes[0]
    env.reset(seed=0, options={"task": "rotate-singular"})
    task = base.task
    labels = np.array([ex.acceleration_label(labeler, task, k, clean.observations[k]).action
                       for k in range(len(clean) - 1)])
    # on the reference the label is the demonstrated action (float32 observations: the interval moves by ~1e-5)
    np.testing.assert_allclose(labels, clean.actions[:-1], atol=2e-3)
    # 1 mm too far along +zeta at step 70: the label's acceleration is lower by omega^2 * 1 mm
    k, w = 70, 2.0 / 0.1
    obs = clean.observations[k].copy()
    obs[0:3] += 1e-3 / p.zeta_max
    zeta, v0 = obs[0:3] * p.zeta_max, obs[3:6] * p.zeta_speed_limit
    label = ex.acceleration_label(labeler, task, k, obs)
    executed = map_action(label.action, labeler.interval(task, k, zeta, v0))
    np.testing.assert_allclose(executed, ex.acceleration(k, clean.observations[k]) - w * w * 1e-3, atol=1e-6)
    assert not label.clipped.any()


def test_dagger_in_acceleration_mode_with_noise(accel_episodes):
    """A DAgger round in acceleration mode, DART noise on the rollouts: a smoke test of a few seconds."""
    env, episodes = accel_episodes
    tr = _transitions(episodes)
    model = PPO("MlpPolicy", env, seed=0, device="cpu", policy_kwargs=dict(net_arch=[32, 32]))
    norm = ObsNormalizer.identity(32)
    behaviour_cloning(model, tr.observations, tr.labels, normalizer=norm, epochs=3, batch_size=64, seed=0)
    rounds = []
    res = dagger(model, norm, tr, env, iterations=1, epochs=2, batch_size=64, noise_std=0.2,
                 on_iteration=rounds.append)
    assert rounds == [0] and res.action_mode == "acceleration" and res.noise_std == 0.2
    assert 1 <= res.added[0] <= len(episodes[0]) and 0.0 <= res.clip_share[0] <= 1.0
    assert res.as_dict()["clip_share"] == res.clip_share
    with pytest.raises(ValueError, match="noise_std"):
        dagger(model, norm, tr, env, iterations=1, noise_std=-1.0)
