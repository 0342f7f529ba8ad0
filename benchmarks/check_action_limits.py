"""The acceleration mode's limits under uniform random actions: the figures of issue 12's limit check.

    python benchmarks/check_action_limits.py [--envs 500] [--steps 200] [--preset prototype]

Runs ``envs x steps`` steps of uniform random actions in [-1, 1]^3 on random tasks (the native vector env,
``action_mode="acceleration"``, as ``tests/pkm_env/test_action_modes.py::test_random_actions_keep_the_limits``
does) and prints: the steps taken, stroke terminations, the largest zeta speed / limit and |zeta| / stroke,
the steps flagged ``info["action_infeasible"]``, the largest peak zeta force / limit over the 1 ms
sub-samples of the unflagged and of the flagged steps, and the steps over the force limit in each group.
"""

import argparse

import numpy as np

from pkm_env.envs.vector import Redundant3PRRRVectorEnv


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--envs", type=int, default=500)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--preset", default="prototype", help="robot_params preset (prototype, with_friction, ...)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    n = args.envs
    env = Redundant3PRRRVectorEnv(n, task="random", action_mode="acceleration", robot_params=args.preset)
    env.reset(seed=args.seed)
    c = env._core
    rng = np.random.default_rng(args.seed + 1)
    out = dict(steps=0, stroke_terminations=0, max_speed_ratio=0.0, max_stroke_ratio=0.0, flagged=0,
               max_force_ratio_unflagged=0.0, max_force_ratio_flagged=0.0, over_limit_unflagged=0,
               over_limit_flagged=0)
    for _ in range(args.steps):
        _, _, terminated, _, info = env.step(rng.uniform(-1, 1, (n, 3)).astype(np.float32))
        live = info["_t"]
        reasons = info.get("termination_reason", np.full(n, ""))
        flag = info["action_infeasible"] & live
        force = c.ratio[:, 3:].max(-1)
        out["steps"] += int(live.sum())
        out["stroke_terminations"] += int(np.sum(terminated & (reasons == "stroke")))
        out["max_speed_ratio"] = max(out["max_speed_ratio"], float(np.abs(c.zd[live]).max() / c.vmax))
        out["max_stroke_ratio"] = max(out["max_stroke_ratio"], float(np.abs(c.zeta[live]).max() / c.params.zeta_max))
        out["flagged"] += int(flag.sum())
        for key, mask in (("unflagged", live & ~flag), ("flagged", flag)):
            if mask.any():
                out[f"max_force_ratio_{key}"] = max(out[f"max_force_ratio_{key}"], float(force[mask].max()))
                out[f"over_limit_{key}"] += int(np.sum(mask & (force > 1.0)))
    for key, v in out.items():
        print(f"{key:28s} {v:,.4f}" if isinstance(v, float) else f"{key:28s} {v:,}")
    return out


if __name__ == "__main__":
    main()
