"""``pkm compile``: compile numba's kernels once and cache them (env, task search, IKR, shield, networks).

numba compiles a kernel at its first call and caches it next to its module (``cache=True``). In a fresh
checkout every process that needs a kernel before the cache holds it compiles it again: the two workers of
``pytest -n 2`` or of ``--workers 2`` would each spend the minute. ``pkm compile`` calls every kernel
once, through the public code paths, so that later processes load them from the cache. It prints what it
compiled and how long it took; nothing else changes (without numba it says so and does nothing).
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np

import pkm_env
import planners
from baselines.parallel import fan_out
from baselines.policies import load_policy
from baselines.shield import HoldPolicy, LookaheadShield
from pkm_env.envs import ENV_ID, numba_available
from pkm_env.envs.vector import Redundant3PRRRVectorEnv
from pkm_env.errors import InvalidInputError
from training import BEST_NETWORK, ZOO_DIR


def configure(parser) -> None:
    """Add the options of ``pkm compile``."""
    parser.add_argument("--workers", type=int, default=1,
                        help="processes compiling groups of kernels at once (default 1; the CI uses 2)")


def _steps(env, action, n: int = 3) -> None:
    env.reset(seed=0)
    for _ in range(n):
        env.step(action)


def kernels() -> list:
    """``[(what, callable)]``: each call compiles (or loads) one group of kernels."""

    def vector(mode, observation):                # basic: past an episode's end (the vector env's scores)
        _steps(Redundant3PRRRVectorEnv(2, task="random", task_pool=2, action_mode=mode, observation=observation),
               np.zeros((2, 3), np.float32), 400 if observation == "basic" else 3)

    def shield():
        env = gym.make(ENV_ID, task="line-singular")
        policy = LookaheadShield(HoldPolicy())
        obs, _ = env.reset(seed=0)
        policy.reset(env.unwrapped.task)
        for _ in range(3):
            obs, *_ = env.step(policy.predict(obs)[0])
        policy.predict_outcome(obs, np.zeros((2, 3)))

    def networks():                               # the compiled forward pass of a shipped network and ensemble
        for name in (BEST_NETWORK, "ensemble-accel-optimal-horizon"):
            if (ZOO_DIR / name / "meta.json").is_file():
                policy = load_policy(ZOO_DIR / name)
                policy.predict(np.zeros(policy.observation_space.shape, np.float32))

    out = [(f"env {mode}, {obs}", lambda m=mode, o=obs: vector(m, o))
           for mode in ("velocity", "acceleration") for obs in ("basic", "lookahead", "horizon")]
    out += [("env single", lambda: _steps(gym.make(ENV_ID, task="random", action_mode="acceleration",
                                                   observation="horizon"), np.zeros(3, np.float32))),
            ("task start search", lambda: pkm_env.make_task("random", seed=987654321)),
            ("IKR flow", lambda: planners.plan("ikr", pkm_env.Robot(), pkm_env.make_task("line-singular"))),
            ("lookahead shield", shield), ("policy networks", networks)]
    return out


def compile_group(what: str) -> tuple[str, float]:
    """Call the kernel group ``what`` (a name of :func:`kernels`); returns ``(what, seconds)``."""
    t0 = time.perf_counter()
    dict(kernels())[what]()
    return what, time.perf_counter() - t0


def run(args) -> int:
    """Call every kernel group once (on ``--workers`` processes); print each group's time."""
    if not (isinstance(args.workers, int) and args.workers >= 1):
        raise InvalidInputError(f"--workers must be an integer >= 1, got {args.workers!r}")
    if not numba_available():
        print("numba is not installed (extra 'fast'): nothing to compile; the numpy reference runs instead")
        return 0
    start = time.perf_counter()
    names = [what for what, _ in kernels()]
    for what, seconds in fan_out(compile_group, names, workers=args.workers, desc="kernel groups",
                                 cost=lambda w: w == "lookahead shield"):         # the longest group first
        print(f"{what}: {seconds:.1f} s", flush=True)
    print(f"compiled (or loaded from numba's cache) in {time.perf_counter() - start:.1f} s")
    return 0
