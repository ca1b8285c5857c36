"""A compact search tree stored in flat arrays.

Nodes are integer indices; the children of a node occupy a contiguous block
``first_child[v] : first_child[v] + n_children[v]``, so a selection step reads its
siblings as array slices with no per-node Python objects. Node :data:`ROOT` (0) is the
root. :class:`Tree` holds the statistics that selection, backup, the decision and the
printers read; how children are added is its subclasses': :class:`TableTree` creates
a node's children together, by one expansion over an action table;
:class:`~uamcts.engine.wide_tree.WideTree` grows them a few at a time. Printing and
export live in :mod:`uamcts.engine.render`.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from uamcts.engine.scores import _softmax

__all__ = ["ROOT", "TableTree", "Tree"]

#: Index of the root node.
ROOT = 0


class Tree:
    """Arrays of node statistics, grown by doubling.

    Per node: ``parent``, ``action`` (the action of the edge into the node, ``-1`` at
    the root; see the subclasses), ``depth``, ``first_child``, ``n_children``, visit count
    ``N``, value sum ``W`` (``Q`` in eq. 3), ``mde`` (of the transition that made
    the node), ``reward`` (of that transition), ``terminal``, ``weighted_child_visits`` (the
    UA-MCTS-0 weighted child-visit sum), ``tiebreak`` (a random key drawn at
    creation, used to break exact ties) and ``states``; and two caches per child block,
    ``sel_factor`` (``1 - softmax(MDE/tau)`` over the siblings) and ``sib_weight``
    (``softmax(-MDE/tau)``), filled by :meth:`fill_factor` and :meth:`fill_weight`.

    The integer statistics are the rows of one block :attr:`ints`, the float ones the
    rows of :attr:`floats` (``tree.N`` is a view of a row), so that a compiled kernel
    receives the whole tree in a few arguments (:mod:`uamcts.engine._kernels`).
    """

    #: Rows of the integer block (:attr:`ints`), each also an attribute of that name.
    _INT_ROWS: tuple[str, ...] = (
        "parent",
        "action",
        "depth",
        "first_child",
        "n_children",
        "cache_flags",
    )
    #: Rows of the float block (:attr:`floats`), each also an attribute of that name.
    _FLOAT_ROWS: tuple[str, ...] = (
        "N",
        "Q",
        "reward",
        "weighted_child_visits",
        "tiebreak",
        "mde",
        "sel_factor",
        "sib_weight",
        "ua0_q",
    )
    _INT_FILL: ClassVar[dict[str, int]] = {"parent": -1, "action": -1, "first_child": -1}

    def __init__(self, root_state: np.ndarray, capacity: int = 1024) -> None:
        root_state = np.asarray(root_state, dtype=np.float64)
        self.state_dim = int(root_state.shape[0])
        self.size = 0
        self._factor_tau: float | None = None
        self._weight_tau: float | None = None
        self._alloc(max(int(capacity), 1))
        self._append(
            parent=np.array([-1]),
            action=np.array([-1]),
            depth=0,
            states=root_state[None, :],
            mde=np.zeros(1),
            reward=np.zeros(1),
            terminal=np.zeros(1, dtype=bool),
            tiebreak=np.zeros(1),
        )

    def _alloc(self, capacity: int) -> None:
        """Allocate the blocks. The per-node statistics live in two 2-d blocks, one row
        per statistic, so that a compiled kernel receives the whole tree in a few
        arguments; each row is also bound to its own name (``tree.N`` is a view of
        ``tree.floats[0]``)."""
        self.capacity = capacity
        ints = np.zeros((len(self._INT_ROWS), capacity), dtype=np.int64)
        for i, name in enumerate(self._INT_ROWS):
            ints[i] = self._INT_FILL.get(name, 0)
        self._bind(
            ints,
            np.zeros((len(self._FLOAT_ROWS), capacity), dtype=np.float64),
            np.zeros(capacity, dtype=bool),
            np.zeros((capacity, self.state_dim), dtype=np.float64),
        )

    def _bind(
        self, ints: np.ndarray, floats: np.ndarray, terminal: np.ndarray, states: np.ndarray
    ) -> None:
        self.ints = ints
        self.floats = floats
        for i, name in enumerate(self._INT_ROWS):
            setattr(self, name, ints[i])
        for i, name in enumerate(self._FLOAT_ROWS):
            setattr(self, name, floats[i])
        self.terminal = terminal
        self.states = states

    # Views bound by _bind (declared for type checkers).
    ints: np.ndarray
    floats: np.ndarray
    parent: np.ndarray
    action: np.ndarray
    depth: np.ndarray
    first_child: np.ndarray
    n_children: np.ndarray
    cache_flags: np.ndarray
    N: np.ndarray
    Q: np.ndarray
    reward: np.ndarray
    weighted_child_visits: np.ndarray
    tiebreak: np.ndarray
    mde: np.ndarray
    sel_factor: np.ndarray
    sib_weight: np.ndarray
    ua0_q: np.ndarray
    terminal: np.ndarray
    states: np.ndarray

    #: The per-node statistics that define a search tree (equal searches agree on all).
    FIELDS: tuple[str, ...] = (
        "parent",
        "action",
        "depth",
        "first_child",
        "n_children",
        "N",
        "Q",
        "mde",
        "reward",
        "terminal",
        "weighted_child_visits",
        "tiebreak",
        "states",
    )

    def _grow(self, needed: int) -> None:
        new_cap = self.capacity
        while new_cap < needed:
            new_cap *= 2
        n = self.size
        ints = np.zeros((len(self._INT_ROWS), new_cap), dtype=np.int64)
        for i, name in enumerate(self._INT_ROWS):
            ints[i, n:] = self._INT_FILL.get(name, 0)
        ints[:, :n] = self.ints[:, :n]
        floats = np.zeros((len(self._FLOAT_ROWS), new_cap), dtype=np.float64)
        floats[:, :n] = self.floats[:, :n]
        terminal = np.zeros(new_cap, dtype=bool)
        terminal[:n] = self.terminal[:n]
        states = np.zeros((new_cap, self.state_dim), dtype=np.float64)
        states[:n] = self.states[:n]
        self.capacity = new_cap
        self._bind(ints, floats, terminal, states)

    # ------------------------------------------------------------ sibling caches
    _FACTOR_BIT = 1
    _WEIGHT_BIT = 2

    def _reset_cache(self, bit: int) -> None:
        self.cache_flags[: self.size] &= ~bit

    def fill_factor(self, node: int, tau: float) -> None:
        """Cache ``1 - softmax(MDE / tau)`` over the children of ``node`` in
        :attr:`sel_factor` (the factor of eq. 4 and of the UA-MCTS-0 selection). The
        MDEs of a child block never change, so the factor is computed once per block."""
        if self._factor_tau != tau:
            self._reset_cache(self._FACTOR_BIT)
            self._factor_tau = tau
        if self.cache_flags[node] & self._FACTOR_BIT:
            return
        s = int(self.first_child[node])
        e = s + int(self.n_children[node])
        self.sel_factor[s:e] = 1.0 - _softmax(self.mde[s:e], tau)
        self.cache_flags[node] |= self._FACTOR_BIT

    def fill_weight(self, node: int, tau: float) -> None:
        """Cache the UA-MCTS-0 sibling weights ``softmax(-MDE / tau)`` of the children
        of ``node`` in :attr:`sib_weight`."""
        if self._weight_tau != tau:
            self._reset_cache(self._WEIGHT_BIT)
            self._weight_tau = tau
        if self.cache_flags[node] & self._WEIGHT_BIT:
            return
        s = int(self.first_child[node])
        e = s + int(self.n_children[node])
        self.sib_weight[s:e] = _softmax(-self.mde[s:e], tau)
        self.cache_flags[node] |= self._WEIGHT_BIT

    def _append(
        self,
        *,
        parent: np.ndarray,
        action: np.ndarray,
        depth: int,
        states: np.ndarray,
        mde: np.ndarray,
        reward: np.ndarray,
        terminal: np.ndarray,
        tiebreak: np.ndarray,
    ) -> int:
        m = states.shape[0]
        start = self.size
        end = start + m
        if end > self.capacity:
            self._grow(end)
        self.parent[start:end] = parent
        self.action[start:end] = action
        self.depth[start:end] = depth
        self.states[start:end] = states
        self.mde[start:end] = mde
        self.reward[start:end] = reward
        self.terminal[start:end] = terminal
        self.tiebreak[start:end] = tiebreak
        self.size = end
        return start

    def children(self, node: int) -> np.ndarray:
        """Indices of the children of ``node``."""
        s = int(self.first_child[node])
        if s < 0:
            return np.zeros(0, dtype=np.int64)
        return np.arange(s, s + int(self.n_children[node]))

    def mean_value(self, node: int) -> float:
        """``Q(v)/N(v)``, or 0 for an unvisited node."""
        n = self.N[node]
        return float(self.Q[node] / n) if n > 0 else 0.0

    @property
    def n_nodes(self) -> int:
        """The number of nodes (every slot of a tree of complete child blocks is one)."""
        return self.size

    @property
    def max_depth(self) -> int:
        """Depth of the deepest node."""
        return int(self.depth[: self.size].max())

    # ------------------------------------------------------------------ export
    def to_dict(
        self,
        max_depth: int | None = None,
        describe_action: Callable[[int], Any] | None = None,
        node: int = ROOT,
    ) -> dict[str, Any]:
        """A JSON-serializable nested copy down to ``max_depth``
        (:func:`uamcts.engine.render.tree_to_dict`)."""
        from uamcts.engine.render import tree_to_dict

        return tree_to_dict(self, max_depth, describe_action, node)

    def to_json(self, max_depth: int | None = None, **kwargs: Any) -> str:
        """:meth:`to_dict` as JSON text."""
        return json.dumps(self.to_dict(max_depth), **kwargs)

    def to_dot(
        self,
        max_depth: int | None = 2,
        describe_action: Callable[[int], str] | None = None,
        min_visits: int = 0,
        describe_values: Callable[[np.ndarray], str] | None = None,
    ) -> str:
        """Graphviz ``dot`` text (:func:`uamcts.engine.render.tree_to_dot`)."""
        from uamcts.engine.render import tree_to_dot

        return tree_to_dot(self, max_depth, describe_action, min_visits, describe_values)

    def render(
        self,
        max_depth: int | None = 2,
        describe_action: Callable[[int], str] | None = None,
        describe_state: Callable[[np.ndarray], str] | None = None,
        min_visits: int = 1,
        describe_values: Callable[[np.ndarray], str] | None = None,
    ) -> str:
        """Readable text (:func:`uamcts.engine.render.render_tree`); ``describe_values``
        labels the action vectors of a continuous action space."""
        from uamcts.engine.render import render_tree

        return render_tree(
            self, max_depth, describe_action, describe_state, min_visits, describe_values
        )


class TableTree(Tree):
    """The tree of a search over an action table: ``action`` is the index of a child's
    action in the table, and an expansion creates the children of a node together."""

    def add_children(
        self,
        node: int,
        actions: np.ndarray,
        next_states: np.ndarray,
        mde: np.ndarray,
        reward: np.ndarray,
        terminal: np.ndarray,
        tiebreak: np.ndarray,
    ) -> int:
        """Append the children of ``node`` as one contiguous block; return the first index."""
        start = self._append(
            parent=np.full(actions.shape[0], node),
            action=actions,
            depth=int(self.depth[node]) + 1,
            states=next_states,
            mde=mde,
            reward=reward,
            terminal=terminal,
            tiebreak=tiebreak,
        )
        self.first_child[node] = start
        self.n_children[node] = actions.shape[0]
        return start
