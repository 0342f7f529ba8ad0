"""The compiled IKR flow (planners._ikr_nb) against the numpy reference (planners.ikr.phi and its loop)."""

import numpy as np
import pytest

import pkm_env
import planners.ikr as ikr

pytest.importorskip("numba")
from planners._ikr_nb import _phi, constants  # noqa: E402


def test_compiled_phi_equals_the_reference():
    """phi at 400 random poses and zeta (about two thirds unreachable): the same value to 1e-12."""
    robot = pkm_env.Robot()
    c = constants(robot.params)
    rng = np.random.default_rng(3)
    X = rng.uniform([-0.3, -0.3, -1.2], [0.3, 0.3, 1.2], (400, 3))
    Z = rng.uniform(-0.3, 0.3, (400, 3))
    for opts in (dict(w_stroke=0.0, d_stroke=0.03, w_reach=1.0, d_reach=0.02),
                 dict(w_stroke=2.0, d_stroke=0.05, w_reach=0.5, d_reach=0.04)):
        ref = ikr.phi(robot.params, X, Z, **opts)
        mine = np.array([_phi(c, *X[i], *Z[i], *opts.values()) for i in range(len(X))])
        np.testing.assert_allclose(mine, ref, rtol=0, atol=1e-12)
    reachable = robot.is_reachable(X, Z)
    assert 50 < reachable.sum() < 350


def _reference(robot, task, **options):
    """The plan of the numpy flow (the module's compiled flow switched off for the call)."""
    saved, ikr._nb = ikr._nb, None
    try:
        return ikr.plan_ikr(robot, task, **options)
    finally:
        ikr._nb = saved


def _plans(robot, task, **options):
    return ikr.plan_ikr(robot, task, **options), _reference(robot, task, **options)


@pytest.mark.parametrize("task_id", ["line-singular", "rotate-singular", 30001, 30006])
@pytest.mark.parametrize("substeps", [1, 2])
def test_compiled_flow_equals_the_reference(task_id, substeps):
    """Where the flow never rides a stroke end (no kink in its rate) the two plans agree to 1e-9 m."""
    robot = pkm_env.Robot()
    task = pkm_env.make_task(task_id) if isinstance(task_id, str) else pkm_env.make_task("random", seed=task_id)
    compiled, reference = _plans(robot, task, substeps=substeps)
    assert compiled["t"].shape == reference["t"].shape
    np.testing.assert_allclose(compiled["zeta"], reference["zeta"], rtol=0, atol=1e-9)


def test_compiled_flow_is_as_close_as_the_reference_to_itself():
    """Where the flow rides a stroke end, round-off decides the step it leaves it: the reference moved by
    1e-13 m at the start differs from itself by about as much as the compiled plan differs from it."""
    robot = pkm_env.Robot()
    for seed in (30000, 30004):
        task = pkm_env.make_task("random", seed=seed)
        compiled, reference = _plans(robot, task)
        moved = _reference(robot, task, zeta0=np.asarray(task.start_zeta) + 1e-13)
        gap = np.abs(compiled["zeta"] - reference["zeta"]).max()
        own = np.abs(moved["zeta"] - reference["zeta"]).max()
        assert own > 1e-5                                   # the reference is sensitive here
        assert gap < 5 * own and gap < 5e-3
        assert np.all(np.abs(compiled["zeta"]) <= robot.params.zeta_max)
