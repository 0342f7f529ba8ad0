"""``pkm crosscheck``: the analytic model against pymunk (and MuJoCo when installed), as a table."""

from __future__ import annotations

import json

from pkm_env.crosscheck.compare import format_table, run_all


def configure(parser) -> None:
    """Add the options of ``pkm crosscheck``."""
    parser.add_argument("--preset", action="append", choices=["prototype", "links_only", "with_friction"],
                        help="robot preset (repeatable; default: prototype and links_only)")
    parser.add_argument("--no-mujoco", action="store_true", help="skip the MuJoCo rows even if mujoco is installed")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def run(args) -> int:
    """Run every comparison; exit status 0 when every row is within its tolerance, 1 otherwise."""
    presets = tuple(args.preset) if args.preset else ("prototype", "links_only")
    rows = run_all(presets, mujoco=not args.no_mujoco)
    ok = all(r["ok"] for r in rows)
    if args.json:
        print(json.dumps({"ok": ok, "rows": rows}, indent=2))
    else:
        print(format_table(rows))
        print(f"\n{sum(r['ok'] for r in rows)} of {len(rows)} comparisons within tolerance")
    return 0 if ok else 1
