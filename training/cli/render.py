"""``pkm render``: an episode of a policy (or planner) as a GIF or MP4 of the env's rgb_array frames."""

from __future__ import annotations

from training.render import render_episode, write_animation

from ._planning import add_task_options


def configure(parser) -> None:
    """Add the options of ``pkm render``."""
    parser.add_argument("policy", help="a planner name, a saved policy folder, or fallback:FOLDER")
    add_task_options(parser)
    parser.add_argument("--out", required=True, help="the animation to write (.gif or .mp4)")
    parser.add_argument("--every", type=int, default=2, help="a frame every N control steps (default 2)")
    parser.add_argument("--fps", type=int, default=25, help="frames per second of the file (default 25)")
    parser.add_argument("--force", action="store_true", help="replace an existing --out file")


def run(args) -> int:
    """Roll the policy out on the task, keep the frames and write them."""
    frames, ep = render_episode(args.policy, args.task, args.seed, every=args.every)
    path = write_animation(args.out, frames, args.fps, force=args.force)
    scores = ep.final_info.get("episode_scores", {})
    success = bool(scores.get("feasible")) and not ep.terminations[-1]
    print(f"{path}: {len(frames)} frames of {len(ep)} steps; success {success}, "
          f"min rigidity {scores.get('min_rigidity', float('nan')):.3f}")
    return 0
