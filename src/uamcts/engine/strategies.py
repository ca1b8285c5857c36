"""Phase strategies: the parts in which the four planners differ.

A planner is the loop of Alg. 1 plus one strategy per phase:

- ``mcts``: :class:`ModelStep`, :class:`UCTSelection` (eq. 3),
  :class:`FullExpansion`, :class:`UniformRollout`, :class:`SumBackup`.
- ``mcts-inflated``: as ``mcts`` with :class:`InflatedModelStep`.
- ``ua-mcts-1``: as ``mcts`` with :class:`UncertaintyAwareSelection` (eq. 4,
  Alg. 2) and :class:`SigmoidExpansion` (Alg. 3).
- ``ua-mcts-0``: :class:`UA0Selection`, :class:`UA0Expansion`,
  :class:`UA0Rollout`, :class:`UA0Backup` (the baseline's algorithm as
  ``docs/planners.md`` restates it), with the root expanded before the first iteration.

The registry (:mod:`uamcts.engine.planners`) assembles them into planners. A selection or
backup strategy that a compiled kernel reproduces says so by its ``kernel()``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import TYPE_CHECKING, Any

import numpy as np

from uamcts.engine import _kernels, scores
from uamcts.engine._kernels import Kernel, reproduces
from uamcts.engine.tree import TableTree, Tree

if TYPE_CHECKING:
    from uamcts.engine.context import SearchContext, TableContext

__all__ = [
    "Backup",
    "DirectedInflatedModelStep",
    "Expansion",
    "FullExpansion",
    "InflatedModelStep",
    "ModelStep",
    "Selection",
    "SigmoidExpansion",
    "Simulation",
    "SumBackup",
    "UA0Backup",
    "UA0Expansion",
    "UA0Rollout",
    "UA0Selection",
    "UCTSelection",
    "UncertaintyAwareSelection",
    "UniformRollout",
]


# ---------------------------------------------------------------- model step
class ModelStep:
    """The plain model step: ``x_{k+1} = f_hat(x_k, u_k)`` and its MDE."""

    def next_states(self, predicted: np.ndarray, mde: np.ndarray) -> np.ndarray:
        """States the search propagates, given the model's prediction and MDE."""
        return predicted

    def for_problem(self, problem: Any) -> ModelStep:
        """The step to use on ``problem`` (this one, unless a subclass adapts to it)."""
        return self


@dataclass(frozen=True)
class InflatedModelStep(ModelStep):
    """MCTS-inflated's conservative step: ``f_hat(x, u) + w * MDE(x, u)`` (Sec. VI-A),
    added to every state component; on a problem with an ``inflation_direction`` (a
    vector of length ``state_dim``), ``f_hat + w * MDE * direction`` component by
    component (:class:`DirectedInflatedModelStep`)."""

    w: float

    def next_states(self, predicted: np.ndarray, mde: np.ndarray) -> np.ndarray:
        return predicted + self.w * mde[:, None]

    def for_problem(self, problem: Any) -> ModelStep:
        direction = getattr(problem, "inflation_direction", None)
        if direction is None:
            return self
        d = np.asarray(direction, dtype=np.float64)
        if d.shape != (problem.state_dim,) or not np.isfinite(d).all():
            raise ValueError(
                f"inflation_direction must be {problem.state_dim} finite numbers, got {direction!r}"
            )
        return DirectedInflatedModelStep(self.w, d)


@dataclass(frozen=True)
class DirectedInflatedModelStep(ModelStep):
    """``f_hat(x, u) + w * MDE(x, u) * direction``: the inflated step with a sign and a
    scale per state component (the mixing task's, ``docs/mixing.md``)."""

    w: float
    direction: np.ndarray

    def next_states(self, predicted: np.ndarray, mde: np.ndarray) -> np.ndarray:
        return predicted + (self.w * mde)[:, None] * self.direction[None, :]


def _argmax_tiebreak(score: np.ndarray, key: np.ndarray) -> int:
    """Index of the largest ``score``; exact ties go to the largest ``key``."""
    best = score.max()
    ties = score == best
    if ties.sum() == 1:
        return int(ties.argmax())
    return int(np.where(ties, key, -np.inf).argmax())


# ---------------------------------------------------------------- selection
class Selection:
    """Chooses the child of an expanded node to descend into."""

    def select_child(self, tree: Tree, node: int) -> int:
        raise NotImplementedError

    def kernel(self) -> Kernel | None:
        """The compiled kernel that picks as :meth:`select_child` does, or ``None``."""
        return None


@dataclass(frozen=True)
class UCTSelection(Selection):
    """UCT, eq. (3). Exact ties (such as several unvisited children) go to the child
    with the largest random key drawn at its creation."""

    c_uct: float

    def kernel(self) -> Kernel | None:
        return reproduces(self, UCTSelection, "select_child", _kernels.SELECT_UCT, self.c_uct)

    def select_child(self, tree: Tree, node: int) -> int:
        s = int(tree.first_child[node])
        e = s + int(tree.n_children[node])
        n = tree.N[s:e]
        unvisited = n == 0
        k = int(np.count_nonzero(unvisited))
        if k:
            # Every unvisited child scores +inf (scores.uct_scores): the tie among them
            # goes to the largest key.
            if k == 1:
                return s + int(unvisited.argmax())
            return s + int(np.where(unvisited, tree.tiebreak[s:e], -np.inf).argmax())
        # All visited: the finite branch of scores.uct_scores, the same operations.
        sc = tree.Q[s:e] / n + self.c_uct * np.sqrt(_log_visits(tree.N[node]) / n)
        return s + _argmax_tiebreak(sc, tree.tiebreak[s:e])


def _log_visits(n_parent: float) -> float:
    """``ln N(v)`` as :func:`scores.uct_scores` takes it (0 for an unvisited parent)."""
    return float(np.log(n_parent)) if n_parent > 0 else 0.0


@dataclass(frozen=True)
class UncertaintyAwareSelection(Selection):
    """UA-MCTS-1 selection, eq. (4) and Alg. 2: ``UCT_i (1 - softmax(MDE/tau)_i)``.

    Unvisited children come first, the least uncertain of them first; remaining
    exact ties go to the largest random key. The factor ``1 - softmax(MDE/tau)``
    depends only on the children's MDEs, so it is computed once per child block
    (:meth:`Tree.fill_factor`)."""

    c_uct: float
    tau: float

    def kernel(self) -> Kernel | None:
        kind, c, prepare = _kernels.SELECT_UA1, self.c_uct, partial(Tree.fill_factor, tau=self.tau)
        return reproduces(self, UncertaintyAwareSelection, "select_child", kind, c, prepare)

    def select_child(self, tree: Tree, node: int) -> int:
        s = int(tree.first_child[node])
        e = s + int(tree.n_children[node])
        tree.fill_factor(node, self.tau)
        factor = tree.sel_factor[s:e]
        n = tree.N[s:e]
        unvisited = n == 0
        if unvisited.any():
            # An unvisited child with factor 0 scores 0 (see ua_uct_scores); it only
            # comes first when no other child is unvisited with factor > 0.
            key = np.where(unvisited & (factor > 0.0), factor, -np.inf)
            if np.isfinite(key).any():
                return s + _argmax_tiebreak(key, tree.tiebreak[s:e])
            uct = scores._uct(tree.Q[s:e], n, float(tree.N[node]), self.c_uct)
            sc = np.where(factor > 0.0, uct, 0.0)
            finite = np.isfinite(sc)
            sc[finite] = sc[finite] * factor[finite]
        else:
            # All visited: every UCT term is finite (scores.ua_uct_scores, same operations).
            uct = tree.Q[s:e] / n + self.c_uct * np.sqrt(_log_visits(tree.N[node]) / n)
            sc = np.where(factor > 0.0, uct, 0.0)
            sc *= factor
        return s + _argmax_tiebreak(sc, tree.tiebreak[s:e])


@dataclass(frozen=True)
class UA0Selection(Selection):
    """UA-MCTS-0 selection (``docs/planners.md``): the first unvisited child at once;
    otherwise min-max normalised ``Vbar_i + r_i`` plus the UCT bonus, times
    ``1 - softmax(u/tau)_i`` (computed once per child block, :meth:`Tree.fill_factor`)."""

    c_uct: float
    tau: float

    def kernel(self) -> Kernel | None:
        kind, c, prepare = _kernels.SELECT_UA0, self.c_uct, partial(Tree.fill_factor, tau=self.tau)
        return reproduces(self, UA0Selection, "select_child", kind, c, prepare)

    def select_child(self, tree: Tree, node: int) -> int:
        s = int(tree.first_child[node])
        e = s + int(tree.n_children[node])
        n = tree.N[s:e]
        unvisited = n == 0
        if unvisited.any():
            return s + int(unvisited.argmax())
        tree.fill_factor(node, self.tau)
        vbar = scores._ua0_weighted_value(
            tree.Q[s:e], n, tree.weighted_child_visits[s:e], tree.terminal[s:e]
        )
        q = vbar + tree.reward[s:e]
        # scores.ua0_selection_scores with every child visited, the same operations.
        lo, hi = q.min(), q.max()
        q_norm = np.full(q.shape, 0.5) if hi == lo else (q - lo) / (hi - lo)
        sc = (q_norm + self.c_uct * np.sqrt(_log_visits(tree.N[node]) / n)) * tree.sel_factor[s:e]
        return s + _argmax_tiebreak(sc, tree.tiebreak[s:e])


# ---------------------------------------------------------------- expansion
def _candidates(
    tree: TableTree, node: int, ctx: TableContext
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """All children of ``node`` from one batched model call: action indices, next
    states, MDE, rewards and terminal flags; ``None`` when no action is legal."""
    state = tree.states[node]
    legal = ctx.legal_actions(state)
    if legal.size == 0:
        return None
    states = np.broadcast_to(state, (legal.size, ctx.state_dim))
    nxt, mde, r, t = ctx.transition(states, legal, int(tree.depth[node]))
    return legal, nxt, mde, r, t


class Expansion:
    """Creates the children of a leaf and names the child to simulate from."""

    def expand(
        self, tree: TableTree, node: int, ctx: TableContext, rng: np.random.Generator
    ) -> int:
        """Expand ``node``; return the child to simulate from, or ``-1`` for a dead end."""
        raise NotImplementedError

    @staticmethod
    def _add(
        tree: TableTree,
        node: int,
        cand: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
        keep: np.ndarray | None,
        rng: np.random.Generator,
    ) -> int:
        a, nxt, mde, r, t = cand
        if keep is not None:
            a, nxt, mde, r, t = a[keep], nxt[keep], mde[keep], r[keep], t[keep]
        return tree.add_children(node, a, nxt, mde, r, t, rng.random(a.size))


class FullExpansion(Expansion):
    """Standard expansion: every legal action becomes a child; simulate from a random one
    (Alg. 1)."""

    def expand(
        self, tree: TableTree, node: int, ctx: TableContext, rng: np.random.Generator
    ) -> int:
        cand = _candidates(tree, node, ctx)
        if cand is None:
            return -1
        start = self._add(tree, node, cand, None, rng)
        return start + int(rng.integers(tree.n_children[node]))


@dataclass(frozen=True)
class SigmoidExpansion(Expansion):
    """UA-MCTS-1 expansion, Alg. 3 with the intended sign: child ``i`` is kept with
    probability :func:`~uamcts.engine.scores.keep_probability` (``h`` the steepness).
    If every child is dropped, the one with the lowest MDE is kept, so that a node
    never ends up without children. Simulate from a random kept child."""

    h: float

    def expand(
        self, tree: TableTree, node: int, ctx: TableContext, rng: np.random.Generator
    ) -> int:
        cand = _candidates(tree, node, ctx)
        if cand is None:
            return -1
        mde = cand[2]
        keep = rng.random(mde.size) < scores._keep_probability(mde, self.h)
        if not keep.any():
            keep[int(mde.argmin())] = True
        start = self._add(tree, node, cand, keep, rng)
        return start + int(rng.integers(tree.n_children[node]))


@dataclass(frozen=True)
class UA0Expansion(Expansion):
    """UA-MCTS-0 expansion: with probability ``1 - tau`` (and only when the MDEs sum to
    more than 0 and there are at least two candidates) drop exactly one candidate,
    drawn with probability ``u_i / sum u``; simulate from the first child."""

    tau: float

    def expand(
        self, tree: TableTree, node: int, ctx: TableContext, rng: np.random.Generator
    ) -> int:
        cand = _candidates(tree, node, ctx)
        if cand is None:
            return -1
        u = cand[2]
        total = float(u.sum())
        keep = None
        if u.size >= 2 and total > 0.0 and rng.random() < 1.0 - self.tau:
            drop = int(rng.choice(u.size, p=u / total))
            keep = np.ones(u.size, dtype=bool)
            keep[drop] = False
        return self._add(tree, node, cand, keep, rng)


# ---------------------------------------------------------------- simulation
def _rollouts(
    ctx: SearchContext,
    state: np.ndarray,
    depth: int,
    n: int,
    gamma: float,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """``n`` independent uniformly random rollouts from ``state`` at tree depth ``depth``,
    stepped together (one batched model call per step) until each hits a terminal
    transition, a state with no legal action, or the depth limit. Returns each rollout's
    return ``G_j = sum_t r_t`` and uncertainty ``U_j = sum_t gamma^t u_t``: as in the
    UA-MCTS-0 baseline, only the uncertainty is discounted."""
    if n == 1:
        return _rollout_one(ctx, state, depth, gamma, rng)
    G = np.zeros(n)
    U = np.zeros(n)
    cur = np.repeat(state[None, :], n, axis=0)  # the states of the active rollouts
    everyone = np.arange(n)
    active = everyone  # their indices
    k = depth
    disc = 1.0
    while k < ctx.max_depth:
        a, dead = ctx.draw(cur, rng)
        if dead:
            ok = a >= 0
            active = active[ok]
            if not active.size:
                break
            cur, a = cur[ok], a[ok]
        nxt, mde, r, t = ctx.transition(cur, a, k)
        if disc != 1.0:  # 1.0 * x == x: skip the product while undiscounted
            mde = disc * mde
        if active is everyone:
            G += r
            U += mde
        else:
            G[active] += r
            U[active] += mde
        if np.count_nonzero(t):
            going = ~t
            active = active[going]
            if not active.size:
                break
            cur = nxt[going]
        else:
            cur = nxt
        k += 1
        disc *= gamma
    return G, U


def _rollout_one(
    ctx: SearchContext, state: np.ndarray, depth: int, gamma: float, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_rollouts` with ``n = 1``: the same draws, model calls and sums, without
    the bookkeeping of a batch."""
    cur = state[None, :].copy()  # not a view of the tree: the problem sees its own array
    g = 0.0
    u = 0.0
    k = depth
    disc = 1.0
    while k < ctx.max_depth:
        a, dead = ctx.draw(cur, rng)
        if dead:
            break
        nxt, mde, r, t = ctx.transition(cur, a, k)
        g += float(r[0])
        u += disc * float(mde[0])
        if t[0]:
            break
        cur = nxt
        k += 1
        disc *= gamma
    return np.array([g]), np.array([u])


class Simulation:
    """Estimates the value of a node's state by rollouts."""

    def simulate(
        self, ctx: SearchContext, state: np.ndarray, depth: int, rng: np.random.Generator
    ) -> float:
        raise NotImplementedError


class UniformRollout(Simulation):
    """One rollout with uniformly random legal actions; its return is the value (Alg. 1)."""

    def simulate(
        self, ctx: SearchContext, state: np.ndarray, depth: int, rng: np.random.Generator
    ) -> float:
        G, _ = _rollouts(ctx, state, depth, 1, 1.0, rng)
        return float(G[0])


@dataclass(frozen=True)
class UA0Rollout(Simulation):
    """UA-MCTS-0 simulation: ``n_rollouts`` rollouts, value ``sum_j w_j G_j`` with
    ``w = softmax(-U / tau)``, so rollouts through less uncertain transitions count
    more."""

    n_rollouts: int
    tau: float
    gamma: float

    def simulate(
        self, ctx: SearchContext, state: np.ndarray, depth: int, rng: np.random.Generator
    ) -> float:
        G, U = _rollouts(ctx, state, depth, self.n_rollouts, self.gamma, rng)
        # An elementwise product and NumPy's sum, not ``@``: a BLAS dot product rounds
        # differently with the CPU's kernels, and the search calls no BLAS.
        return float(np.sum(scores._softmax(-U, self.tau) * G))


# ---------------------------------------------------------------- backup
class Backup:
    """Propagates a simulated value from the end of the selected path to the root."""

    def backup(self, tree: Tree, path: list[int], value: float) -> None:
        raise NotImplementedError

    def kernel(self) -> Kernel | None:
        """The compiled kernel that backs up as :meth:`backup` does, or ``None``."""
        return None


class SumBackup(Backup):
    """Plain backup: each node on the path adds the return from its own incoming
    transition onward (its edge reward, the rewards below it, and the rollout value)
    to ``Q`` and counts a visit in ``N``."""

    def kernel(self) -> Kernel | None:
        return reproduces(self, SumBackup, "backup", _kernels.BACKUP_SUM, 1.0)

    def backup(self, tree: Tree, path: list[int], value: float) -> None:
        idx = np.asarray(path, dtype=np.int64)
        returns = value + np.cumsum(tree.reward[idx][::-1])[::-1]
        tree.Q[idx] += returns
        tree.N[idx] += 1.0


@dataclass(frozen=True)
class UA0Backup(Backup):
    """UA-MCTS-0 backup: ``sum += g; N += 1``, then ``g = (gamma g + r_v) w_v`` on the way
    to the parent, ``w_v = softmax(-u/tau)`` over the siblings of ``v``. The parent's
    weighted child-visit sum ``sum_c w_c N(c)`` is kept up to date for ``Vbar``."""

    tau: float
    gamma: float

    def kernel(self) -> Kernel | None:
        prepare = partial(Tree.fill_weight, tau=self.tau)
        return reproduces(self, UA0Backup, "backup", _kernels.BACKUP_UA0, self.gamma, prepare)

    def backup(self, tree: Tree, path: list[int], value: float) -> None:
        g = value
        for v in reversed(path):
            tree.Q[v] += g
            tree.N[v] += 1.0
            p = int(tree.parent[v])
            if p < 0:
                break
            tree.fill_weight(p, self.tau)  # scores.ua0_sibling_weights, once per block
            w = float(tree.sib_weight[v])
            tree.weighted_child_visits[p] += w
            g = (self.gamma * g + float(tree.reward[v])) * w
