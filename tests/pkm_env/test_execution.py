"""pkm_env.execution and pkm_env.limits: the env's command rule written once, and one tolerance per limit."""

import gymnasium as gym
import numpy as np
import pytest

import pkm_env
from pkm_env.errors import InvalidInputError, UnreachableError
from pkm_env.execution import State, actions_for, check_state, execute, record_motion, step_ends
from pkm_env.limits import LIMIT_FACTOR
from pkm_env.scores import score_motion


@pytest.fixture(params=["numba", "numpy"])
def backend_env(request, monkeypatch):
    """The single env with exact scores, on each step backend."""
    env = gym.make("pkm_env/Redundant3PRRR-v0", task="rotate-singular", episode_scores="exact")
    if request.param == "numpy":
        monkeypatch.setattr(env.unwrapped._core, "backend", "numpy")
    yield env
    env.close()


def test_step_ends_are_the_envs_states(backend_env, rng):
    """Random actions: the env's zeta and zetadot after every step equal :func:`step_ends` (round-off)."""
    env = backend_env
    env.reset(seed=0)
    core = env.unwrapped._core
    z0, v0 = core.zeta[0].copy(), core.zd[0].copy()
    actions = rng.uniform(-0.3, 0.3, (40, 3)).astype(np.float32)
    states = []
    for a in actions:
        env.step(a)
        states.append((core.zeta[0].copy(), core.zd[0].copy()))
    v_max = env.unwrapped.robot.params.zeta_speed_limit
    z, zd = step_ends(z0, v0, actions.astype(np.float64) * v_max, env.unwrapped.dt)
    np.testing.assert_allclose(z[1:], [s[0] for s in states], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(zd[1:], [s[1] for s in states])


def test_execute_is_the_envs_record_and_differentiates(robot, rng):
    """:func:`execute` gives the env's 1 ms record (``motion()``); zetadot and zetaddot are its derivatives."""
    env = gym.make("pkm_env/Redundant3PRRR-v0", task="rotate-singular", episode_scores="exact")
    env.reset(seed=0)
    task = env.unwrapped.task
    actions = (0.4 * np.sin(np.linspace(0, 6, 150))[:, None] * np.array([1.0, -0.5, 0.3])).astype(np.float32)
    for a in actions:
        env.step(a)
    m = execute(task, actions, 0.01, robot.params.zeta_speed_limit)
    t, zeta, zd, zdd = env.unwrapped.motion()
    np.testing.assert_array_equal(m.t, t)
    assert np.abs(m.zeta - zeta).max() < 1e-15 and np.abs(m.zetadot - zd).max() < 1e-15
    # independent: central differences of the record, exact within a step (zeta quadratic, zetadot linear)
    h = 1e-3
    step_of = np.ceil(m.t / 0.01 - 1e-9).astype(int)
    inner = (step_of[1:-1] == step_of[:-2]) & (step_of[1:-1] == step_of[2:])     # away from a step boundary
    assert inner.sum() > 1000
    np.testing.assert_allclose(((m.zeta[2:] - m.zeta[:-2]) / (2 * h))[inner], m.zetadot[1:-1][inner], atol=1e-9)
    np.testing.assert_allclose(((m.zetadot[2:] - m.zetadot[:-2]) / (2 * h))[inner], m.zetaddot[1:-1][inner],
                               atol=1e-9)
    env.close()


def test_record_motion_from_a_later_start():
    """Step ends that start at t0: the motion at t0 is the first state, and each step's acceleration holds."""
    zh = np.array([[0.0, 0.1, -0.1], [0.001, 0.1, -0.1], [0.003, 0.1005, -0.1]])
    vh = np.array([[0.1, 0.0, 0.0], [0.1, 0.0, 0.0], [0.3, 0.1, 0.0]])
    m = record_motion(np.array([0.5, 0.505, 0.51, 0.515, 0.52]), 0.5, 0.01, zh, vh)
    np.testing.assert_allclose(m.zeta[0], zh[0])
    np.testing.assert_allclose(m.zetadot[[0, 2, 4]], vh)
    np.testing.assert_allclose(m.zetaddot[3], (vh[2] - vh[1]) / 0.01)


def test_actions_for_replays_a_step_plan_and_does_not_drift(rng):
    """A plan with one acceleration per 10 ms step: its actions execute it to 1e-10 m, while plain float32
    rounding of the same speeds drifts further (the greedy choice of the neighbour tracks the plan)."""
    v_max, dt = 0.17, 0.01
    acc = rng.normal(0.0, 0.5, (300, 3))
    z, zd = step_ends(np.zeros(3), np.zeros(3), np.cumsum(acc * dt, axis=0).clip(-v_max, v_max), dt)
    t = dt * np.arange(301)
    a = actions_for(t, z, zd, dt, v_max)
    assert a.dtype == np.float32 and a.shape == (300, 3)
    ze, _ = step_ends(np.zeros(3), np.zeros(3), a.astype(np.float64) * v_max, dt)
    plain, _ = step_ends(np.zeros(3), np.zeros(3), (zd[1:] / v_max).astype(np.float32).astype(np.float64) * v_max,
                         dt)
    err, err_plain = np.abs(ze - z).max(), np.abs(plain - z).max()
    assert err < 1e-10 and err <= err_plain


def test_one_tolerance_at_the_stroke_end(robot):
    """A motion that ends on the stroke end is inside for the score and for the env; one that ends 10
    tolerances beyond is outside for both, and the env terminates with "stroke" (one judge of the stroke)."""
    from baselines.rollout import run_episode

    task = pkm_env.make_task("rotate-singular", robot=robot)
    zmax, v_max, dt = robot.params.zeta_max, robot.params.zeta_speed_limit, 0.01
    t = task.sample_times()
    w = np.minimum(np.arange(151), 150 - np.arange(151)).astype(float)     # a triangle of speed, at rest at both ends
    for factor, inside in ((1.0 + 0.5 * (LIMIT_FACTOR - 1.0), True), (1.0 + 10.0 * (LIMIT_FACTOR - 1.0), False)):
        end = np.array(task.start_zeta)
        end[0] = -zmax * factor                      # carriage 1 to the stroke end, the others held
        v = np.outer(w[1:] / (dt * w.sum()), end - task.start_zeta)             # step-end speeds: exactly to `end`
        zh, vh = step_ends(task.start_zeta, np.zeros(3), v, dt)
        plan = record_motion(t, 0.0, dt, zh, vh)
        actions = actions_for(t, plan.zeta, plan.zetadot, dt, v_max)
        m = execute(task, actions, dt, v_max)
        assert abs(m.zeta[-1, 0] - end[0]) < 5e-11 and np.abs(m.zetadot).max() < v_max
        scores = score_motion(robot, task, *m, disturbance=False)
        assert scores.stroke_ok is inside

        class Replay:
            k = 0

            def predict(self, obs, deterministic=True):
                self.k += 1
                return actions[self.k - 1], None

        env = gym.make("pkm_env/Redundant3PRRR-v0", task="rotate-singular", episode_scores="exact")
        ep = run_episode(env, Replay(), "rotate-singular")
        assert bool(ep.terminations[-1]) is not inside
        if inside:
            assert ep.final_info["episode_scores"]["stroke_ok"] and len(ep) == 150
        else:
            assert ep.final_info["termination_reason"] == "stroke"
            assert np.abs(m.zeta[:10 * len(ep) + 1, 0]).max() > zmax * LIMIT_FACTOR   # it left in the last step
            assert np.abs(m.zeta[:10 * len(ep) - 9, 0]).max() <= zmax * LIMIT_FACTOR  # not before
        env.close()


def test_check_state_names_what_is_wrong(robot):
    task = pkm_env.make_task("rotate-singular", robot=robot)
    z = task.start_zeta
    rest = check_state(robot, task, None, 0.01)
    assert rest.t == 0.0 and np.array_equal(rest.zeta, z) and not np.any(rest.zetadot)
    ok = check_state(robot, task, State(0.5, z, [0.1, 0.0, 0.0]), 0.01)
    assert ok.t == 0.5 and ok.zetadot[0] == 0.1
    for bad, match in ((State(0.505, z, np.zeros(3)), "start.t"), (State(1.5, z, np.zeros(3)), "start.t"),
                       (State(0.5, [0.31, 0.0, 0.0], np.zeros(3)), "start.zeta"),
                       (State(0.5, z, [0.0, 0.2, 0.0]), "start.zetadot"),
                       (State(0.5, [np.nan, 0.0, 0.0], np.zeros(3)), "start.zeta"), ("x", "State")):
        with pytest.raises(InvalidInputError, match=match):
            check_state(robot, task, bad, 0.01)
    line = pkm_env.make_task("line-singular", robot=robot)
    Z = pkm_env.tasks.zeta_grid(robot.params.zeta_max, 7)
    far = Z[np.argmin(robot.reachability_margin(np.tile(line.X_start, (len(Z), 1)), Z).min(-1))]
    assert robot.reachability_margin(line.X_start, far).min() < 0        # a chain cannot close there
    with pytest.raises(UnreachableError, match="start.zeta"):
        check_state(robot, line, State(0.0, far, np.zeros(3)), 0.01)


def test_reset_options_start_zeta_and_integer_seeds(robot):
    env = gym.make("pkm_env/Redundant3PRRR-v0", task="rotate-singular")
    task = pkm_env.make_task("rotate-singular", robot=robot)
    z = task.start_zeta + np.array([0.01, -0.02, 0.0])
    obs, _ = env.reset(seed=0, options={"start_zeta": z})
    np.testing.assert_allclose(obs[:3], z / robot.params.zeta_max, rtol=1e-6)
    with pytest.raises(InvalidInputError, match="start.zeta"):
        env.reset(options={"start_zeta": [0.5, 0.0, 0.0]})
    for seed in (1.5, "3", -1, True):
        with pytest.raises(InvalidInputError, match="task_seed"):
            env.reset(options={"task": "random", "task_seed": seed})
    env.close()
    venv = gym.make_vec("pkm_env/Redundant3PRRR-v0", num_envs=2, vectorization_mode="vector_entry_point")
    with pytest.raises(InvalidInputError, match="start_zeta"):
        venv.reset(options={"start_zeta": z})
    venv.close()
