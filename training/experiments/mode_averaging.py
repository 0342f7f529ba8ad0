"""Does the ensemble fail by averaging two modes? Its members alone, and a branch-keeping choice between them.

``python -m training.experiments.mode_averaging [--out training/evaluations/mode-averaging.json] [--tol 0.1]``

Issue 27, item 2. ``ensemble-accel-optimal-horizon`` acts with the mean of its two members' actions. Where
the expert is set-valued (two motions both nearly optimal, one per branch of the redundant joints) the
members may each pick one, and their mean neither. On the test-set tasks the ensemble fails (from its
evaluation file) this runs each member alone and :class:`BranchKeeping`, which acts with the mean where the
members agree and otherwise with the member nearest the previous action (so an episode stays on one
branch instead of averaging two); then the same on the 100 validation tasks, where a method is chosen.
Each task's success is the env's episode score (``training.evaluate.evaluate_policy``).
"""

from __future__ import annotations

import argparse
import gzip
import json
import sys
from pathlib import Path

import numpy as np

from baselines.policies import load_policy
from baselines.sb3_policy import SavedPolicy
from pkm_env.tasks import VALIDATION_SEEDS

from ..evaluate import evaluate_policy, trained_env_kwargs

__all__ = ["BranchKeeping", "members", "main"]

ROOT = Path(__file__).resolve().parents[2]
ENSEMBLE = ROOT / "training" / "zoo" / "ensemble-accel-optimal-horizon"
TEST_FILE = ROOT / "training" / "evaluations" / "test" / "ensemble-accel-optimal-horizon.json.gz"


def members(ensemble) -> list:
    """The members of a two-network :class:`SavedPolicy` ensemble, each as a policy alone (same normaliser)."""
    nets = [ensemble.model] + list(ensemble.members)
    return [SavedPolicy(net, ensemble.normalizer, {**ensemble.meta, "name": f"member{i}"}, ensemble.path)
            for i, net in enumerate(nets)]


class BranchKeeping:
    """A choice between the members of a two-network ensemble that keeps one branch.

    The members' mean where they agree (max abs difference <= ``tol``, action units), else the member whose
    action is nearest the previous executed one (the first step: the mean). Nothing model-based: learned.
    """

    def __init__(self, ensemble, tol: float = 0.1):
        self.members, self.tol, self.prev = members(ensemble), float(tol), None
        self.name = f"branch-keeping-{tol:g}"
        self.meta, self.observation_space, self.action_space = ensemble.meta, ensemble.observation_space, \
            ensemble.action_space

    def reset(self, task=None) -> None:
        """Forget the previous action (a new episode)."""
        self.prev = None

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        """``(action (3,) float32, None)`` for one raw observation."""
        acts = [m.predict(obs)[0].astype(float) for m in self.members]
        if self.prev is None or np.max(np.abs(acts[0] - acts[1])) <= self.tol:
            a = np.mean(acts, axis=0)
        else:
            a = min(acts, key=lambda x: float(np.sum((x - self.prev) ** 2)))
        self.prev = a
        return a.astype(np.float32), None


def _run(policy, tasks, env_kwargs) -> dict:
    r = evaluate_policy(policy, tasks, env_kwargs=env_kwargs)
    s = r["summary"]["random"]
    return {"success_rate": s["success_rate"], "terminated_rate": s["terminated_rate"],
            "mean_min_rigidity": s["mean_min_rigidity"], "solved": [t["seed"] for t in r["tasks"] if t["success"]]}


def main(argv: list[str] | None = None) -> int:
    """Command line of the module."""
    p = argparse.ArgumentParser(prog="python -m training.experiments.mode_averaging",
                                description=__doc__.splitlines()[0])
    p.add_argument("--out", default=None, help="write the JSON here (default: print it)")
    p.add_argument("--tol", type=float, default=0.1, help="agreement tolerance of the branch keeping (0.1)")
    args = p.parse_args(argv)
    ens = load_policy(ENSEMBLE)
    kw = trained_env_kwargs(ens.meta)
    test = json.load(gzip.open(TEST_FILE))
    failed = [("random", t["seed"]) for t in test["tasks"] if not t["success"]]
    out = {"command": "python -m training.experiments.mode_averaging " + " ".join(argv or sys.argv[1:]),
           "ensemble_test_failures": len(failed), "on_failures": {}, "validation": {}}
    policies = members(ens) + [BranchKeeping(ens, args.tol), ens]
    for pol in policies:
        out["on_failures"][pol.name] = _run(pol, failed, kw)
        out["validation"][pol.name] = _run(pol, [("random", s) for s in VALIDATION_SEEDS], kw)
        print(pol.name, {k: v["success_rate"] for k, v in (("failures", out["on_failures"][pol.name]),
                                                            ("validation", out["validation"][pol.name]))}, flush=True)
    solved = [set(out["on_failures"][m.name]["solved"]) for m in policies[:2]]
    out["solved_by_a_member_alone"] = len(solved[0] | solved[1])
    out["solved_by_both_members"] = len(solved[0] & solved[1])
    text = json.dumps(out, indent=1) + "\n"
    if args.out:
        Path(args.out).write_text(text)
    else:
        print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
