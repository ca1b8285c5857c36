"""Progressive widening: the four planners on a continuous action space.

On a problem with an :attr:`~uamcts.engine.problem.Problem.action_space` (a box), a node
cannot be expanded with every action. Instead, each time a non-terminal node above the
depth limit is visited, having been visited ``N`` times before, it takes new candidate
actions until it has taken ``ceil(k_action * N ** alpha_action)`` (Couëtoux et al.,
2011; :func:`widen_table`). So the first visit of a node only simulates from it, as in
Alg. 1, and a node gains a few candidates on its later visits.

The candidates are sampled and stepped through the model in batches, ahead of need: when
a node has no candidate waiting, it samples all those it will take until its visit count
has grown :data:`LOOKAHEAD`-fold, in one model call, and takes them one visit at a time.
That changes no distribution (a sampler sees only the node's state and the generator, and
the model step is deterministic); it turns about ``k N^alpha`` model calls of a node into
about ``log N``. What becomes of a candidate when its node takes it is the planner's
**widening strategy**, the counterpart of its expansion (``docs/planners.md``,
"Continuous actions"):

- :class:`PlainWidening` (MCTS, MCTS-inflated): every candidate becomes a child.
- :class:`SigmoidWidening` (UA-MCTS-1, Alg. 3): a candidate is kept with probability
  ``1 / (1 + exp(h (MDE - theta)))``, ``theta`` the mean MDE of every candidate sampled
  at the node so far, this visit's included (for a node's first candidates: their own
  mean); a node left without children keeps its least uncertain candidate.
- :class:`UA0Widening` (UA-MCTS-0): with probability ``1 - tau`` one member of the pool
  of the node's children and the new candidates is drawn with probability proportional
  to its MDE; if it is a new candidate, it is dropped (a child stays).

A dropped candidate counts toward the node's widening. After the widening the planner's
own selection picks the child to descend into (every selection rule tries unvisited
children first), and the search goes on (the loop is the planner's, the widening its
expander's: :class:`~uamcts.engine.expanders.WideningExpander`). The next states are
the model's, one per action: the model step is deterministic, so there is no state
widening (``k_state``, ``alpha_state`` of double progressive widening have nothing to
widen).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from uamcts.engine import scores
from uamcts.engine.wide_tree import WideTree

if TYPE_CHECKING:
    from uamcts.engine.context import BoxContext

__all__ = [
    "LOOKAHEAD",
    "PlainWidening",
    "SigmoidWidening",
    "UA0Widening",
    "Widening",
    "widen_table",
]

_TABLES: dict[tuple[float, float], np.ndarray] = {}

#: A node that runs out of waiting candidates samples those it will take until it has
#: been visited this many times as often as now.
LOOKAHEAD = 4


def widen_table(k: float, alpha: float, needed: int) -> np.ndarray:
    """``table[N] = ceil(k N ** alpha)`` (int64, ``table[0] = 0``), at least ``needed``
    entries: the candidates a node visited ``N`` times before may have sampled. One table
    serves the numpy search and the compiled kernel, so both widen at the same visits."""
    key = (float(k), float(alpha))
    tab = _TABLES.get(key)
    if tab is None or tab.size < needed:
        size = max(int(needed), 2 * (0 if tab is None else tab.size), 4096)
        n = np.arange(size, dtype=np.float64)
        tab = np.ceil(key[0] * n ** key[1]).astype(np.int64)
        if len(_TABLES) >= 8:
            _TABLES.clear()
        _TABLES[key] = tab
    return tab


_Candidates = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _candidates(
    tree: WideTree, node: int, m: int, ahead: int, ctx: BoxContext, rng: np.random.Generator
) -> _Candidates:
    """The next ``m`` candidates of ``node``: ``(actions, next states, MDE, rewards,
    terminal flags)``. If fewer are waiting, ``ahead - waiting`` (at least the missing
    ones) are sampled and stepped through the model first, in one call."""
    left = int(tree.pool_left[node])
    if left < m:
        n_new = max(m, ahead) - left
        states = np.repeat(tree.states[node][None, :], n_new, axis=0)
        acts = ctx.sample(states, rng)
        nxt, mde, r, t = ctx.transition(states, acts, int(tree.depth[node]))
        tree.put_candidates(node, acts, nxt, mde, r, t)
    acts, nxt, mde, r, t = tree.take_candidates(node, m)
    return acts, nxt, mde, r, t


def _running_mean(tree: WideTree, node: int, mde: np.ndarray) -> float:
    """The mean MDE of every candidate of ``node`` with ``mde`` added (a weighted sum of
    means; where the sum of ``mde`` overflows, the mean of ``mde`` is taken first)."""
    n0 = int(tree.n_tried[node])
    total = n0 + mde.size
    added = float(mde.sum())
    if not math.isfinite(added):
        added = float((mde / total).sum()) * total
    return float(tree.cand_mde_mean[node]) * (n0 / total) + added / total


class Widening:
    """Takes ``m`` new candidate actions of a node (see the module; ``ahead``: how many to
    sample if the node has fewer waiting) and turns the ones :meth:`keep` keeps into
    children. A strategy overrides :meth:`keep` (and :meth:`widen` to do more)."""

    def widen(
        self,
        tree: WideTree,
        node: int,
        m: int,
        ahead: int,
        ctx: BoxContext,
        rng: np.random.Generator,
    ) -> None:
        cand = _candidates(tree, node, m, ahead, ctx, rng)
        self._add(tree, node, cand, self.keep(tree, node, cand, rng), rng)

    def keep(
        self, tree: WideTree, node: int, cand: _Candidates, rng: np.random.Generator
    ) -> np.ndarray | None:
        """Which of the new candidates ``cand`` become children; ``None``: all of them."""
        return None

    @staticmethod
    def _add(
        tree: WideTree,
        node: int,
        cand: _Candidates,
        keep: np.ndarray | None,
        rng: np.random.Generator,
    ) -> None:
        acts, nxt, mde, r, t = cand
        m = acts.shape[0]
        first = int(tree.n_tried[node])
        number = np.arange(first, first + m)
        tree.cand_mde_mean[node] = _running_mean(tree, node, mde)
        tree.n_tried[node] = first + m
        if keep is not None:
            acts, nxt, mde, r, t = acts[keep], nxt[keep], mde[keep], r[keep], t[keep]
            number = number[keep]
        if number.size:
            tree.add_widened(node, number, acts, nxt, mde, r, t, rng.random(number.size))


class PlainWidening(Widening):
    """Every candidate becomes a child (MCTS, MCTS-inflated)."""


@dataclass(frozen=True)
class SigmoidWidening(Widening):
    """Alg. 3 for each new candidate against every candidate of the node so far: kept with
    probability ``0.5 (1 - tanh(h (MDE - theta) / 2))``, ``theta`` their mean MDE (the
    grid's rule when a node samples all its candidates at once); a node without children
    keeps its least uncertain new candidate."""

    h: float

    def keep(
        self, tree: WideTree, node: int, cand: _Candidates, rng: np.random.Generator
    ) -> np.ndarray | None:
        mde = cand[2]
        theta = _running_mean(tree, node, mde)
        keep = rng.random(mde.size) < scores._sigmoid_keep(mde, theta, self.h)
        if not keep.any() and tree.n_children[node] == 0:
            keep[int(mde.argmin())] = True
        return keep


@dataclass(frozen=True)
class UA0Widening(Widening):
    """UA-MCTS-0's exclusion over the growing child set: with probability ``1 - tau``
    (when the pool of children and new candidates has two members or more and MDEs that
    sum to more than 0) one member is drawn with probability ``MDE_i / sum MDE``; a drawn
    new candidate is dropped, a drawn child stays. The weighted child-visit sum of the
    node is then recomputed with the new sibling weights."""

    tau: float

    def keep(
        self, tree: WideTree, node: int, cand: _Candidates, rng: np.random.Generator
    ) -> np.ndarray | None:
        kids = tree.children(node)
        pool = np.concatenate([tree.mde[kids], cand[2]])
        total = float(pool.sum())
        if pool.size >= 2 and total > 0.0 and rng.random() < 1.0 - self.tau:
            drop = int(rng.choice(pool.size, p=pool / total)) - kids.size
            if drop >= 0:
                keep = np.ones(cand[2].size, dtype=bool)
                keep[drop] = False
                return keep
        return None

    def widen(
        self,
        tree: WideTree,
        node: int,
        m: int,
        ahead: int,
        ctx: BoxContext,
        rng: np.random.Generator,
    ) -> None:
        super().widen(tree, node, m, ahead, ctx, rng)
        tree.fill_weight(node, self.tau)
        kids = tree.children(node)
        tree.weighted_child_visits[node] = float(np.sum(tree.sib_weight[kids] * tree.N[kids]))
