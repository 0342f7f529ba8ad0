"""Ship a trained policy into ``training/zoo/<name>/``: its three policy files plus the held-out ``eval.json``.

``python -m training.ship runs/bc --name bc-ddp-effort [--stroke-guard] [--int16] [--force]``
``python -m training.ship training/zoo/bc-ensemble128-ddp-effort-mix --shield --name NAME`` (a shield folder)

Copies ``policy.zip``, ``obs_norm.npz``, ``validation.json`` with its ``learning_curve.png``
(:mod:`training.learning_curve`; an ensemble's ``validation_member<i>.json`` with
``learning_curve_member<i>.png``) and ``meta.json`` (adding ``name``, the ship command and, with
``--stroke-guard``, the :class:`baselines.safety.StrokeGuard` settings that ``load_policy`` then applies),
and writes ``eval.json`` by :func:`training.evaluate.evaluate_policy` on the ``heldout`` suite (100 random
tasks, seeds 10000-10099, and both benchmark tasks). With ``--int16`` every actor weight of the shipped models is
rounded to its int16 step per output row (:mod:`baselines.int16_weights`) and ``meta.json`` says
``"weight_format": "int16-rows"`` and ``"rounded_from": RUN`` (with RUN's own ``ship_command`` before this one when
RUN is a shipped folder): a new network (RUN's rounded), evaluated as shipped, whose compiled pass reads half the
bytes.

With ``--shield`` the zoo folder holds only ``meta.json`` (the :class:`baselines.shield.LookaheadShield`
settings, ``--shield-config`` JSON overriding the defaults, and the path of the base policy folder ``run``,
which is not copied) and ``eval.json``. ``--fallback`` does the same for the verified fallback
(:class:`baselines.verified_fallback.VerifiedFallback`; ``--fallback-config`` JSON of its settings):
``python -m training.ship training/zoo/bc-ensemble128-ddp-effort-mix --fallback --name NAME``.
"""

from __future__ import annotations

import argparse
import json
import shlex
import shutil
import sys
from pathlib import Path

from baselines.demonstrations import find_dataset
from baselines.errors import require
from baselines.int16_weights import round_actor_weights
from baselines.numpy_policy import export_actor
from baselines.policies import load_policy, prepare_output_dir
from baselines.shield import save_shielded_policy
from baselines.verified_fallback import save_fallback_policy

from . import ZOO_DIR
from .evaluate import evaluate_policy, suite_tasks, trained_env_kwargs
from .learning_curve import find_history, plot_learning_curve, read_history, x_label_for

GUARD = {"zeta_max": 0.30, "v_max": 0.17, "dt": 0.01, "margin_m": 0.001, "brake_acc": 0.3}


def main(argv: list[str] | None = None) -> int:
    """Command line of the module."""
    parser = argparse.ArgumentParser(prog="python -m training.ship", description=__doc__.splitlines()[0])
    parser.add_argument("run", help="policy folder written by pkm train")
    parser.add_argument("--name", required=True, help="zoo folder name")
    parser.add_argument("--stroke-guard", action="store_true", help="ship with the stroke guard on")
    parser.add_argument("--int16", action="store_true", help="round the actor's weights to int16 steps per output "
                        "row (meta.json weight_format int16-rows)")
    parser.add_argument("--shield", action="store_true", help="ship RUN (a policy folder) behind the lookahead shield")
    parser.add_argument("--shield-config", default="{}", help="JSON of ShieldConfig fields (with --shield)")
    parser.add_argument("--fallback", action="store_true", help="ship RUN (a policy folder) behind the verified "
                        "fallback")
    parser.add_argument("--fallback-config", default="{}", help="JSON of FallbackConfig fields (with --fallback)")
    parser.add_argument("--force", action="store_true", help="replace an existing zoo folder")
    parser.add_argument("--zoo", default=str(ZOO_DIR), help="zoo root (default training/zoo)")
    args = parser.parse_args(argv)
    if args.shield and args.fallback:
        parser.error("--shield and --fallback: choose one filter")
    if args.int16 and (args.shield or args.fallback):
        parser.error("--int16 rounds a network's weights: ship the network with it, then its filter")
    torch = require("torch", "train")
    torch.set_num_threads(1)
    src = Path(args.run)
    load_policy(src)                                   # refuse a broken folder before copying
    ship_command = "python -m training.ship " + shlex.join(argv if argv is not None else sys.argv[1:])   # shell-quoted
    if args.shield:
        return _ship_filter(src, args, ship_command, "shield", args.shield_config, save_shielded_policy)
    if args.fallback:
        return _ship_filter(src, args, ship_command, "fallback", args.fallback_config, save_fallback_policy)
    out = prepare_output_dir(Path(args.zoo) / args.name, force=args.force)
    for f in ["policy.zip", "obs_norm.npz"] + sorted(x.name for x in src.glob("policy_*.zip")):
        shutil.copy2(src / f, out / f)
    meta = json.loads((src / "meta.json").read_text())
    earlier = meta.get("ship_command")
    meta["name"] = args.name
    meta["trained_in"] = str(src)
    meta["ship_command"] = ship_command
    ds = meta.get("dataset") or {}
    if ds.get("path"):                      # record how the demonstrations were made (pkm demos settings)
        descriptions = []
        for d in str(ds["path"]).split(","):
            try:
                descriptions.append(json.loads((find_dataset(d.strip()) / "metadata.json").read_text())
                                    .get("description", ""))
            except (ValueError, OSError):
                descriptions.append("(dataset not found at ship time)")
        meta["dataset"] = dict(ds, descriptions=descriptions)
    if args.stroke_guard:
        meta["stroke_guard"] = dict(GUARD)
    else:
        meta.pop("stroke_guard", None)
    if args.int16:
        _round_to_int16(out, src)
        meta["weight_format"] = "int16-rows"
        meta["rounded_from"] = str(src)
        if earlier:                          # src was shipped itself: both commands reproduce this folder
            meta["ship_command"] = [*(earlier if isinstance(earlier, list) else [earlier]), ship_command]
    (out / "meta.json").write_text(json.dumps(meta, indent=2) + "\n")
    history = find_history(src)
    if history is not None:                 # the learning curve of the run, next to the policy
        shutil.copy2(history, out / "validation.json")
        plot_learning_curve(read_history(history), out / "learning_curve.png", title=args.name,
                            x_label=x_label_for(meta.get("algo", "")))
    for member in sorted(src.glob("validation_member*.json")):   # an ensemble's members' curves
        index = member.stem.removeprefix("validation_member")
        shutil.copy2(member, out / member.name)
        plot_learning_curve(read_history(member), out / f"learning_curve_member{index}.png",
                            title=f"{args.name}, member {index}", x_label=x_label_for(_member_algo(meta, index)))
    _write_eval(out, args.name, meta)
    export_actor(load_policy(out))                     # the torch-free copy (actor.npz) for the core install
    return 0


def _round_to_int16(out: Path, src: Path) -> None:
    """Round the actor weights of ``src``'s SB3 models to int16 steps per output row, saved into ``out``.

    ``policy.zip`` and ``policy_<i>.zip`` of ``out`` are replaced (:func:`baselines.int16_weights.round_actor_weights`).
    """
    policy = load_policy(src)
    files = ["policy.zip"] + [f"policy_{i}.zip" for i in range(1, len(policy.members) + 1)]   # load_policy's order
    for model, f in zip([policy.model] + list(policy.members), files):
        round_actor_weights(model)
        model.save(out / f)


def _member_algo(meta: dict, index: str) -> str:
    """The algorithm of an ensemble's member ``index`` (``meta["member_algos"]``), else the ensemble's."""
    algos = meta.get("member_algos") or []
    return str(algos[int(index)]) if index.isdigit() and int(index) < len(algos) else str(meta.get("algo", ""))


def _write_eval(out: Path, name: str, meta: dict) -> None:
    """Evaluate the shipped folder on the held-out suite into ``eval.json`` and print the summary."""
    policy = load_policy(out)
    env_kwargs = trained_env_kwargs(meta)
    result = evaluate_policy(policy, suite_tasks("heldout"), env_kwargs=env_kwargs, progress=True)
    result.update({"policy": str(out), "suite": "heldout", "env_kwargs": env_kwargs,
                   "command": f"python -m training.evaluate training/zoo/{name} --suite heldout "
                              f"--out training/zoo/{name}/eval.json --force"})
    (out / "eval.json").write_text(json.dumps(result, indent=2, default=float) + "\n")
    print(json.dumps(result["summary"], indent=2, default=float))


def _ship_filter(src: Path, args, ship_command: str, option: str, config_json: str, save) -> int:
    """``--shield`` / ``--fallback``: a zoo folder with the filter's ``meta.json`` (naming ``src``) and ``eval.json``.

    ``option``: the flag's name for errors; ``config_json``: its ``--*-config`` JSON; ``save``:
    :func:`baselines.shield.save_shielded_policy` or :func:`baselines.verified_fallback.save_fallback_policy`.
    """
    try:
        config = json.loads(config_json)
    except ValueError as exc:
        raise SystemExit(f"--{option}-config: not valid JSON: {exc}") from None
    out = prepare_output_dir(Path(args.zoo) / args.name, force=args.force)
    save(src, out, config=config, name=args.name, command=ship_command)
    _write_eval(out, args.name, json.loads((out / "meta.json").read_text()))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
