"""Learning curves of a training run: success rate and mean min rigidity on the validation tasks vs env steps.

``python -m training.learning_curve RUN [--out RUN/learning_curve.png]`` plots ``RUN/validation.json``
(the periodic evaluations that :class:`training.validation.Evaluator` writes during ``pkm train``) and,
where given, a reference level (the expert's figures) as dashed lines. ``training.ship`` writes one next to
every shipped policy that has a ``validation.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from baselines.errors import require
from baselines.policy_folder import read_meta_json
from pkm_env.errors import InvalidInputError

__all__ = ["read_history", "plot_learning_curve", "find_history", "x_label_for", "main"]


def find_history(run) -> Path | None:
    """The ``validation.json`` of a run folder (or of its parent, for a ``best/`` or checkpoint folder)."""
    run = Path(run)
    for d in (run, run.parent, run.parent.parent):
        if (d / "validation.json").is_file():
            return d / "validation.json"
    return None


def read_history(path) -> list:
    """The list of evaluations in ``validation.json`` (each with ``step``, ``success_rate``, ``mean_min_rigidity``)."""
    try:
        history = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise InvalidInputError(f"{str(path)!r} is not a readable validation.json: {exc}") from exc
    if not isinstance(history, list) or not all(isinstance(h, dict) and "step" in h and "success_rate" in h
                                                and "mean_min_rigidity" in h for h in history):
        raise InvalidInputError(f"{str(path)!r}: expected a list of evaluations with step, success_rate and "
                                "mean_min_rigidity")
    return history


def x_label_for(algo: str) -> str:
    """The x axis of a run's curve: DAgger and distillation runs count rounds (``step`` = round), the others env steps.

    A DAgger run with PPO after it (``"bc+dagger+ppo"``) validates the clone and the DAgger result at step 0
    and then counts PPO's env steps; so does a distillation with PPO after it (``"distil+ppo"``, at step 0 the
    distilled network). The stages are read before an ensemble's ``-ensembleK`` suffix
    (``training.experiments.assemble_ensemble`` appends it to its first member's algo).
    """
    stages = str(algo).split("-ensemble")[0].split("+")
    if "distil" in stages:
        return ("PPO env steps (at 0: the distilled network)" if stages[-1] == "ppo" else
                "distillation round (0: the student's start)")
    if "dagger" in stages and stages[-1] == "ppo":
        return "PPO env steps (at 0: clone, DAgger result)"
    return "DAgger round (0: the behaviour clone)" if "dagger" in stages else "env steps"


def plot_learning_curve(history: list, path, *, title: str = "", reference: dict | None = None,
                        x_label: str = "env steps") -> Path:
    """Write the PNG ``path``: success rate and mean min kappa_inv (validation tasks) against ``step``.

    ``reference``: optional ``{"label", "success_rate", "mean_min_rigidity"}`` drawn as horizontal dashed lines;
    ``x_label``: what ``step`` counts (env steps; DAgger rounds, see :func:`x_label_for`).
    """
    plt = require("matplotlib.pyplot", "report")
    steps = [h["step"] for h in history]
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    for ax, key, label in zip(axes, ("success_rate", "mean_min_rigidity"),
                              ("success rate", "mean min kappa_inv (failures count 0)")):
        ax.plot(steps, [h[key] for h in history], marker="o", ms=3)
        if reference is not None and key in reference:
            ax.axhline(reference[key], ls="--", color="grey", label=reference.get("label", "reference"))
            ax.legend(fontsize=8, loc="lower right")
        ax.set_xlabel(x_label)
        ax.set_ylabel(label)
        ax.set_ylim(0, 1)
        ax.grid(alpha=0.3)
    n = history[0].get("n") if history else None
    fig.suptitle(title + (f" (validation tasks: {n} random seeds from 9000)" if n else ""), fontsize=9)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    """Command line of the module."""
    parser = argparse.ArgumentParser(prog="python -m training.learning_curve", description=__doc__.splitlines()[0])
    parser.add_argument("run", help="training run folder (holding validation.json)")
    parser.add_argument("--out", default=None, help="PNG path (default RUN/learning_curve.png)")
    parser.add_argument("--title", default=None)
    parser.add_argument("--x-label", default=None,
                        help="x axis label (default: DAgger rounds for a DAgger run's meta.json, else env steps)")
    args = parser.parse_args(argv)
    hist = find_history(args.run)
    if hist is None:
        print(f"error: no validation.json in {args.run!r} or its parents", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else Path(args.run) / "learning_curve.png"
    meta = read_meta_json(hist.parent) if (hist.parent / "meta.json").is_file() else {}
    algo = meta.get("algo", "") if isinstance(meta, dict) else ""
    plot_learning_curve(read_history(hist), out, title=args.title or Path(args.run).name,
                        x_label=args.x_label or x_label_for(algo))
    print(out)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
