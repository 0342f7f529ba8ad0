"""The house's import rules, read from the source with ``ast`` (nothing is imported).

- dependencies point one way: ``pkm_env <- planners <- baselines <- training`` (the ``pkm`` CLI is
  :mod:`training.cli`, in the top layer, so it needs no exception);
- the project's own modules are imported at the top of a module, never inside a function (function-level
  imports are for optional extras: torch, stable-baselines3, numba, matplotlib, minari, mujoco, casadi);
- no import circles among the project's modules (every import counts, function-level ones too;
  ``if TYPE_CHECKING:`` imports do not);
- no package imports another top-level package's private module or private name (``_core``, ``_grid``):
  the owner exports what others need under a public name.

Each failure names ``file:line`` and the import.
"""

from __future__ import annotations

import ast
import functools
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: top-level packages, bottom layer first
LAYERS = ("pkm_env", "planners", "baselines", "training")
RANK = {name: i for i, name in enumerate(LAYERS)}


@dataclass(frozen=True)
class Edge:
    """One import statement of a project module by a project module."""

    source: str          # importing module, dotted
    target: str          # imported module, dotted (a submodule when ``from pkg import sub``)
    names: tuple         # names taken from the target (``from target import a, b``); () for ``import target``
    where: str           # "path/to/file.py:line"
    in_function: bool
    type_checking: bool  # under ``if TYPE_CHECKING:``
    text: str            # the statement as written


def _modules() -> dict[str, tuple[Path, bool]]:
    """Dotted module name -> (file, is_package) for every module of the four packages."""
    out = {}
    for pkg in LAYERS:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            is_pkg = parts[-1] == "__init__"
            out[".".join(parts[:-1] if is_pkg else parts)] = (path, is_pkg)
    return out


MODULES = _modules()


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _edges_of(module: str, is_pkg: bool, source: str, rel: str) -> list[Edge]:
    """Every import of a project module in ``source`` (the text of ``module``, shown as ``rel``)."""
    tree = ast.parse(source, filename=rel)
    package = module.split(".") if is_pkg else module.split(".")[:-1]
    edges: list[Edge] = []

    def add(target: str, names: tuple, node: ast.AST, in_function: bool, type_checking: bool) -> None:
        if target.split(".")[0] in RANK:
            if isinstance(node, ast.ImportFrom):
                text = f"from {'.' * node.level}{node.module or ''} import {', '.join(a.name for a in node.names)}"
            else:
                text = f"import {', '.join(a.name for a in node.names)}"
            edges.append(Edge(module, target, names, f"{rel}:{node.lineno}", in_function, type_checking, text))

    def visit(node: ast.AST, in_function: bool, type_checking: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.Import):
                for alias in child.names:
                    add(alias.name, (), child, in_function, type_checking)
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    base = package[:len(package) - (child.level - 1)]
                    target = ".".join(base + ([child.module] if child.module else []))
                else:
                    target = child.module or ""
                plain = []
                for alias in child.names:          # ``from pkg import submodule`` is an edge to the submodule
                    sub = f"{target}.{alias.name}"
                    if sub in MODULES:
                        add(sub, (), child, in_function, type_checking)
                    else:
                        plain.append(alias.name)
                if plain:
                    add(target, tuple(plain), child, in_function, type_checking)
            visit(child, in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)),
                  type_checking or (isinstance(child, ast.If) and _is_type_checking(child.test)))

    visit(tree, False, False)
    return edges


@functools.cache
def _edges() -> tuple[Edge, ...]:
    """Every project import of every module (parsed once per process, when a test first asks)."""
    return tuple(e for module, (path, is_pkg) in MODULES.items()
                 for e in _edges_of(module, is_pkg, path.read_text(encoding="utf-8"),
                                    path.relative_to(ROOT).as_posix()))


def _report(problems: list[str], what: str) -> str:
    return f"{len(problems)} {what}:\n  " + "\n  ".join(problems)


def test_the_walk_sees_the_project():
    assert {"pkm_env.kinematics", "planners.ddp", "baselines.rollout", "training.cli.main"} <= set(MODULES)
    assert len(_edges()) > 100


def test_no_upward_import():
    """A module imports only its own layer and the layers below it."""
    bad = [f"{e.where}: {e.text}  ({e.source.split('.')[0]} may not import {e.target.split('.')[0]}, a layer above)"
           for e in _edges() if RANK[e.target.split(".")[0]] > RANK[e.source.split(".")[0]]]
    assert not bad, _report(bad, "upward imports (order: " + " <- ".join(LAYERS) + ")")


def test_project_imports_at_module_top():
    """The project's own modules are imported at module level; only optional extras may be imported lazily."""
    bad = [f"{e.where}: {e.text}  (inside a function: move it to the top of the module)"
           for e in _edges() if e.in_function]
    assert not bad, _report(bad, "function-level imports of project modules")


def _private_part(e: Edge) -> str | None:
    """The first private component of the imported module path or of the imported names, if any."""
    for part in e.target.split(".")[1:]:
        if part.startswith("_") and not part.startswith("__"):
            return part
    return next((n for n in e.names if n.startswith("_") and not n.startswith("__")), None)


def test_no_cross_package_private_import():
    """``_name`` modules and objects are private to their top-level package."""
    bad = []
    for e in _edges():
        private = _private_part(e)
        if private and e.source.split(".")[0] != e.target.split(".")[0]:
            bad.append(f"{e.where}: {e.text}  ({private!r} is private to {e.target.split('.')[0]}: export it)")
    assert not bad, _report(bad, "cross-package private imports")


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module, or a module importing itself (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def strong(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1 or v in graph.get(v, ()):
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            strong(v)
    return out


def test_no_import_circle():
    """The imports between the project's modules form no circle (a lazy import does not break one)."""
    runtime = [e for e in _edges() if not e.type_checking and e.target in MODULES]
    graph: dict[str, set[str]] = {}
    for e in runtime:
        graph.setdefault(e.source, set()).add(e.target)
    problems = []
    for comp in _cycles(graph):
        members = set(comp)
        lines = [f"{e.where}: {e.text}" for e in runtime if e.source in members and e.target in members]
        problems.append(" <-> ".join(comp) + "\n    " + "\n    ".join(lines))
    assert not problems, _report(problems, "import circles")


@pytest.mark.parametrize("module, is_pkg, source, target, names", [
    ("baselines.policies", False, "from pkm_env.envs import _core\n", "pkm_env.envs._core", ()),
    ("baselines.policies", False, "from . import _mlp_nb\n", "baselines._mlp_nb", ()),
    ("pkm_env.envs.vector", False, "from ..tasks import make_task, TASK_IDS\n", "pkm_env.tasks",
     ("make_task", "TASK_IDS")),
    ("training.report", True, "from .build import build_report\n", "training.report.build", ("build_report",)),
    ("planners.ikr", False, "from . import _require_positive\n", "planners", ("_require_positive",)),
])
def test_imports_are_resolved(module, is_pkg, source, target, names):
    """Relative imports resolve against the module's package; ``from pkg import sub`` is an edge to ``pkg.sub``."""
    (edge,) = _edges_of(module, is_pkg, source, "x.py")
    assert (edge.target, edge.names, edge.where, edge.in_function) == (target, names, "x.py:1", False)


def test_the_checks_catch_what_they_forbid():
    """An upward, a lazy and a private cross-package import are each seen; TYPE_CHECKING and extras are not edges."""
    source = ("from typing import TYPE_CHECKING\nimport numpy\nimport training.train\n"
              "if TYPE_CHECKING:\n    from planners import PlanResult\n"
              "def f():\n    from pkm_env.envs import _core\n    import torch\n")
    edges = _edges_of("pkm_env.scores", False, source, "pkm_env/scores.py")
    assert [(e.where, e.target, e.in_function, e.type_checking) for e in edges] == [
        ("pkm_env/scores.py:3", "training.train", False, False),
        ("pkm_env/scores.py:5", "planners", False, True),
        ("pkm_env/scores.py:7", "pkm_env.envs._core", True, False),
    ]
    assert RANK["training"] > RANK["pkm_env"] and _private_part(edges[2]) == "_core"
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []
