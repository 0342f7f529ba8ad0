import numpy as np
import pytest

import pkm_env
from planners.ddp import StageModel, rollout, solve


def _cost(model, x0, us):
    return model.calc(model.create_data(), rollout(model, x0, us), us)


def _assert_gradient_matches_fd(model, x0, us, entries, h, rel, abs_):
    """The adjoint gradient of the cost at ``us`` equals central differences at the ``(k, j)`` entries."""
    g = model.cost_gradient(x0, us)
    for k, j in entries:
        up, um = us.copy(), us.copy()
        up[k, j] += h
        um[k, j] -= h
        fd = (_cost(model, x0, up) - _cost(model, x0, um)) / (2 * h)
        assert g[k, j] == pytest.approx(fd, rel=rel, abs=abs_), (k, j)


def _small_model(robot=None, task=None, **kw):
    n = 60
    dt = np.full(n, 0.005)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    ref = np.stack([0.05 * np.sin(3 * t), 0.03 * np.cos(2 * t) - 0.03, 0.02 * t], axis=-1) - 0.1
    return StageModel(dt, ref, robot=robot, task=task, **kw), n


def test_gradient_against_finite_differences_lq():
    model, n = _small_model()
    rng = np.random.default_rng(0)
    x0 = np.r_[model.reference[0] + 0.01, np.zeros(3)]
    us = rng.normal(0, 0.5, (n, 3))
    _assert_gradient_matches_fd(model, x0, us, [(0, 0), (7, 1), (31, 2), (n - 1, 0)], h=1e-6, rel=1e-6, abs_=1e-10)


def test_gradient_against_finite_differences_effort_penalty():
    """The effort / speed / stroke penalties with inverse dynamics: gradient by the adjoint vs FD."""
    robot = pkm_env.Robot()
    task = pkm_env.make_task("rotate-singular")
    model, n = _small_model(robot, task, w_effort=1e3, w_speed=1e3, w_stroke=1e3, rho=0.02, w_rigidity=1e3,
                            rigidity_floor=1.5)      # above any rigidity: the rigidity term is active everywhere
    model.reference = np.tile(task.start_zeta, (n + 1, 1))
    rng = np.random.default_rng(1)
    x0 = np.r_[task.start_zeta, 0.05, -0.02, 0.01]
    us = rng.normal(0, 1.0, (n, 3))
    _assert_gradient_matches_fd(model, x0, us, [(0, 0), (10, 1), (33, 2), (n - 1, 1)], h=1e-5, rel=1e-4, abs_=1e-8)


def test_lq_problem_solved_in_one_newton_step():
    """Tracking + acceleration cost with linear dynamics is a QP: the optimum has zero gradient."""
    model, n = _small_model()
    x0 = np.r_[model.reference[0], np.zeros(3)]
    res = solve(model, x0, np.zeros((n, 3)))
    assert res.converged and res.nit <= 3
    g = model.cost_gradient(x0, res.us)
    g0 = model.cost_gradient(x0, np.zeros((n, 3)))
    assert np.max(np.abs(g)) < 1e-6 * np.max(np.abs(g0))
    # the cost is monotone along the iterations and below the start
    assert all(b <= a for a, b in zip(res.history, res.history[1:])) and res.cost < res.initial_cost


def test_a_diverged_line_search_trial_is_rejected_not_scored(monkeypatch):
    """A trial rollout that overflows to NaN (seen: ddp-effort on random seed 20881) is skipped, not passed
    to the cost (whose inverse dynamics refuse NaN zeta); the solve still reaches the LQ optimum."""
    import planners.ddp as ddp

    model, n = _small_model()
    x0 = np.r_[model.reference[0], np.zeros(3)]
    forward, calls = ddp._forward, []

    def nan_at_full_step(model_, xs, us, k_ff, K_fb, a):
        calls.append(a)
        xn, un = forward(model_, xs, us, k_ff, K_fb, a)
        return (np.full_like(xn, np.nan), un) if a == 1.0 else (xn, un)

    def calc_refusing_nan(data, xs, us, calc=model.calc):
        assert np.all(np.isfinite(xs)), "a non-finite trial reached the cost"
        return calc(data, xs, us)

    monkeypatch.setattr(ddp, "_forward", nan_at_full_step)
    monkeypatch.setattr(model, "calc", calc_refusing_nan)
    res = solve(model, x0, np.zeros((n, 3)), max_iter=50)
    assert 1.0 in calls and 0.5 in calls                    # the full step diverged, the half step was taken
    assert res.cost < res.initial_cost and np.all(np.isfinite(res.xs))
    g = model.cost_gradient(x0, res.us)
    assert np.max(np.abs(g)) < 1e-4 * np.max(np.abs(model.cost_gradient(x0, np.zeros((n, 3)))))


def test_ddp_effort_plans_random_seed_20881():
    """The task whose diverged trial stopped ``ddp-effort`` (and ``optimal``, which starts from it)."""
    import planners

    robot = pkm_env.Robot()
    task = pkm_env.make_task("random", seed=20881)
    res = planners.plan("ddp-effort", robot, task)
    assert np.all(np.isfinite(res.zeta))


def test_stage_model_buffers():
    model, n = _small_model()
    data = model.create_data()
    assert data.Fx.shape == (n, 6, 6) and data.Fu.shape == (n, 6, 3)
    assert data.Lx.shape == (n + 1, 6) and data.Lxx.shape == (n + 1, 6, 6)
    assert data.Lu.shape == (n, 3) and data.Luu.shape == (n, 3, 3) and data.Lux.shape == (n, 3, 6)
    # the dynamics is the exact double integrator
    x = np.r_[0.1, 0.0, -0.1, 0.2, -0.1, 0.05]
    u = np.array([1.0, -2.0, 0.5])
    dt = model.dt[0]
    np.testing.assert_allclose(model.step(0, x, u), np.r_[x[:3] + dt * x[3:] + 0.5 * dt**2 * u, x[3:] + dt * u])
