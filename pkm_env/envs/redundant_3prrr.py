"""``pkm_env/Redundant3PRRR-v0``: choose the redundant joints of a 3PRRR while its end-effector follows a task."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..errors import InvalidInputError
from ..execution import State, check_state
from ..robot import Robot
from ..scores import score_motion
from ..task_bank import DEFAULT_SIZE as DEFAULT_BANK_SIZE
from ..tasks import TASK_IDS, Task
from . import _core
from ._crosscheck import PymunkCrossCheck
from .action_modes import check_action_mode
from .observations import check_observation
from .realism import Realism
from .rendering import Renderer
from .task_source import (
    TaskCache,
    check_bank,
    check_pool,
    check_task_sampling,
    draw_training_seed,
    sampled_rows,
    select_task,
)

__all__ = ["Redundant3PRRR", "draw_training_seed", "select_task", "TaskCache", "check_common", "init_common",
           "terminated_scores", "check_task_sampling", "sampled_rows"]

EPISODE_SCORE_MODES = ("exact", "fast", None)
CROSSCHECK_MODES = (None, "pymunk")


def terminated_scores(fast: dict) -> dict:
    """The episode scores after a termination: the running ones of the motion so far, ``feasible`` False.

    Without the ``disturbed_*`` entries (no disturbance study of an incomplete path).
    """
    return {k: (False if k == "feasible" else v) for k, v in fast.items() if not k.startswith("disturbed_")}


def init_common(env, n, task, robot_params, dt, rigidity_threshold, reward_weights, episode_scores, disturbance,
                task_pool, render_mode, action_mode="velocity", *, task_bank=DEFAULT_BANK_SIZE, task_bank_dir=None,
                observation="basic", task_sampling=None, force_margin=None):
    """Set the attributes shared by the single (``n = 1``) and the vector env, after :func:`check_common`.

    ``task_pool``, ``task_bank``, ``task_sampling``, ``robot``, the task cache, ``task_spec``, ``episode_scores``,
    ``disturbance``, ``render_mode``, ``action_mode``, ``observation``, the batched core of ``n`` envs and ``dt``.
    """
    env.task_pool = check_pool(task_pool)
    env.task_bank, env.task_bank_dir = check_bank(task_bank, task_bank_dir)
    sampling = check_task_sampling(task_sampling, env.task_pool, env.task_bank)
    env.task_sampling = None if sampling is None else dict(task_sampling)
    env.robot = Robot(robot_params)
    env._tasks = TaskCache(env.robot, env.task_pool or 4, env.task_bank, env.task_bank_dir, sampling)
    env.task_spec = task
    env.episode_scores = episode_scores
    env.disturbance = bool(disturbance)
    env.render_mode = render_mode
    env._core = _core.Core(env.robot.params, n, dt, float(rigidity_threshold), _core.check_weights(reward_weights),
                           record=episode_scores == "exact", action_mode=check_action_mode(action_mode),
                           observation=check_observation(observation), force_margin=force_margin)
    env.action_mode = action_mode
    env.force_margin = env._core.force_margin
    env.observation = observation
    env.dt = env._core.dt


def check_common(task, episode_scores, crosscheck, rigidity_threshold, render_mode, metadata):
    """Validate the constructor arguments shared by the single and the vector env."""
    if not isinstance(task, Task) and task not in TASK_IDS:
        raise InvalidInputError(f"task: unknown task id {task!r}; valid: {', '.join(TASK_IDS)} or a Task")
    if episode_scores not in EPISODE_SCORE_MODES:
        raise InvalidInputError(f"episode_scores must be 'exact', 'fast' or None, got {episode_scores!r}")
    if crosscheck not in CROSSCHECK_MODES:
        raise InvalidInputError(f"crosscheck must be None or 'pymunk', got {crosscheck!r}")
    if not (isinstance(rigidity_threshold, (int, float)) and 0 < rigidity_threshold <= 1):
        raise InvalidInputError(f"rigidity_threshold must be in (0, 1], got {rigidity_threshold!r}")
    if render_mode is not None and render_mode not in metadata["render_modes"]:
        raise InvalidInputError(f"render_mode must be None or one of {metadata['render_modes']}, got {render_mode!r}")


class Redundant3PRRR(gym.Env):
    r"""Redundancy resolution of the 3PRRR planar parallel robot as a Gymnasium environment.

    ## Description
    The kinematically redundant 3PRRR (SPEC.md, paper `seed/000_f33f96b74e0a6ed2.txt`) has three
    revolute actuators `theta_i` and three prismatic actuators `zeta_i` moving the bases of its chains
    along three guides. A task prescribes the end-effector pose `X(t) = [x, y, alpha]`; the agent
    chooses the zeta motion, which decides the actuator efforts (by inverse dynamics, eq. 18 of the
    paper) and the rigidity `kappa_inv` (SPEC section 2). The goal is SPEC section 6's: a motion within
    the effort, stroke and speed limits that keeps the robot away from type II singularities.

    Within each control step of `dt` the zeta velocity goes linearly from the previous command to the
    new one (constant zetaddot), because 430 kg of drive inertia is reflected to each zeta axis; the
    robot is evaluated at the 1 ms sub-samples of the step (10 at the default `dt`).

    ## Action Space
    `Box(-1, 1, (3,), float32)`, scaled to `params.zeta_speed_limit` (0.17 m/s for the prototype).
    Out-of-box entries are clipped and counted in `info["action_clipped"]`; NaN or inf raise
    `pkm_env.InvalidInputError`.

    | Num | Action | Unit | Min | Max |
    |-----|--------|------|-----|-----|
    | 0 | commanded zetadot_1 at the end of the step / speed limit | 1 (0.17 m/s) | -1 | 1 |
    | 1 | commanded zetadot_2 at the end of the step / speed limit | 1 (0.17 m/s) | -1 | 1 |
    | 2 | commanded zetadot_3 at the end of the step / speed limit | 1 (0.17 m/s) | -1 | 1 |

    This is the default `action_mode="velocity"` (the paper's command).

    ## Action Space, acceleration mode
    `action_mode="acceleration"` (after Kiemel et al. 2020, "Learning robot trajectories subject to kinematic
    joint constraints"): the same `Box(-1, 1, (3,), float32)`, clipped and counted as above, but entry i picks
    the acceleration of zeta_i, constant over the step, inside its admissible interval `[lo_i, hi_i]`,
    computed from the state at the step's start (`pkm_env.envs.action_modes`). The map is linear on each side
    of 0: -1 gives `lo_i`, +1 gives `hi_i`, and 0 gives zero acceleration (the speed is held) wherever the
    interval contains 0, else the bound nearest to 0. So "do nothing" is the action 0 in every state, which
    is what a freshly initialised policy outputs. With 0 as the midpoint, the action that holds the speed
    would move with the interval, which the agent does not observe.

    | Num | Action | Unit | Min | Max |
    |-----|--------|------|-----|-----|
    | 0 | zetaddot_1: -1 lo_1, 0 zero (else the bound nearest 0), +1 hi_1 | 1 (interval) | -1 | 1 |
    | 1 | zetaddot_2: -1 lo_2, 0 zero (else the bound nearest 0), +1 hi_2 | 1 (interval) | -1 | 1 |
    | 2 | zetaddot_3: -1 lo_3, 0 zero (else the bound nearest 0), +1 hi_3 | 1 (interval) | -1 | 1 |

    The interval intersects the limits below in order of priority: a later limit never overrides an
    earlier one (where they conflict, the value of the earlier interval that violates the later one least).
    The force is affine in zetaddot at a fixed state; it is evaluated at the step's start and sub-samples.

    | Limit | Held by construction? | How |
    |-------|-----------------------|-----|
    | stroke, abs(zeta_i) <= 0.30 m | yes: no `"stroke"` termination | can stop at D = 0.5 F_max / m_zz (0.58 m/s^2) |
    | zeta speed, abs(zetadot_i) <= 0.17 m/s | yes, at every instant | speed linear within a step |
    | abs(zetaddot_i) <= 2 F_max / m_zz (2.3 m/s^2) | yes | bounds the axes' coupling |
    | zeta force, abs(F_i) <= 500 N | yes at every 1 ms sub-sample unless `action_infeasible` | 2 % margin |
    | revolute torques, abs(tau_i) <= 0.9 N m | no: to be learned | the path demands them |
    | rigidity, type II singularity crossings | no: to be learned | efforts grow like 1 / kappa_inv |
    | reach (every chain closes), theta speeds | no: to be learned | `"unreachable"` remains |

    `info["action_infeasible"]` (always False with `"velocity"`) marks a step whose force limit is not
    guaranteed. Either the force interval was empty on some axis (the path demands more than the drive can
    give, or braking for the stroke needs more force), or the step comes within 1 mm of the reach limit or
    below kappa_inv = 0.001, where the prediction is not reliable. The acceleration then still keeps the
    stroke and the speed limits and violates the force limit least. Uniform random actions on `random` tasks
    get it in 0.93 % of their steps (925 of 99,693 with the default robot, 944 with friction), and a
    zeta force over its limit only in such steps (163 of them; the largest peak on an unflagged step is
    0.980 of the limit): `python benchmarks/check_action_limits.py [--preset with_friction]`, asserted
    by `tests/pkm_env/test_action_modes.py` for both presets. The force bound
    relies on the reflected drive inertia: without it (`links_only`) the state moves too far within a
    step for the linear prediction, and the bound is not guaranteed. The observation is the same in both
    modes. The interval costs K + 7 more robot evaluations per step (compiled,
    `pkm_env/evaluator/interval_nb.py`, vectorised over blocks of envs as the step: about 2x the CPU time
    of a velocity-mode step at 1024 envs, measured on a loaded machine).

    ## Observation Space
    `Box(low, high, (32,), float32)`; each entry is scaled to O(1) and clipped to its bounds.
    `observation="lookahead"` appends 11 entries (`(43,)`): kappa_inv and the reach margin at the 4
    preview poses with the zeta coasting, and d kappa_inv / d zeta now (`pkm_env.envs.observations`);
    `observation="horizon"` 6 more (`(49,)`): the worst pose of the rest of the path for the zeta held.
    t is the time at the end of the last step; "peak" is over that step's sub-samples.

    | Num | Observation | Unit | Min | Max |
    |-----|-------------|------|-----|-----|
    | 0 | zeta_1 / zeta_max | 1 (0.30 m) | -1.1 | 1.1 |
    | 1 | zeta_2 / zeta_max | 1 (0.30 m) | -1.1 | 1.1 |
    | 2 | zeta_3 / zeta_max | 1 (0.30 m) | -1.1 | 1.1 |
    | 3 | zetadot_1 / speed limit | 1 (0.17 m/s) | -1 | 1 |
    | 4 | zetadot_2 / speed limit | 1 (0.17 m/s) | -1 | 1 |
    | 5 | zetadot_3 / speed limit | 1 (0.17 m/s) | -1 | 1 |
    | 6 | x(t) / 0.15 m | 1 (0.15 m) | -1.5 | 1.5 |
    | 7 | y(t) / 0.15 m | 1 (0.15 m) | -1.5 | 1.5 |
    | 8 | alpha(t) / (pi/3) | 1 (pi/3 rad) | -1.5 | 1.5 |
    | 9 | (x(t + 0.05 s) - x(t)) / 0.1 m | 1 (0.1 m) | -5 | 5 |
    | 10 | (y(t + 0.05 s) - y(t)) / 0.1 m | 1 (0.1 m) | -5 | 5 |
    | 11 | (alpha(t + 0.05 s) - alpha(t)) / 0.5 rad | 1 (0.5 rad) | -5 | 5 |
    | 12 | (x(t + 0.1 s) - x(t)) / 0.1 m | 1 (0.1 m) | -5 | 5 |
    | 13 | (y(t + 0.1 s) - y(t)) / 0.1 m | 1 (0.1 m) | -5 | 5 |
    | 14 | (alpha(t + 0.1 s) - alpha(t)) / 0.5 rad | 1 (0.5 rad) | -5 | 5 |
    | 15 | (x(t + 0.2 s) - x(t)) / 0.1 m | 1 (0.1 m) | -5 | 5 |
    | 16 | (y(t + 0.2 s) - y(t)) / 0.1 m | 1 (0.1 m) | -5 | 5 |
    | 17 | (alpha(t + 0.2 s) - alpha(t)) / 0.5 rad | 1 (0.5 rad) | -5 | 5 |
    | 18 | (x(t + 0.4 s) - x(t)) / 0.1 m | 1 (0.1 m) | -5 | 5 |
    | 19 | (y(t + 0.4 s) - y(t)) / 0.1 m | 1 (0.1 m) | -5 | 5 |
    | 20 | (alpha(t + 0.4 s) - alpha(t)) / 0.5 rad | 1 (0.5 rad) | -5 | 5 |
    | 21 | progress t / duration | 1 | 0 | 1 |
    | 22 | rigidity kappa_inv at t | 1 | 0 | 1 |
    | 23 | reach margin of chain 1 / 0.1 m | 1 (0.1 m) | -1 | 2 |
    | 24 | reach margin of chain 2 / 0.1 m | 1 (0.1 m) | -1 | 2 |
    | 25 | reach margin of chain 3 / 0.1 m | 1 (0.1 m) | -1 | 2 |
    | 26 | peak abs(tau_1) / limit over the last step | 1 (0.90 N m) | 0 | 10 |
    | 27 | peak abs(tau_2) / limit over the last step | 1 (0.90 N m) | 0 | 10 |
    | 28 | peak abs(tau_3) / limit over the last step | 1 (0.90 N m) | 0 | 10 |
    | 29 | peak abs(F_1) / limit over the last step | 1 (500 N) | 0 | 10 |
    | 30 | peak abs(F_2) / limit over the last step | 1 (500 N) | 0 | 10 |
    | 31 | peak abs(F_3) / limit over the last step | 1 (500 N) | 0 | 10 |

    The path is held at `X_end` after the end of the task (preview entries go to 0). The reach margin is
    `min(d - abs(l2 - l3), l2 + l3 - d)` with `d = abs(C_i - A_i)`: negative means the chain cannot close.

    ## Rewards
    The sum of these terms, each in `info` under its key (p: peak effort ratio of the step over the six
    actuators and the sub-samples, capped at 10; k: min kappa_inv over the sub-samples, 0 if det(A_hat)
    changed sign in the step; w: `reward_weights`, defaults in brackets):

    | Key | Term | Unit | Default weight |
    |-----|------|------|----------------|
    | `reward_rigidity` | `w * k` | 1 | 1.0 |
    | `reward_low_rigidity` | `-w * max(0, 1 - k / rigidity_threshold)` | 1 | 1.0 |
    | `reward_effort` | `-w * max(0, p - 1)` | 1 | 1.0 |
    | `reward_effort_shaping` | `-w * p**2` | 1 | 0.1 |
    | `reward_stroke` | `-w * clip((max abs(zeta) / zeta_max - 0.9) / 0.1, 0, 2)` | 1 | 1.0 |
    | `reward_speed` | `-w * clip((max joint speed / limit - 0.9) / 0.1, 0, 2)` over all six joints | 1 | 0.5 |
    | `reward_smoothness` | `-w * mean(((v_new - v_old) / speed limit)**2)` | 1 | 0.1 |
    | `reward_termination` | `-w` on termination | 1 | 20.0 |
    | `reward_min_rigidity` | `-w * (m_before - m_after)`, m: running min kappa_inv (score `min_rigidity`) | 1 | 0.0 |
    | `reward_reach_margin` | `-w * clip(1 - r / 0.01 m, 0, 2)`, r: min reach margin of the chains [m] | 1 | 0.0 |

    `reward_min_rigidity` is the SPEC score itself as a shaped reward: the running minimum starts at
    kappa_inv of the start pose, so its sum over an episode is `-w * (kappa_inv(0) - min_rigidity)`, paid
    in the steps where the minimum falls (off by default: the default reward is unchanged).

    `reward_reach_margin` warns of the termination `unreachable`: it acts when a chain's reach margin
    (observation entries 23-25) is within 1 cm of 0, a chain that cannot close, growing to `-2 w` beyond
    (off by default).

    ## Cost
    `info["cost"] = info["cost_effort"] + info["cost_rigidity"]` (>= 0, per step) for constrained RL;
    `SafetyCostWrapper` returns it as the 6-tuple of Safety-Gymnasium.

    | Key | Definition | Unit |
    |-----|------------|------|
    | `cost_effort` | `max(0, p - 1)`: normalised effort-limit excess (0 to 9) | 1 |
    | `cost_rigidity` | `max(0, 1 - k / rigidity_threshold)`: rigidity-threshold violation (0 to 1) | 1 |

    ## Starting State
    The task's `start_zeta` (SPEC section 5: the most rigid zeta at `X(0)` on the better branch), at
    rest. `task="random"` draws its task with `self.np_random` from the task bank (`pkm_env.task_bank`):
    the first `task_bank` training seeds (never a validation seed 9000-9099 or a held-out seed
    10000-10099), built once in one compiled batch and cached on disk (under `task_bank_dir`,
    `$PKM_ENV_CACHE_DIR` or `~/.cache/pkm-env`), so a reset costs microseconds. `task_pool=N` draws from
    the first N training seeds instead (those beyond the bank are built at their first draw by the fast
    start search, under 1 ms each, then kept); `task_bank=0` draws from all 2**31 training seeds, each
    built at its draw. `task_sampling={"bound_below": b, "share": s}` (a training curriculum) draws a share
    `s` of the `random` tasks from the bank's *hard* ones, those whose `branch_bound` (the SPEC section 5
    bound on the minimum rigidity the start branch allows) is below `b`, and the rest from all of it,
    with one uniform draw per task as without it. `reset(options={"task": id_or_Task, "task_seed": s})`
    picks the task of one episode (a seed outside the bank, e.g. a held-out one, is built by the same search;
    `s` an integer >= 0). `options={"start_zeta": z}` starts the episode at rest at `z` (3,) [m] instead of
    the task's `start_zeta` (a planner's own start, e.g. the `truncated` one's; within the stroke and
    reachable at the path's first pose, else an error that names it).

    ## Episode End
    - Termination: a zeta leaves the stroke (`info["termination_reason"] == "stroke"`) or a chain cannot
      close (`"unreachable"`) at a 1 ms sub-sample of the path (`t <= duration`), judged as the score
      `stroke_ok` is, with the one tolerance of `pkm_env.limits` (round-off only).
    - Truncation: the end of the path, after `ceil(duration / dt)` steps (150 for the two benchmark
      tasks). The env truncates itself; the registered `max_episode_steps=300` (the longest `random`
      task) only bounds it. The final `info["episode_scores"]` holds the SPEC section 6 scores of the
      motion performed: `"exact"` calls `pkm_env.scores.score_motion` on its 1 ms record (`motion()`;
      about 15 ms per episode); the default `"fast"` takes running maxima, minima and sums over the 1 ms
      sub-samples the env evaluates anyway (the same definitions; equal to `score_motion` to 1e-7,
      tested). `disturbed_*` are NaN unless `"exact"` with `disturbance=True`. After a termination the
      final `info["episode_scores"]` holds the same scores of the motion up to the termination, from the
      running values in both modes (`score_motion` judges complete paths only), with `feasible` False
      and without the `disturbed_*` entries.

    ## Arguments
    `gymnasium.make("pkm_env/Redundant3PRRR-v0", **kwargs)` with:

    | Name | Default | Unit | Description |
    |------|---------|------|-------------|
    | `task` | `"rotate-singular"` | - | `"rotate-singular"`, `"line-singular"`, `"random"` or a `Task` |
    | `robot_params` | `None` | - | a `RobotParams` or preset name; None: the prototype |
    | `dt` | `0.01` | s | control period, a multiple of 1 ms |
    | `rigidity_threshold` | `0.15` | 1 | kappa_inv below which the rigidity cost grows |
    | `reward_weights` | `None` | - | dict overriding some of the default weights above |
    | `episode_scores` | `"fast"` | - | `"fast"` (running, same definitions), `"exact"` (score_motion), None |
    | `disturbance` | `False` | - | with `"exact"`: also simulate the disturbance study (slow) |
    | `task_pool` | `None` | - | int N: `random` tasks from the first N training seeds, each built once |
    | `task_bank` | `4096` | - | training seeds in the cached task bank for `random` draws; 0: no bank |
    | `task_bank_dir` | `None` | - | folder of the task bank; None: `$PKM_ENV_CACHE_DIR` or `~/.cache/pkm-env` |
    | `crosscheck` | `None` | - | `"pymunk"`: drive the pymunk model along the motion each step (slow) |
    | `render_mode` | `None` | - | `"rgb_array"` or `"human"` |
    | `action_mode` | `"velocity"` | - | `"velocity"` (zeta speed command) or `"acceleration"` (limit-aware, above) |
    | `observation` | `"basic"` | - | `"basic"` (32 entries above), `"lookahead"` (+11, below) or `"horizon"` (+17) |
    | `task_sampling` | `None` | - | `{"bound_below": b, "share": s}`: share s of draws with `branch_bound` < b |
    | `model_error` | `None` | 1 | relative spreads of the true robot's dynamics (below) |
    | `observation_noise` | `0.0` | 1 | std of Gaussian noise on every observation entry (then clipped to the space) |
    | `action_delay` | `False` | - | True: each action is executed one control step late (the first step: 0) |
    | `force_margin` | `None` | 1 | acceleration mode: margin below the zeta force limit, in [0, 0.5] (None: 0.02) |

    `model_error`, `observation_noise`, `action_delay` (`pkm_env.envs.realism`): with `model_error`, each
    reset draws the episode's true robot (`env.true_robot`, seed `options["robot_seed"]` or one from
    `np_random`), on which the env integrates and scores; the controller's side (the acceleration mode's
    interval, `env.robot`) keeps the nominal robot. A `force_margin` of about the model error keeps the
    interval's forces inside the true robot's limits.

    ## Version History
    - v0: initial version. Added since, each off by default so that the default env is unchanged:
      `action_mode="acceleration"`, `observation="lookahead"`, `task="random"` from the task bank, the
      reward term `min_rigidity` (weight 0; `info` has one more key, `reward_min_rigidity`), `task_sampling`,
      the reward term `reach_margin` (weight 0; `info` key `reward_reach_margin`), `model_error`,
      `observation_noise`, `action_delay`, `force_margin`.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 100}

    def __init__(self, task="rotate-singular", robot_params=None, dt=0.01, rigidity_threshold=0.15,
                 reward_weights=None, episode_scores="fast", disturbance=False, task_pool=None, task_bank=4096,
                 task_bank_dir=None, crosscheck=None, render_mode=None, action_mode="velocity", observation="basic",
                 task_sampling=None, model_error=None, observation_noise=0.0, action_delay=False, force_margin=None):
        self._realism = Realism(model_error, observation_noise, action_delay)
        check_common(task, episode_scores, crosscheck, rigidity_threshold, render_mode, self.metadata)
        init_common(self, 1, task, robot_params, dt, rigidity_threshold, reward_weights, episode_scores, disturbance,
                    task_pool, render_mode, action_mode, task_bank=task_bank, task_bank_dir=task_bank_dir,
                    observation=observation, task_sampling=task_sampling, force_margin=force_margin)
        self.crosscheck = crosscheck
        self.action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        lo, hi = _core.observation_bounds(observation)
        self.observation_space = spaces.Box(lo, hi, dtype=np.float32)
        self._renderer = None
        self._crosscheck = None
        if crosscheck == "pymunk":
            self._crosscheck = PymunkCrossCheck(self.robot, self._core)
        self._idx0 = np.zeros(1, dtype=np.int64)
        self.true_robot = self.robot

    @property
    def task(self) -> Task | None:
        """The task of the current episode."""
        return self._core.tasks[0]

    # ------------------------------------------------------------------ API
    def reset(self, *, seed=None, options=None):
        """Start an episode at the task's start configuration; see the class docstring."""
        super().reset(seed=seed)
        task = select_task(self.task_spec, options, self.np_random, self._tasks, self.task_pool)
        self.true_robot = self._realism.true_robot(self.robot, options, self.np_random)
        self._core.set_robot(self.true_robot.params)
        start_zeta = (options or {}).get("start_zeta")
        if start_zeta is not None:           # another start configuration (a planner's own, e.g. truncated)
            start_zeta = check_state(self.robot, task, State(0.0, start_zeta, np.zeros(3)), self.dt).zeta
        self._core.reset(self._idx0, [task], start_zeta=None if start_zeta is None else start_zeta[None])
        if self._crosscheck is not None:
            self._crosscheck.reset(0)
        if self.render_mode == "human":
            self.render()
        info = {"task_id": task.task_id, "task_seed": task.seed, "duration": task.duration, "t": 0.0,
                "action_mode": self.action_mode}
        if self._realism.robot_seed is not None:
            info["robot_seed"] = self._realism.robot_seed
        return self._observe(), info

    def step(self, action):
        """One control step of ``dt``; returns ``obs, reward, terminated, truncated, info``."""
        try:
            a = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            a = None
        if a is None or a.shape != (3,) or not np.isfinite(a).all():
            raise InvalidInputError(f"action: expected 3 finite numbers in [-1, 1] (out-of-box values are "
                                    f"clipped), got {action!r}")
        if self._crosscheck is not None:
            z0, v0 = self._core.zeta[0].copy(), self._core.zd[0].copy()
        info = self._core.info_row(self._core.step(self._realism.action(a)[None]), 0)
        reward = info.pop("reward")
        terminated, truncated = info.pop("terminated"), info.pop("truncated")
        stroke = info.pop("stroke_exit")
        del info["unreachable"]
        if self._crosscheck is not None:
            info.update(self._crosscheck.step(z0, v0, 0))
        if terminated:
            info["termination_reason"] = "stroke" if stroke else "unreachable"
            if self.episode_scores is not None:
                info["episode_scores"] = terminated_scores(self._core.fast_scores(0))
        elif truncated and self.episode_scores is not None:
            info["episode_scores"] = self.scores()
        if self.render_mode == "human":
            self.render()
        return self._observe(), reward, terminated, truncated, info

    def _observe(self) -> np.ndarray:
        """The observation of the current state, with the observation noise if any."""
        space = self.observation_space
        return self._realism.observe(self._core.observation()[0], self.np_random, space.low, space.high)

    def scores(self) -> dict:
        """SPEC section 6 scores of the motion performed so far (meant for a completed path)."""
        if self.episode_scores == "fast":
            return self._core.fast_scores(0)
        t, zeta, zd, zdd = self.motion()
        return score_motion(self.true_robot, self.task, t, zeta, zd, zdd, disturbance=self.disturbance).as_dict()

    def motion(self):
        """The 1 ms record ``t (N,), zeta, zetadot, zetaddot (N, 3)`` of the episode on ``task.sample_times()``.

        Needs ``episode_scores="exact"`` (which records the commands).
        """
        if not self._core.record:
            raise InvalidInputError("motion() needs episode_scores='exact', which records the motion")
        return self._core.motion(0)

    def render(self):
        """Draw the robot (``rgb_array``: (H, W, 3) uint8; ``human``: a pygame-ce window)."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        if self._renderer is None:
            self._renderer = Renderer(self.robot.params, self.render_mode, self.metadata["render_fps"])
        return self._renderer.render(self._core, 0)

    def close(self):
        """Close the window, if any."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # --------------------------------------------------------------- state
    def get_state(self) -> dict:
        """A copy of the full state (for planners and tests); restore with :meth:`set_state`."""
        state = self._core.get_state(0)
        state["np_random"] = self.np_random.bit_generator.state
        if self.true_robot is not self.robot or self._realism.action_delay:    # model error, delay
            state["realism"] = {**self._realism.get_state(), "true_robot": self.true_robot}
        return state

    def set_state(self, state: dict) -> None:
        """Restore a state from :meth:`get_state`; the next step continues exactly as from there."""
        state = dict(state)
        rng_state = state.pop("np_random", None)
        realism = state.pop("realism", None)
        if realism is not None:
            self._realism.set_state(realism)
            self.true_robot = realism["true_robot"]
            self._core.set_robot(self.true_robot.params)
        self._core.set_state(0, state)
        if rng_state is not None:
            self.np_random.bit_generator.state = rng_state

    def __getstate__(self):
        d = self.__dict__.copy()
        d["_renderer"] = None
        return d

