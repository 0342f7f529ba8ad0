"""Benchmark tasks: end-effector paths with a quintic rest-to-rest time law (SPEC section 5).

A :class:`Task` is a path ``X(t)`` from ``X_start`` to ``X_end`` in ``duration`` seconds with the quintic
``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5`` (zero rate and acceleration at both ends), plus the branch-aware
start configuration ``start_zeta``. Tasks hold no integration and no scores (see :mod:`pkm_env.scores`).

>>> import pkm_env
>>> task = pkm_env.tasks.make_task("rotate-singular")
>>> X, Xdot, Xddot = task.pose(task.sample_times())
"""

from __future__ import annotations

import functools

import numpy as np

from .errors import InvalidInputError, UnreachableError
from .evaluator import quintic, rigidity_sign
from .params import RobotParams
from .start_search import random_task
from .task_rule import (
    _DEG,
    _GRID_POINTS,
    _PATH_SAMPLES,
    _RANDOM_MAX_DRAWS,
    _RANDOM_MIN_BOUND,
    Task,
    _frozen_task,
    draw_random_candidate,
    rule_constants,
)

__all__ = ["TASK_IDS", "HELDOUT_SEEDS", "VALIDATION_SEEDS", "VALIDATION_EXTRA_SEEDS", "TEST_SEEDS",
           "NEVER_TRAINED_SEEDS", "Task",
           "make_task", "quintic", "rigidity_grid", "branch_start", "zeta_grid", "draw_random_candidate",
           "reference_random_task", "rule_constants"]

TASK_IDS = ("rotate-singular", "line-singular", "random")
#: seeds of the held-out ``random`` tasks; training never draws from this range
HELDOUT_SEEDS = range(10000, 10100)
#: seeds of the validation ``random`` tasks (evaluated during training, never trained on)
VALIDATION_SEEDS = range(9000, 9100)
#: 900 more validation seeds, after :data:`VALIDATION_SEEDS` in the ``validation`` suite when more than 100 tasks
#: are asked for (``eval_episodes``, ``--n``): at 99-100 % success one task of 100 is one point, too coarse to
#: select among the best networks. Treated as :data:`TEST_SEEDS` are: demonstrations skip them, distillation
#: refuses them, training's uniform draw over ~2^31 seeds is not changed for them.
VALIDATION_EXTRA_SEEDS = range(30000, 30900)
#: seeds of the large test set (1000 ``random`` tasks, ``python -m training.evaluate POLICY --suite test``): a
#: tighter estimate than the 100 held-out tasks, for reports only (never selection). Not excluded from
#: training's uniform draw over ~2^31 seeds (keeping the draws of existing seeds unchanged), which reaches
#: one of these seeds with probability ~1000 / 2^31 per episode (~0.05 tasks in 100,000 episodes); the default
#: task bank and the shipped task pools, demonstrations and DAgger / distillation seeds are all below 20000, and
#: demonstrations (``baselines.recording.reserved_seeds``) and distillation seeds (``pkm train --algo distil``)
#: refuse or skip these.
TEST_SEEDS = range(20000, 21000)
#: every seed range that training never uses, each with its name: demonstrations skip them
#: (``baselines.recording.reserved_seeds``), distillation refuses a task range that reaches one
#: (``training.train``); the task bank's index skips the first two (``pkm_env.task_bank.EXCLUDED_SEEDS``)
NEVER_TRAINED_SEEDS = (("validation", VALIDATION_SEEDS), ("held-out", HELDOUT_SEEDS), ("test", TEST_SEEDS),
                       ("validation", VALIDATION_EXTRA_SEEDS))

def rigidity_grid(params: RobotParams, X, zeta, *, mask_stroke: bool = True):
    """kappa_inv and the sign of det(A_hat) for every pair of poses and zeta, unreachable ones masked.

    The evaluator's :func:`pkm_env.evaluator.rigidity_sign` over the grid of pairs (tested against an SVD).

    X : (P, 3) array_like, [m, m, rad]; zeta : (G, 3) array_like, [m]; ``mask_stroke=False`` evaluates
    zeta outside the stroke too. Returns ``kappa`` (P, G) (0 where unreachable or outside the stroke)
    and ``sign`` (P, G) in {-1, 0, +1}
    (0 where unreachable).
    """
    X = np.asarray(X, dtype=float)[:, None, :]                               # (P, 1, 3)
    zeta = np.asarray(zeta, dtype=float)[None, :, :]                         # (1, G, 3)
    return rigidity_sign(params, X, zeta, mask_stroke=mask_stroke)


def zeta_grid(zeta_max: float, n: int, center=None, half: float | None = None) -> np.ndarray:
    """(n^3, 3) grid of zeta [m], over the stroke or over a cube around ``center`` clipped to it."""
    if center is None:
        axes = [np.linspace(-zeta_max, zeta_max, n)] * 3
    else:
        axes = [np.clip(np.linspace(c - half, c + half, n), -zeta_max, zeta_max) for c in center]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def branch_start(params: RobotParams, X_path, *, grid_points: int = _GRID_POINTS, refine: int = 4):
    """Branch-aware most-rigid start (SPEC section 5) for a path sampled at poses ``X_path``.

    X_path : (P, 3) array_like, [m, m, rad], ``X_path[0]`` the start pose.
    Returns ``(start_zeta (3,) [m], sign, bound, other_bound)``; ``bound`` is the minimum over the path of
    the best kappa_inv on the chosen branch (grid estimate). Raises :class:`UnreachableError` if no zeta
    of the grid reaches some pose of the path.
    """
    Z = zeta_grid(params.zeta_max, grid_points)
    kappa, sign = rigidity_grid(params, X_path, Z)                           # (P, G)
    if np.any(np.max(kappa, axis=1) <= 0.0):
        p = int(np.argmin(np.max(kappa, axis=1)))
        raise UnreachableError(f"pose {np.round(np.asarray(X_path)[p], 4).tolist()} of the path is unreachable "
                               f"for every zeta within the stroke +-{params.zeta_max} m")
    bounds = {s: float(np.min(np.max(np.where(sign == s, kappa, 0.0), axis=1))) for s in (1, -1)}
    best = 1 if bounds[1] >= bounds[-1] else -1
    # most rigid zeta at X(0) on that branch: grid argmax, then shrinking local grids
    k0 = np.where(sign[0] == best, kappa[0], -1.0)
    z = Z[int(np.argmax(k0))]
    k_best = float(np.max(k0))
    half = 2.0 * params.zeta_max / (grid_points - 1)
    X0 = np.asarray(X_path[:1], dtype=float)
    for _ in range(refine):
        Zl = zeta_grid(params.zeta_max, 7, center=z, half=half)
        kl, sl = rigidity_grid(params, X0, Zl)
        kl = np.where(sl[0] == best, kl[0], -1.0)
        i = int(np.argmax(kl))
        if kl[i] > k_best:
            z, k_best = Zl[i], float(kl[i])
        half /= 3.0
    return np.array(z, dtype=float), best, bounds[best], bounds[-best]


def reference_random_task(params: RobotParams, seed: int) -> Task:
    """The ``random`` task of ``seed`` by the numpy grid search :func:`branch_start` (the reference, ~70 ms)."""
    rng = np.random.default_rng(seed)
    for _ in range(_RANDOM_MAX_DRAWS):
        X_start, X_end, duration = draw_random_candidate(rng)
        try:
            z, sign, bound, other = branch_start(params, _path_samples(X_start, X_end))
        except UnreachableError:
            continue
        if bound >= _RANDOM_MIN_BOUND:
            break
    else:  # pragma: no cover - never seen with the presets
        raise UnreachableError(f"no reachable random task found for seed {seed} in {_RANDOM_MAX_DRAWS} draws")
    return _frozen_task("random", seed, duration, X_start, X_end, z, sign, bound, other)


def _benchmark_poses(task_id: str):
    if task_id == "rotate-singular":
        return np.array([0.0, 0.0, -20.0 * _DEG]), np.array([0.0, 0.0, -60.0 * _DEG]), 1.5
    return np.array([-0.15, 0.0, -40.0 * _DEG]), np.array([0.15, 0.0, -40.0 * _DEG]), 1.5


def _path_samples(X_start, X_end, n=_PATH_SAMPLES):
    s = np.linspace(0.0, 1.0, n)[:, None]
    return X_start + s * (X_end - X_start)


@functools.lru_cache(maxsize=256)
def _cached_task(task_id: str, seed: int | None, params: RobotParams) -> Task:
    if task_id == "random":
        return random_task(params, seed)             # the same rule, compiled (reference: reference_random_task)
    else:
        X_start, X_end, duration = _benchmark_poses(task_id)
        z, sign, bound, other = branch_start(params, _path_samples(X_start, X_end))
    return _frozen_task(task_id, seed, duration, X_start, X_end, z, sign, bound, other)


def make_task(task_id: str, *, seed: int | None = None, robot=None) -> Task:
    """The task called ``task_id`` (one of :data:`TASK_IDS`) for ``robot`` (default: the prototype).

    Parameters
    ----------
    task_id : str
        ``"rotate-singular"``, ``"line-singular"`` or ``"random"``.
    seed : int, optional
        Required for ``"random"`` (a seeded draw of reachable end poses and duration); ignored otherwise.
    robot : Robot or RobotParams, optional
        The robot whose stroke and geometry define ``start_zeta``.

    Raises
    ------
    InvalidInputError
        On an unknown id (the message lists the valid ones) or a missing/invalid seed.
    UnreachableError
        If a pose of the path is unreachable for every zeta within the stroke.

    """
    if task_id not in TASK_IDS:
        raise InvalidInputError(f"unknown task id {task_id!r}; valid: {', '.join(TASK_IDS)}")
    if task_id == "random":
        if seed is None or isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise InvalidInputError(f"task 'random' needs seed= an integer >= 0, got {seed!r}")
        seed = int(seed)
    else:
        seed = None
    if robot is None:
        params = RobotParams.prototype()
    elif isinstance(robot, RobotParams):
        params = robot
    elif hasattr(robot, "params"):
        params = robot.params
    else:
        raise InvalidInputError(f"robot must be a Robot or RobotParams, got {type(robot).__name__}")
    return _cached_task(task_id, seed, params)
