"""The large test set's table: each policy's success and rigidity on 1000 random tasks, with 95 % intervals.

``python -m training.test_set [--expert optimal] [--update-doc docs/results.md]``

Reads the evaluation files of ``training/evaluations/test/`` (written by ``python -m training.evaluate
POLICY --suite test --out training/evaluations/test/NAME.json``: seeds 20000-20999,
:data:`pkm_env.tasks.TEST_SEEDS`; stored as ``NAME.json.gz`` by ``gzip -n``, plain ``.json`` is read too)
and prints, per policy, in the report's groups: the success rate with its Wilson 95 % interval, the
terminated rate, the mean min rigidity (terminated = 0, as ``summarise``); against the expert on the same
tasks, the paired success difference and the rigidity ratio, each with a 95 % interval (normal
approximation of the paired differences for the success; a seeded paired bootstrap, 2000 resamples, for
the ratio); for a filtered policy its override rate (SPEC section 8); and the compute per task as
median, p99 and max (SPEC section 6; from the evaluation run, ``--workers 2`` on the 2-core machine: a loaded
machine, so the times are upper figures). 100 held-out tasks give a
success rate to about +-5 points; 1000 to about +-1.5, which is what a 5-point target needs. For reports
only: nothing is selected on these tasks.

``--update-doc FILE`` rewrites the block between :data:`BEGIN` and :data:`END` in FILE (a test fails when
that block no longer equals a fresh :func:`table`).
"""

from __future__ import annotations

import argparse
import gzip
import json
import math
import sys
from pathlib import Path

import numpy as np

from pkm_env.errors import InvalidInputError
from pkm_env.tasks import TEST_SEEDS

from .report.groups import GROUPS, policy_group
from .report.readme import replace_block

__all__ = ["TEST_DIR", "BEGIN", "END", "wilson_interval", "load_results", "table", "update_doc", "main"]

ROOT = Path(__file__).resolve().parents[1]
#: where the test-set evaluation files are
TEST_DIR = ROOT / "training" / "evaluations" / "test"
#: the markers of the generated block in a markdown file
BEGIN = "<!-- test-set table: written by python -m training.test_set --update-doc; do not edit -->"
END = "<!-- end of test-set table -->"
#: the group names of docs/results.md's tables (the report's own titles are ``report.groups.GROUP_TITLES``)
DOC_GROUP_NAMES = {"planner": "planner (expert)", "learned": "learned", "filter": "model-based filter alone",
                   "learned+filter": "learned + filter"}
_Z = 1.959963984540054           # the standard normal's 97.5 % quantile


def wilson_interval(successes: int, n: int) -> tuple[float, float]:
    """Wilson score 95 % interval ``(low, high)`` of a binomial rate with ``successes`` out of ``n`` >= 1."""
    if not (isinstance(n, int) and n >= 1 and 0 <= successes <= n):
        raise InvalidInputError(f"need 0 <= successes <= n and n >= 1, got successes={successes!r}, n={n!r}")
    p, z2 = successes / n, _Z * _Z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = _Z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def _group(policy: str) -> str:
    """The report group of an evaluation file's ``policy`` spec (a planner name, a folder, ``fallback:X``)."""
    if policy.startswith("fallback:"):     # the verified fallback around X: a filter alone around "hold"
        return "filter" if policy == "fallback:hold" else "learned+filter"
    if policy.startswith("shield:"):       # the lookahead shield around a built-in policy
        return "filter"
    folder = ROOT / policy
    if (folder / "meta.json").is_file():
        return policy_group(json.loads((folder / "meta.json").read_text()))
    return "planner"


def load_results(directory=TEST_DIR) -> dict:
    """The test-set files of ``directory``, by name: arrays over the tasks in seed order.

    ``{name: {"policy", "group", "seeds" (n,), "success" (n,) bool, "terminated" (n,), "rigidity" (n,),
    "compute_s" (n,), "override_rate"}}``: ``rigidity`` is each task's min rigidity, 0 where the episode
    terminated; ``compute_s`` its compute [s] (planning, or all ``predict`` calls plus ``reset``; NaN if the file
    has none);
    ``override_rate`` the file's share of steps where a filter overrode the network (the verified fallback's
    fallback share), or None. Raises :class:`~pkm_env.errors.InvalidInputError` for a file whose tasks are
    not all the test set's seeds, or one that is not an evaluation file.
    """
    out = {}
    for path in sorted([*Path(directory).glob("*.json"), *Path(directory).glob("*.json.gz")]):
        name = path.name.removesuffix(".gz").removesuffix(".json")
        if name in out:
            raise InvalidInputError(f"{path}: {name!r} is in the folder twice (.json and .json.gz)")
        try:
            data = json.loads(gzip.decompress(path.read_bytes()) if path.suffix == ".gz" else path.read_text())
            tasks = [t for t in data["tasks"] if t["task_id"] == "random"]
        except (json.JSONDecodeError, KeyError, TypeError, OSError, EOFError) as err:
            raise InvalidInputError(f"{path}: not an evaluation file ({err})") from err
        seeds = np.array([t["seed"] for t in tasks])
        if data.get("suite") != "test" or sorted(seeds.tolist()) != list(TEST_SEEDS):
            raise InvalidInputError(f"{path}: not a complete --suite test evaluation (seeds "
                                    f"{TEST_SEEDS.start}-{TEST_SEEDS.stop - 1})")
        order = np.argsort(seeds)
        rig = [0.0 if t["terminated"] or t.get("min_rigidity") is None or not math.isfinite(t["min_rigidity"])
               else float(t["min_rigidity"]) for t in tasks]
        out[name] = {"policy": data["policy"], "group": _group(data["policy"]), "seeds": seeds[order],
                     "success": np.array([bool(t["success"]) for t in tasks])[order],
                     "terminated": np.array([bool(t["terminated"]) for t in tasks])[order],
                     "rigidity": np.array(rig)[order],
                     "compute_s": np.array([float(t.get("compute_s", math.nan)) for t in tasks])[order],
                     "override_rate": ((data.get("summary") or {}).get("random") or {}).get("override_rate")}
    return out


def _ratio_interval(num: np.ndarray, den: np.ndarray, n_boot: int = 2000, seed: int = 0) -> tuple[float, float]:
    """Paired bootstrap 95 % interval of ``mean(num) / mean(den)`` (resampling tasks, ``seed``)."""
    idx = np.random.default_rng(seed).integers(0, len(num), (n_boot, len(num)))
    ratios = num[idx].mean(axis=1) / den[idx].mean(axis=1)
    return float(np.quantile(ratios, 0.025)), float(np.quantile(ratios, 0.975))


def table(results: dict | None = None, expert: str = "optimal") -> str:
    """The markdown table of ``results`` (:func:`load_results` by default), compared with ``expert``'s file."""
    results = load_results() if results is None else results
    if expert not in results:
        raise InvalidInputError(f"expert {expert!r}: no test-set file; have {sorted(results)}")
    ref = results[expert]
    lines = [f"| group | policy | success [95 % interval] | terminated | mean min rigidity | success - {expert}'s "
             f"[95 %] | rigidity / {expert}'s [95 %] | override rate | compute per task median / p99 / max [s] |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name, r in sorted(results.items(), key=lambda kv: (GROUPS.index(kv[1]["group"]), -kv[1]["success"].mean(),
                                                            kv[0])):
        n, k = len(r["success"]), int(r["success"].sum())
        lo, hi = wilson_interval(k, n)
        row = [DOC_GROUP_NAMES.get(r["group"], r["group"]), f"`{name}`",
               f"{100 * k / n:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]", f"{100 * r['terminated'].mean():.1f} %",
               f"{r['rigidity'].mean():.3f}"]
        if name == expert:
            row += ["", ""]
        else:
            d = r["success"].astype(float) - ref["success"].astype(float)
            se = d.std(ddof=1) / math.sqrt(n) if n > 1 else math.nan
            rlo, rhi = _ratio_interval(r["rigidity"], ref["rigidity"])
            row += [f"{100 * d.mean():+.1f} [{100 * (d.mean() - _Z * se):+.1f}, {100 * (d.mean() + _Z * se):+.1f}]",
                    f"{100 * r['rigidity'].mean() / ref['rigidity'].mean():.1f} % [{100 * rlo:.1f}, {100 * rhi:.1f}]"]
        row.append("" if r.get("override_rate") is None else f"{100 * r['override_rate']:.1f} %")
        c = r.get("compute_s")
        row.append("" if c is None or not np.all(np.isfinite(c)) else
                   f"{np.median(c):.3g} / {np.percentile(c, 99):.3g} / {np.max(c):.3g}")
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def update_doc(path, text: str) -> bool:
    """Replace the block between :data:`BEGIN` and :data:`END` in the file ``path`` by ``text``; True if changed.

    The README summary's block mechanism (:func:`training.report.readme.replace_block`) with these markers:
    an :class:`~pkm_env.errors.InvalidInputError` (nothing written) unless each is there once, in order.
    """
    path = Path(path)
    doc = path.read_text()
    new = replace_block(doc, text, source=str(path), start=BEGIN, end=END)
    if new != doc:
        path.write_text(new)
    return new != doc


def main(argv=None) -> int:
    """Command line: print the table, or write it into a markdown file's block."""
    parser = argparse.ArgumentParser(prog="python -m training.test_set", description=__doc__.splitlines()[0])
    parser.add_argument("--expert", default="optimal", help="the file name (without .json) compared against")
    parser.add_argument("--dir", default=str(TEST_DIR), help="the folder of the test-set evaluation files")
    parser.add_argument("--update-doc", metavar="FILE", help="write the table into FILE's generated block")
    args = parser.parse_args(argv)
    try:
        text = table(load_results(args.dir), args.expert)
        if args.update_doc:
            changed = update_doc(args.update_doc, text)
            print(f"{args.update_doc}: {'updated' if changed else 'unchanged'}")
        else:
            print(text)
    except InvalidInputError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
