"""The search tree of a continuous action space: child blocks that grow.

:class:`WideTree` is a :class:`~uamcts.engine.tree.Tree` whose nodes gain children a few
at a time (:meth:`WideTree.add_widened`; progressive widening,
:mod:`uamcts.engine.widening`) instead of all at once. The children of a node still
occupy one contiguous block, so that the phase strategies and the compiled kernels read
them as slices: each block reserves room (``block_cap``) and, when it is full, moves to
a block of twice the size at the end of the arrays (its children keep their subtrees;
the parent links of their own children follow them). The moved-from slots are dead:
unreachable from the root, with no parent. Each node also holds its action vector
(``action_values``), the number of candidate actions sampled at it (``n_tried``, kept
or dropped) and their mean MDE (``cand_mde_mean``); ``action`` is the child's
candidate number at its parent.

Candidates are sampled and stepped through the model ahead of need, in batches, and wait
in a pool (``put_candidates``, ``take_candidates``) until their node is due for them.
"""

from __future__ import annotations

import numpy as np

from uamcts._validation import check_int
from uamcts.engine.tree import Tree

__all__ = ["MIN_BLOCK", "WideTree"]

#: Room reserved for the first children of a node (the block doubles when full).
MIN_BLOCK = 4


class WideTree(Tree):
    """A tree whose child blocks grow one widening at a time (see the module)."""

    _INT_ROWS: tuple[str, ...] = (
        *Tree._INT_ROWS,
        "block_cap",
        "n_tried",
        "pool_start",
        "pool_left",
    )
    _FLOAT_ROWS: tuple[str, ...] = (*Tree._FLOAT_ROWS, "cand_mde_mean")

    #: The per-node statistics that define a continuous search tree.
    FIELDS: tuple[str, ...] = (
        *Tree.FIELDS,
        "action_values",
        "block_cap",
        "n_tried",
        "cand_mde_mean",
    )

    block_cap: np.ndarray
    n_tried: np.ndarray
    pool_start: np.ndarray
    pool_left: np.ndarray
    cand_mde_mean: np.ndarray
    action_values: np.ndarray

    def __init__(self, root_state: np.ndarray, action_dim: int, capacity: int = 1024) -> None:
        self.action_dim = check_int("action_dim", action_dim, low=1)
        self._live = 1
        super().__init__(root_state, capacity)
        self._pool: tuple[np.ndarray, ...] = self._pool_arrays(capacity)
        self._pool_size = 0

    def _alloc(self, capacity: int) -> None:
        super()._alloc(capacity)
        self.action_values = np.zeros((capacity, self.action_dim), dtype=np.float64)

    def _grow(self, needed: int) -> None:
        old = self.action_values
        n = self.size
        super()._grow(needed)
        self.action_values = np.zeros((self.capacity, self.action_dim), dtype=np.float64)
        self.action_values[:n] = old[:n]

    @property
    def n_nodes(self) -> int:
        """The number of nodes reachable from the root (dead and reserved slots aside)."""
        return self._live

    def _reserve(self, count: int) -> int:
        """``count`` fresh slots at the end of the arrays; return the first."""
        start = self.size
        if start + count > self.capacity:
            self._grow(start + count)
        self.size = start + count
        return start

    def _move(self, src: int, dst: int, n: int) -> None:
        """Move ``n`` sibling nodes from ``src`` to ``dst`` (fresh slots); their own
        children's parent links follow, and the old slots are left dead."""
        a, b = slice(src, src + n), slice(dst, dst + n)
        self.ints[:, b] = self.ints[:, a]
        self.floats[:, b] = self.floats[:, a]
        self.terminal[b] = self.terminal[a]
        self.states[b] = self.states[a]
        self.action_values[b] = self.action_values[a]
        for c in range(dst, dst + n):
            f = int(self.first_child[c])
            if f >= 0:
                self.parent[f : f + int(self.n_children[c])] = c
        for i, name in enumerate(self._INT_ROWS):
            self.ints[i, a] = self._INT_FILL.get(name, 0)
        self.floats[:, a] = 0.0
        self.terminal[a] = False

    def add_widened(
        self,
        node: int,
        candidate: np.ndarray,
        action_values: np.ndarray,
        next_states: np.ndarray,
        mde: np.ndarray,
        reward: np.ndarray,
        terminal: np.ndarray,
        tiebreak: np.ndarray,
    ) -> int:
        """Append new children to the block of ``node`` (moving the block if it is
        full); return the index of the first new child. ``candidate``: each child's
        candidate number at ``node``. The sibling caches of ``node`` are cleared."""
        m = int(candidate.shape[0])
        n = int(self.n_children[node])
        s = int(self.first_child[node])
        if n + m > int(self.block_cap[node]):
            cap = max(2 * int(self.block_cap[node]), n + m, MIN_BLOCK)
            start = self._reserve(cap)
            if n:
                self._move(s, start, n)
            self.first_child[node] = start
            self.block_cap[node] = cap
            s = start
        lo, hi = s + n, s + n + m
        if m == 1:  # the usual case: scalar stores are cheaper than slices
            self._store_one(
                node, lo, candidate, action_values, next_states, mde, reward, terminal, tiebreak
            )
            self.n_children[node] = n + 1
            self.cache_flags[node] &= ~(self._FACTOR_BIT | self._WEIGHT_BIT)
            self._live += 1
            return lo
        self.parent[lo:hi] = node
        self.action[lo:hi] = candidate
        self.depth[lo:hi] = int(self.depth[node]) + 1
        self.states[lo:hi] = next_states
        self.mde[lo:hi] = mde
        self.reward[lo:hi] = reward
        self.terminal[lo:hi] = terminal
        self.tiebreak[lo:hi] = tiebreak
        self.action_values[lo:hi] = action_values
        self.n_children[node] = n + m
        self.cache_flags[node] &= ~(self._FACTOR_BIT | self._WEIGHT_BIT)
        self._live += m
        return lo

    def _store_one(
        self,
        node: int,
        i: int,
        candidate: np.ndarray,
        action_values: np.ndarray,
        next_states: np.ndarray,
        mde: np.ndarray,
        reward: np.ndarray,
        terminal: np.ndarray,
        tiebreak: np.ndarray,
    ) -> None:
        """:meth:`add_widened`'s stores of one child at slot ``i``."""
        self.parent[i] = node
        self.action[i] = candidate[0]
        self.depth[i] = self.depth[node] + 1
        self.states[i] = next_states[0]
        self.mde[i] = mde[0]
        self.reward[i] = reward[0]
        self.terminal[i] = terminal[0]
        self.tiebreak[i] = tiebreak[0]
        self.action_values[i] = action_values[0]

    # ------------------------------------------------------------ candidate pool
    def _pool_arrays(self, capacity: int) -> tuple[np.ndarray, ...]:
        return (
            np.zeros((capacity, self.action_dim)),
            np.zeros((capacity, self.state_dim)),
            np.zeros(capacity),
            np.zeros(capacity),
            np.zeros(capacity, dtype=bool),
        )

    def put_candidates(
        self,
        node: int,
        actions: np.ndarray,
        next_states: np.ndarray,
        mde: np.ndarray,
        reward: np.ndarray,
        terminal: np.ndarray,
    ) -> None:
        """Queue evaluated candidate actions of ``node`` after the ones still waiting."""
        left = int(self.pool_left[node])
        m = int(actions.shape[0])
        start = self._pool_size
        end = start + left + m
        if end > self._pool[0].shape[0]:
            cap = max(end, 2 * self._pool[0].shape[0])
            grown = self._pool_arrays(cap)
            for new, old in zip(grown, self._pool, strict=True):
                new[:start] = old[:start]
            self._pool = grown
        old_start = int(self.pool_start[node])
        for arr, values in zip(
            self._pool, (actions, next_states, mde, reward, terminal), strict=True
        ):
            arr[start : start + left] = arr[old_start : old_start + left]
            arr[start + left : end] = values
        self._pool_size = end
        self.pool_start[node] = start
        self.pool_left[node] = left + m

    def take_candidates(self, node: int, m: int) -> tuple[np.ndarray, ...]:
        """The next ``m`` waiting candidates of ``node``: actions, next states, MDE,
        rewards, terminal flags (views of the pool, valid until the next
        :meth:`put_candidates`)."""
        left = int(self.pool_left[node])
        if m > left:
            raise ValueError(f"node {node} has {left} candidates waiting, {m} asked for")
        s = int(self.pool_start[node])
        self.pool_start[node] = s + m
        self.pool_left[node] = left - m
        return tuple([arr[s : s + m] for arr in self._pool])
