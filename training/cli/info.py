"""``pkm info``: the default robot's parameters and the rigidity of the benchmark paths at zeta = 0."""

from __future__ import annotations

import dataclasses
import json

import numpy as np

from pkm_env import Robot, RobotParams


def configure(parser) -> None:
    """Add the options of ``pkm info``."""
    parser.add_argument("--preset", default="prototype", help="robot preset (prototype, links_only, with_friction)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def run(args) -> int:
    """Print the parameters and, for the plain 3RRR (zeta = 0), rigidity along both benchmark paths."""
    robot = Robot(RobotParams.preset(args.preset))
    s = np.linspace(0.0, 1.0, 201)
    alpha = np.deg2rad(-20.0 - 40.0 * s)
    rotate = np.stack([0 * s, 0 * s, alpha], axis=-1)
    line = np.stack([-0.15 + 0.30 * s, 0 * s, np.full_like(s, np.deg2rad(-40.0))], axis=-1)
    zero = np.zeros(3)
    det = robot.det_A_hat(rotate, zero)
    crossing = np.where(np.diff(np.sign(det)) != 0)[0]
    out = {
        "params": dataclasses.asdict(robot.params),
        "zeta0_rotate_singular": {
            "min_rigidity": float(robot.rigidity(rotate, zero).min()),
            "det_A_hat_sign_change_alpha_deg": [float(np.rad2deg(alpha[i])) for i in crossing],
        },
        "zeta0_line_singular": {"max_rigidity": float(robot.rigidity(line, zero).max())},
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"3PRRR preset '{args.preset}'")
    for k, v in out["params"].items():
        print(f"  {k:22s} {v}")
    r = out["zeta0_rotate_singular"]
    print(f"rotate-singular with zeta = 0: min kappa_inv {r['min_rigidity']:.2e}, det(A_hat) changes sign at "
          f"alpha = {', '.join(f'{a:.1f}' for a in r['det_A_hat_sign_change_alpha_deg'])} deg")
    print(f"line-singular with zeta = 0: max kappa_inv {out['zeta0_line_singular']['max_rigidity']:.3f}")
    return 0
