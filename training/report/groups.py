"""Which group a method belongs to, from its policy folder's ``meta.json`` (never from its name).

Every table of results (the report, the README block, ``training/zoo/README.md``, ``docs/results.md``)
shows the methods in separately labelled groups, so that a filter's work is never credited to a network:

=================  ==============================================================================
group key          what it holds
=================  ==============================================================================
``planner``        the planners of :data:`planners.PLANNERS`
``learned``        a network alone: what runs at run time is learned (no model-based filter)
``filter``         a model-based filter alone: a filter around a policy with nothing learned
                   (e.g. the lookahead shield around ``HoldPolicy``, ``shield:hold``)
``learned+filter`` a network behind a model-based filter (the lookahead shield, a verified fallback)
``reference``      the constant-zeta reference
=================  ==============================================================================

The rule (:func:`policy_group`), on the folder's ``meta.json`` only, so a new zoo folder needs no code:

1. ``meta["group"]``, if it is one of :data:`POLICY_GROUPS`, wins (an explicit label);
2. a folder whose meta names a ``base_policy`` (a shield folder, a ``"kind": "verified_fallback"``
   folder, any wrapper written the same way) or holds ``shield`` settings is *filtered*: ``filter`` when
   the base is a built-in model-free policy (``"builtin:..."``, e.g. ``"builtin:hold"``) or none,
   ``learned+filter`` otherwise (a policy folder: something trained);
3. anything else is ``learned``.

The filter's name (:func:`filter_name`) is ``meta["kind"]`` when given, else ``shield`` for a meta with
``shield`` settings. The override rate of a filtered row is the share of control steps where the
filter's command differed from its base policy's (see :func:`training.evaluate.filter_counts`).
"""

from __future__ import annotations

__all__ = ["GROUPS", "POLICY_GROUPS", "GROUP_TITLES", "FILTERED_GROUPS", "BUILTIN_PREFIX", "policy_group",
           "filter_name", "base_name", "policy_label", "group_order", "method_group"]

#: every group, in the order the tables show them
GROUPS = ("planner", "learned", "filter", "learned+filter", "reference")
#: the groups a policy folder can be in
POLICY_GROUPS = ("learned", "filter", "learned+filter")
#: the groups whose rows carry an override rate
FILTERED_GROUPS = ("filter", "learned+filter")
#: the title of each group in the tables
GROUP_TITLES = {"planner": "Planners", "learned": "Learned (a network alone)",
                "filter": "Model-based filter alone (nothing learned)",
                "learned+filter": "Learned + filter (a network behind a model-based filter)",
                "reference": "Reference"}
#: a ``base_policy`` starting with this names a built-in model-free policy, not a folder
BUILTIN_PREFIX = "builtin:"


def _is_filtered(meta: dict) -> bool:
    return meta.get("base_policy") is not None or "shield" in meta


def policy_group(meta: dict | None) -> str:
    """The group (one of :data:`POLICY_GROUPS`) of a policy from its ``meta.json`` dict (see the module doc).

    Raises ValueError if ``meta["group"]`` is given and is not one of :data:`POLICY_GROUPS`.
    """
    meta = meta or {}
    explicit = meta.get("group")
    if explicit is not None:
        if explicit not in POLICY_GROUPS:
            raise ValueError(f"meta.json 'group': {explicit!r} is not a policy group; valid: "
                             f"{', '.join(POLICY_GROUPS)}")
        return explicit
    if not _is_filtered(meta):
        return "learned"
    base = meta.get("base_policy")
    if base is None or str(base).startswith(BUILTIN_PREFIX):
        return "filter"
    return "learned+filter"


def filter_name(meta: dict | None) -> str:
    """The filter of a filtered policy: ``meta["kind"]``, else ``shield``; ``""`` for an unfiltered one."""
    meta = meta or {}
    if not _is_filtered(meta) and meta.get("group") not in FILTERED_GROUPS:
        return ""
    kind = meta.get("kind")
    if kind:
        return str(kind).replace("_", " ")
    return "shield" if "shield" in meta else "filter"


def base_name(meta: dict | None) -> str:
    """The wrapped policy's name: the last part of ``base_policy`` (``hold`` for ``builtin:hold``)."""
    base = (meta or {}).get("base_policy")
    if base is None:
        return ""
    base = str(base)
    if base.startswith(BUILTIN_PREFIX):
        return base[len(BUILTIN_PREFIX):]
    return base.rstrip("/").replace("\\", "/").split("/")[-1]


def policy_label(name: str, meta: dict | None) -> str:
    """The display name of a policy folder ``name``: ``name (algo)`` or ``name (filter around base)``."""
    meta = meta or {}
    group = policy_group(meta)
    if group in FILTERED_GROUPS:
        base = base_name(meta) or "?"
        return f"{name} ({filter_name(meta)} around {base})"
    algo = meta.get("algo")
    return f"{name} ({algo})" if algo else name


def group_order(group: str) -> int:
    """Position of ``group`` in :data:`GROUPS` (unknown groups last)."""
    return GROUPS.index(group) if group in GROUPS else len(GROUPS)


def method_group(method) -> str:
    """The group of a report method: its ``group`` attribute, else from its ``kind`` (a stand-in method).

    A method object without a group whose kind is not ``planner`` or ``reference`` counts as ``learned``.
    """
    g = getattr(method, "group", "")
    if g in GROUPS:
        return g
    kind = getattr(method, "kind", "")
    return kind if kind in ("planner", "reference") else "learned"
