"""``pkm demos``: record expert (planner) rollouts through the env as a Minari dataset."""

from __future__ import annotations

from baselines.parallel import add_fan_out_arguments, fan_out_options
from baselines.recording import record_demonstrations
from pkm_env.envs.observations import OBSERVATIONS
from pkm_env.errors import InvalidInputError


def configure(parser) -> None:
    """Add the options of ``pkm demos``."""
    parser.add_argument("--expert", default="optimal",
                        help="planner: truncated, ikr, ddp, ddp-effort, optimal (default optimal: the most rigid "
                             "feasible planner, max-min rigidity under hard limits; needs casadi, extra data)")
    parser.add_argument("--task", default="random", help="task id (random: seeds from --seed on)")
    parser.add_argument("--episodes", type=int, default=10, help="number of episodes (>= 1)")
    parser.add_argument("--out", required=True, help="dataset root folder (MINARI_DATASETS_PATH)")
    parser.add_argument("--seed", type=int, default=0, help="first random-task seed / noise seed (default 0)")
    parser.add_argument("--noise", type=float, default=0.0,
                        help="std of Gaussian noise on the executed actions (DART); labels stay clean")
    parser.add_argument("--noisy-copies", type=int, default=0,
                        help="also record each task this many extra times with noise (clean run first)")
    parser.add_argument("--only-feasible", action="store_true",
                        help="keep only tasks where the expert's clean episode is feasible (filtered expert)")
    parser.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                        help="planner option (repeatable), e.g. --option rho=0.85 (numbers parsed)")
    parser.add_argument("--action-mode", choices=("velocity", "acceleration"), default="velocity",
                        help="the env's action mode the labels are for (default velocity; acceleration: the "
                             "inverse of the limit-aware action map, clipped to its admissible interval)")
    parser.add_argument("--observation", choices=OBSERVATIONS, default="basic",
                        help="the env's observation set recorded (default basic; lookahead: +11 entries, as the "
                             "PPO policies use; horizon: +17; see docs/environment.md)")
    parser.add_argument("--force-margin", type=float, default=None,
                        help="acceleration mode: the env's relative margin below the zeta force limit, in [0, 0.5] "
                             "(default the env's, 0.02; a larger one keeps room for model error)")
    parser.add_argument("--force", action="store_true", help="overwrite an existing output folder")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_fan_out_arguments(parser)


def demo_env_kwargs(args) -> dict | None:
    """The env kwargs ``--observation`` and ``--force-margin`` ask for (None: the defaults)."""
    kw = {}
    if args.observation != "basic":
        kw["observation"] = args.observation
    if args.force_margin is not None:
        kw["force_margin"] = args.force_margin
    return kw or None


def run(args) -> int:
    """Record the demonstrations and print where they are."""
    options = {}
    for item in args.option:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise InvalidInputError(f"--option expects KEY=VALUE, got {item!r}")
        try:
            options[key] = int(value) if value.lstrip("-").isdigit() else float(value)
        except ValueError:
            options[key] = value
    path = record_demonstrations(args.expert, args.task, args.episodes, args.out, seed=args.seed,
                                 noise_std=args.noise, noisy_copies=args.noisy_copies,
                                 only_feasible=args.only_feasible, planner_options=options, force=args.force,
                                 progress=not args.no_progress, action_mode=args.action_mode,
                                 env_kwargs=demo_env_kwargs(args),
                                 **fan_out_options(args))
    print(f"dataset written to {path}")
    return 0
