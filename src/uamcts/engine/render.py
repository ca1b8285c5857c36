"""Printing and export of a search tree: nested dicts (JSON), Graphviz dot, text.

Kept apart from the storage in :mod:`uamcts.engine.tree`; the planner's
``render_tree`` passes the problem's action and state labels. A tree of a continuous
action space (:class:`~uamcts.engine.wide_tree.WideTree`) shows each node's action vector
(``describe_values``, or the numbers), and its export adds them as ``action_values``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from uamcts.engine.tree import ROOT, Tree
from uamcts.engine.wide_tree import WideTree

__all__ = ["render_tree", "tree_to_dict", "tree_to_dot"]


def tree_to_dict(
    tree: Tree,
    max_depth: int | None = None,
    describe_action: Callable[[int], Any] | None = None,
    node: int = ROOT,
) -> dict[str, Any]:
    """A JSON-serializable nested structure of the tree down to ``max_depth``.

    Each node holds its ``id``, depth, action index (and ``action_label`` when
    ``describe_action`` is given), state, ``N``, ``Q`` (value sum), mean value, MDE,
    reward, terminal flag and ``children``. In a tree of a continuous action space the
    action index is the child's candidate number at its parent, ``action_values`` the
    action itself, and ``describe_action`` receives the action vector.
    """
    out: dict[str, Any] = {
        "id": int(node),
        "depth": int(tree.depth[node]),
        "action": int(tree.action[node]),
        "state": [float(v) for v in tree.states[node]],
        "N": int(tree.N[node]),
        "Q": float(tree.Q[node]),
        "mean_value": tree.mean_value(node),
        "mde": float(tree.mde[node]),
        "reward": float(tree.reward[node]),
        "terminal": bool(tree.terminal[node]),
    }
    if isinstance(tree, WideTree) and node != ROOT:
        out["action_values"] = [float(v) for v in tree.action_values[node]]
    if describe_action is not None and tree.action[node] >= 0:
        key: Any = (
            tree.action_values[node] if isinstance(tree, WideTree) else int(tree.action[node])
        )
        out["action_label"] = describe_action(key)
    if max_depth is None or tree.depth[node] < max_depth:
        out["children"] = [
            tree_to_dict(tree, max_depth, describe_action, int(c)) for c in tree.children(node)
        ]
    else:
        out["children"] = []
    return out


def _walk(tree: Tree, max_depth: int | None, min_visits: int) -> list[int]:
    """Nodes in depth-first order, children in storage order."""
    order: list[int] = []
    stack = [ROOT]
    while stack:
        v = stack.pop()
        order.append(v)
        if max_depth is not None and tree.depth[v] >= max_depth:
            continue
        kids = [int(c) for c in tree.children(v) if tree.N[c] >= min_visits]
        stack.extend(reversed(kids))
    return order


def _action_text(
    tree: Tree,
    v: int,
    describe_action: Callable[[int], str] | None,
    describe_values: Callable[[np.ndarray], str] | None = None,
) -> str:
    if isinstance(tree, WideTree):
        row = tree.action_values[v]
        if describe_values is not None:
            return describe_values(row)
        return "[" + ", ".join(f"{x:.4g}" for x in row) + "]"
    a = int(tree.action[v])
    return describe_action(a) if describe_action is not None else f"a{a}"


def tree_to_dot(
    tree: Tree,
    max_depth: int | None = 2,
    describe_action: Callable[[int], str] | None = None,
    min_visits: int = 0,
    describe_values: Callable[[np.ndarray], str] | None = None,
) -> str:
    """Graphviz ``dot`` text of the tree down to ``max_depth``."""
    lines = ["digraph mcts {", "  node [shape=box, fontname=monospace];"]
    for v in _walk(tree, max_depth, min_visits):
        label = f"#{v} N={int(tree.N[v])}\\nV={tree.mean_value(v):.3g}"
        if v != ROOT:
            act = _action_text(tree, v, describe_action, describe_values)
            label = f"{act}\\n{label} MDE={tree.mde[v]:.3g}"
            if tree.terminal[v]:
                label += f"\\nterminal r={tree.reward[v]:.3g}"
        lines.append(f'  n{v} [label="{label}"];')
        if v != ROOT:
            lines.append(f"  n{int(tree.parent[v])} -> n{v};")
    lines.append("}")
    return "\n".join(lines)


def render_tree(
    tree: Tree,
    max_depth: int | None = 2,
    describe_action: Callable[[int], str] | None = None,
    describe_state: Callable[[np.ndarray], str] | None = None,
    min_visits: int = 1,
    describe_values: Callable[[np.ndarray], str] | None = None,
) -> str:
    """Readable text of the tree down to ``max_depth``, children sorted by visits;
    children with fewer than ``min_visits`` visits are left out. ``describe_values``
    labels the action vectors of a continuous action space."""

    def label(v: int) -> str:
        st = (
            describe_state(tree.states[v])
            if describe_state is not None
            else "x=[" + ", ".join(f"{x:.4g}" for x in tree.states[v]) + "]"
        )
        text = f"N={int(tree.N[v])} V={tree.mean_value(v):.3f} {st}"
        if v == ROOT:
            return "root " + text
        act = _action_text(tree, v, describe_action, describe_values)
        text = f"{act}  {text} MDE={tree.mde[v]:.3g}"
        if tree.terminal[v]:
            text += f" terminal r={tree.reward[v]:.3g}"
        return text

    lines: list[str] = []

    def rec(v: int, prefix: str, last: bool, top: bool) -> None:
        if top:
            lines.append(label(v))
            child_prefix = ""
        else:
            lines.append(prefix + ("└── " if last else "├── ") + label(v))
            child_prefix = prefix + ("    " if last else "│   ")
        if max_depth is not None and tree.depth[v] >= max_depth:
            return
        kids = [int(c) for c in tree.children(v) if tree.N[c] >= min_visits]
        kids.sort(key=lambda c: (-tree.N[c], c))
        for i, c in enumerate(kids):
            rec(c, child_prefix, i == len(kids) - 1, False)

    rec(ROOT, "", True, True)
    return "\n".join(lines)
