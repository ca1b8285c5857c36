"""How a search grows its tree: the one place where an action table and a continuous
action space differ.

The planner's loop (:meth:`~uamcts.engine.planner.Planner.plan`) descends from the root
and asks an :class:`Expander` at each node whether the node is due to grow
(:meth:`Expander.due`) and, if so, to grow it (:meth:`Expander.grow`). An expander
holds the search's tree and context:

- :class:`TableExpander` (a problem with an action table): a leaf visited before is
  expanded with every action at once by the planner's expansion strategy, and the
  search moves to the child the expansion names (Alg. 1).
- :class:`WideningExpander` (a problem with an ``action_space``): a node takes new
  candidate actions by the planner's widening strategy whenever its visit count says so
  (:mod:`uamcts.engine.widening`), and the selection goes on from it.
"""

from __future__ import annotations

import numpy as np

from uamcts.engine.config import PlannerConfig
from uamcts.engine.context import BoxContext, SearchContext, TableContext
from uamcts.engine.problem import Problem
from uamcts.engine.registry import Phases
from uamcts.engine.strategies import FullExpansion
from uamcts.engine.tree import ROOT, TableTree, Tree
from uamcts.engine.wide_tree import WideTree
from uamcts.engine.widening import LOOKAHEAD, PlainWidening, Widening, widen_table

__all__ = ["Expander", "TableExpander", "WideningExpander", "expander_for"]


class Expander:
    """Grows the tree of a search (see the module). A planner makes one with its phase
    strategies; :meth:`start` begins a search, whose tree and context are then
    ``tree`` and ``ctx``."""

    tree: Tree
    ctx: SearchContext
    #: The widening table of a search on an action table: none.
    _NO_WIDENING = np.zeros(0, dtype=np.int64)

    def __init__(self, problem: Problem, phases: Phases, config: PlannerConfig) -> None:
        self.problem, self.phases, self.max_depth = problem, phases, config.max_depth

    def start(self, state: np.ndarray) -> None:
        """Begin a search from ``state``: a new tree and a new context."""
        raise NotImplementedError

    def table(self, iterations: int) -> np.ndarray:
        """``table[N]``: the candidate actions a node visited ``N`` times may have
        sampled, for the nodes of a search of ``iterations`` iterations; empty when
        only leaves grow. The compiled descent reads it (:mod:`uamcts.engine._kernels`)."""
        return self._NO_WIDENING

    def due(self, node: int) -> bool:
        """Whether ``node`` (neither terminal nor at the depth limit) grows now."""
        raise NotImplementedError

    def grow(self, node: int, rng: np.random.Generator) -> int:
        """Grow ``node``; return the node to go on from (``node`` itself: select among
        its children), or ``-1`` for a dead end (``node`` is then terminal)."""
        raise NotImplementedError

    def expand_root(self, rng: np.random.Generator, *, own: bool) -> None:
        """Give the root its first children by the planner's own strategy (``own``) or
        by the plain one, every legal action or the candidates of one visit."""
        raise NotImplementedError

    def action_rows(self, nodes: np.ndarray) -> np.ndarray:
        """The action vectors of the edges into ``nodes``."""
        raise NotImplementedError


class TableExpander(Expander):
    """Expansion over the problem's action table: a leaf visited before gets every legal
    action as a child from the planner's expansion strategy."""

    def start(self, state: np.ndarray) -> None:
        self.ctx: TableContext = TableContext(self.problem, self.phases.model_step, self.max_depth)
        if self.ctx.legal_actions(state).size == 0:
            raise ValueError("state has no legal action: there is nothing to plan")
        self.tree: TableTree = TableTree(state)

    def due(self, node: int) -> bool:
        return bool(self.tree.n_children[node] == 0 and self.tree.N[node] > 0)

    def grow(self, node: int, rng: np.random.Generator) -> int:
        child = self.phases.expansion.expand(self.tree, node, self.ctx, rng)
        if child < 0:
            self.tree.terminal[node] = True  # no legal action: a dead end
        return child

    def expand_root(self, rng: np.random.Generator, *, own: bool) -> None:
        (self.phases.expansion if own else FullExpansion()).expand(self.tree, ROOT, self.ctx, rng)

    def action_rows(self, nodes: np.ndarray) -> np.ndarray:
        return self.ctx.actions[self.tree.action[nodes]]


class WideningExpander(Expander):
    """Progressive widening on a continuous action space: a node visited ``N`` times
    before takes new candidates until it has taken ``table[N]``."""

    def __init__(self, problem: Problem, phases: Phases, config: PlannerConfig) -> None:
        if phases.widening is None:
            raise ValueError(
                f"planner {config.name!r} has no widening strategy (Phases.widening), so it "
                "plans on a finite action table only; this problem has a continuous "
                "action_space"
            )
        super().__init__(problem, phases, config)
        self.widening: Widening = phases.widening
        self.k, self.alpha = config.k_action, config.alpha_action
        self._table = widen_table(self.k, self.alpha, 4096)

    def start(self, state: np.ndarray) -> None:
        self.ctx: BoxContext = BoxContext(self.problem, self.phases.model_step, self.max_depth)
        self.tree: WideTree = WideTree(state, self.ctx.action_dim)

    def table(self, iterations: int) -> np.ndarray:
        # The lookahead of the most visited node, the root, included.
        needed = LOOKAHEAD * (iterations + 2) + 1
        if self._table.size < needed:
            self._table = widen_table(self.k, self.alpha, needed)
        return self._table

    def due(self, node: int) -> bool:
        return bool(self._table[int(self.tree.N[node])] > self.tree.n_tried[node])

    def grow(self, node: int, rng: np.random.Generator) -> int:
        n = int(self.tree.N[node])
        tried = int(self.tree.n_tried[node])
        due, ahead = int(self._table[n]) - tried, int(self._table[LOOKAHEAD * (n + 1)]) - tried
        self.widening.widen(self.tree, node, due, ahead, self.ctx, rng)
        return node

    def expand_root(self, rng: np.random.Generator, *, own: bool) -> None:
        table = widen_table(self.k, self.alpha, 1 + LOOKAHEAD)
        wide = self.widening if own else PlainWidening()
        wide.widen(self.tree, ROOT, int(table[1]), int(table[LOOKAHEAD]), self.ctx, rng)

    def action_rows(self, nodes: np.ndarray) -> np.ndarray:
        return self.tree.action_values[nodes]


def expander_for(problem: Problem) -> type[TableExpander] | type[WideningExpander]:
    """The expander of ``problem``'s action space."""
    return TableExpander if problem.action_space is None else WideningExpander
