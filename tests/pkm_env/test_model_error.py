"""Model error, observation noise and action delay (``pkm_env.model_error``, ``pkm_env.envs.realism``).

The nominal default is the env of before, bit for bit; a sampled robot stays in its documented ranges and
one seed draws it again; the env integrates and scores on the true robot while the acceleration mode's
interval (the controller's side) keeps the nominal model.
"""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

from pkm_env import InvalidInputError, RobotParams
from pkm_env.model_error import MODEL_ERROR_GROUPS, check_model_error, sample_robot
from pkm_env.scores import score_motion

TASK_SEED = 20007


def _make(**kw):
    kw.setdefault("task", "random")
    kw.setdefault("action_mode", "acceleration")
    kw.setdefault("episode_scores", "exact")
    return gym.make("pkm_env/Redundant3PRRR-v0", **kw)


def _episode(env, actions, **options):
    obs, info = env.reset(seed=0, options={"task_seed": TASK_SEED, **options})
    out = [obs]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out += [obs, np.float64(r)]
        if term or trunc:
            break
    return out, info


def _actions(n=300, seed=0):
    return np.random.default_rng(seed).uniform(-1, 1, (n, 3)).astype(np.float32)


def test_a_model_error_of_zero_is_the_nominal_env_bit_for_bit():
    ref, ref_info = _episode(_make(), _actions())
    got, info = _episode(_make(model_error=0.0), _actions(), robot_seed=3)
    assert len(got) == len(ref) and all(np.array_equal(a, b) for a, b in zip(got, ref))
    assert info["episode_scores"] == ref_info["episode_scores"]
    assert sample_robot(RobotParams(), 0.0, 5).replace(name="prototype") == RobotParams()


def test_sampled_robots_stay_in_their_documented_ranges_and_a_seed_draws_the_same_robot():
    nominal, s = RobotParams.with_friction(), 0.2
    ref = RobotParams.with_friction()
    for seed in range(200):
        p = sample_robot(nominal, s, seed)
        assert p == sample_robot(nominal, s, seed)
        for name in ("drive_mass_zeta", "drive_inertia_theta", "m1", "m2", "m3", "I2", "I3"):
            assert (1 - s) * getattr(nominal, name) <= getattr(p, name) <= (1 + s) * getattr(nominal, name)
        for name in ("mN", "IN"):       # end-effector x (1 +- s), then a payload x (1 + [0, s])
            assert (1 - s) * getattr(nominal, name) <= getattr(p, name) <= (1 + s) ** 2 * getattr(nominal, name)
        for name in ("friction_coulomb", "friction_viscous"):
            lo = (1 - s) * np.array(getattr(nominal, name))
            hi = (1 + s) * np.array(getattr(nominal, name)) + s * np.array(getattr(ref, name))
            assert np.all((lo <= getattr(p, name)) & (getattr(p, name) <= hi))
        same = [f.name for f in dataclasses.fields(p) if f.name not in
                {x for g in MODEL_ERROR_GROUPS.values() for x in g} | {"name"}]
        assert all(getattr(p, f) == getattr(nominal, f) for f in same)      # geometry, limits: exact
    assert sample_robot(nominal, s, 1) != sample_robot(nominal, s, 2)
    # one group's factors do not depend on the spreads of the others
    a, b = sample_robot(nominal, {"drive": 0.1}, 7), sample_robot(nominal, {"drive": 0.1, "links": 0.3}, 7)
    assert a.drive_mass_zeta == b.drive_mass_zeta and a.m1 == nominal.m1 != b.m1


@pytest.mark.parametrize("bad, match", [(-0.1, "'drive'.*>= 0"), ({"gears": 0.1}, "unknown parameter group 'gears'"),
                                        ({"links": 1.0}, "'links'.*< 1"), (float("nan"), "finite"),
                                        ({"drive": "x"}, "'drive'.*number"), ("0.1", "model_error must be")])
def test_a_bad_model_error_is_refused_with_its_name(bad, match):
    with pytest.raises(InvalidInputError, match=match):
        check_model_error(bad)
    with pytest.raises(InvalidInputError, match=match):
        _make(model_error=bad)


def test_bad_realism_options_are_refused():
    with pytest.raises(InvalidInputError, match="observation_noise"):
        _make(observation_noise=-1.0)
    with pytest.raises(InvalidInputError, match="action_delay"):
        _make(action_delay=2)
    with pytest.raises(InvalidInputError, match="robot_seed needs"):
        _make().reset(options={"task_seed": 1, "robot_seed": 0})
    with pytest.raises(InvalidInputError, match="robot_seed must be"):
        _make(model_error=0.1).reset(options={"task_seed": 1, "robot_seed": -2})
    venv = gym.make_vec("pkm_env/Redundant3PRRR-v0", num_envs=2, vectorization_mode="vector_entry_point",
                        task="random")
    with pytest.raises(InvalidInputError, match="robot_seed"):
        venv.reset(options={"robot_seed": 0})


def test_the_env_scores_on_the_true_robot_and_its_interval_keeps_the_nominal_one():
    nominal = _make()
    heavy = _make(model_error={"drive": 0.3})
    actions = _actions(seed=1)
    _, n_info = _episode(nominal, actions)
    _, h_info = _episode(heavy, actions, robot_seed=4)
    base = heavy.unwrapped
    true = base.true_robot
    assert true.params == sample_robot(RobotParams(), {"drive": 0.3}, 4) and base.robot.params == RobotParams()
    assert abs(true.params.drive_mass_zeta / 430.0 - 1) > 0.01
    # the same actions give the same motion: the acceleration mode maps them with the nominal model
    for a, b in zip(nominal.unwrapped.motion(), base.motion()):
        np.testing.assert_array_equal(a, b)
    # ... but the efforts are the true robot's: the env's scores are score_motion on it, not on the nominal
    t, z, zd, zdd = base.motion()
    on_true = score_motion(true, base.task, t, z, zd, zdd).as_dict()
    on_nominal = score_motion(base.robot, base.task, t, z, zd, zdd).as_dict()
    assert h_info["episode_scores"]["peak_effort_ratio"] == pytest.approx(on_true["peak_effort_ratio"], rel=1e-12)
    assert on_true["peak_effort_ratio"] != pytest.approx(on_nominal["peak_effort_ratio"], rel=1e-3)
    assert n_info["episode_scores"]["peak_effort_ratio"] == pytest.approx(on_nominal["peak_effort_ratio"], rel=1e-12)


def test_without_a_robot_seed_the_robot_follows_the_reset_seed():
    env = _make(model_error=0.1)
    r1 = [env.reset(seed=s, options={"task_seed": 3})[1]["robot_seed"] for s in (5, 5, 6)]
    assert r1[0] == r1[1] != r1[2]


def test_an_action_delay_executes_each_action_one_step_late():
    actions = _actions(50, seed=2)
    delayed = _make(action_delay=True)
    _episode(delayed, actions)
    plain = _make()
    _episode(plain, np.vstack([np.zeros((1, 3), np.float32), actions[:-1]]))
    n = len(delayed.unwrapped.motion()[0])
    for a, b in zip(delayed.unwrapped.motion(), plain.unwrapped.motion()):
        np.testing.assert_array_equal(a[:n], b[:n])


def test_observation_noise_is_seeded_bounded_and_of_its_std():
    clean, _ = _episode(_make(), _actions(40))
    noisy, _ = _episode(_make(observation_noise=0.01), _actions(40))
    again, _ = _episode(_make(observation_noise=0.01), _actions(40))
    space = _make().observation_space
    obs_c, obs_n = np.array(clean[0:1] + clean[1::2]), np.array(noisy[0:1] + noisy[1::2])
    assert all(np.array_equal(a, b) for a, b in zip(noisy, again))
    assert all(space.contains(o) for o in obs_n)
    inside = (obs_c > space.low + 0.05) & (obs_c < space.high - 0.05)        # away from the clipping
    assert np.std((obs_n - obs_c)[inside]) == pytest.approx(0.01, rel=0.1)
    # the noise changes what the policy sees, not the motion: the rewards are the clean episode's
    np.testing.assert_array_equal(np.array(noisy[2::2]), np.array(clean[2::2]))
