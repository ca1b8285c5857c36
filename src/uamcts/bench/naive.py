"""The naive reference: the paper's four planners on the pouring task, written the
straightforward way.

This is the yardstick of ``uamcts bench`` (``docs/performance.md``): the same search as
:mod:`uamcts.engine` (Alg. 1 and the phase rules of the paper's four planners,
``docs/defaults.md``; :func:`has_naive_reference` says which) with one
Python object per node, scores computed child by child with :mod:`math`, and the
model called through scikit-learn's :meth:`GaussianProcessRegressor.predict` once
per child and once per rollout step -- what one writes first. The regressor is
:meth:`GPModel.to_sklearn` of the planner's model, fed ``model.transform(Z)``.

It draws its random numbers from the generator in the same order as the engine
(tie-break keys when children are created, the child to simulate from, the rollout
actions, the expansion coin flips), so for the same seed and iteration budget it
builds the same tree: the same nodes, actions and visit counts, with values equal up
to the last bits of the two GP implementations. ``tests/test_fast_vs_naive.py``
checks that; :func:`naive_tree_arrays` gives the tree in the engine's node order.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from uamcts.engine.config import PlannerConfig
from uamcts.engine.registry import planner_names
from uamcts.pouring.problem import PouringProblemConfig, action_grid

if TYPE_CHECKING:
    from uamcts.models.gp import GPModel

__all__ = [
    "NaiveNode",
    "NaivePlanInfo",
    "NaivePouringPlanner",
    "has_naive_reference",
    "naive_tree_arrays",
]


def has_naive_reference(name: str) -> bool:
    """Whether the naive reference implements planner ``name``: the paper's four."""
    return name in planner_names(paper=True)


class NaiveNode:
    """One search node: its transition, its statistics and its children."""

    __slots__ = (
        "N",
        "Q",
        "action",
        "children",
        "depth",
        "index",
        "mde",
        "parent",
        "reward",
        "state",
        "terminal",
        "tiebreak",
        "weighted_child_visits",
    )

    def __init__(
        self,
        index: int,
        parent: NaiveNode | None,
        action: int,
        depth: int,
        state: float,
        mde: float,
        reward: float,
        terminal: bool,
        tiebreak: float,
    ) -> None:
        self.index = index
        self.parent = parent
        self.action = action
        self.depth = depth
        self.state = state
        self.mde = mde
        self.reward = reward
        self.terminal = terminal
        self.tiebreak = tiebreak
        self.children: list[NaiveNode] = []
        self.N = 0
        self.Q = 0.0
        self.weighted_child_visits = 0.0


@dataclass
class NaivePlanInfo:
    """What :meth:`NaivePouringPlanner.plan` reports."""

    action_index: int
    iterations: int
    elapsed_s: float
    model_calls: int
    model_s: float
    root: NaiveNode
    n_nodes: int


def _softmax(values: list[float], tau: float) -> list[float]:
    top = max(values)
    z = [math.exp((v - top) / tau) for v in values]
    total = sum(z)
    return [x / total for x in z]


def _pick(scores: list[float], nodes: list[NaiveNode]) -> NaiveNode:
    """The child with the largest score; exact ties go to the largest tie-break key."""
    best = max(scores)
    tied = [n for s, n in zip(scores, nodes, strict=True) if s == best]
    if len(tied) == 1:
        return tied[0]
    return max(tied, key=lambda n: n.tiebreak)  # max keeps the first of equal keys


class NaivePouringPlanner:
    """One of the four planners on the pouring task, with per-node objects and one
    scikit-learn ``predict`` per model query.

    ``model`` is the planner's :class:`GPModel`; its :meth:`~GPModel.to_sklearn`
    regressor answers every query. ``task`` holds the task settings (target,
    tolerance, ``N_max``, grids, reward and MDE kinds), ``config`` the planner's
    (:class:`PlannerConfig`, the budget fields are ignored: :meth:`plan` takes the
    budget), ``rng`` a generator or a seed.
    """

    def __init__(
        self,
        name: str,
        model: GPModel,
        task: PouringProblemConfig,
        config: PlannerConfig | None = None,
        rng: np.random.Generator | int | None = None,
    ) -> None:
        if not has_naive_reference(name):
            raise ValueError(
                "name must be one of the planners of the naive reference, "
                f"{', '.join(planner_names(paper=True))}; got {name!r}"
            )
        self.name = name
        self.model = model
        self.gpr = model.to_sklearn()
        self.task = task
        self.config = config if config is not None else PlannerConfig(name=name)
        self.rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        self.actions = action_grid(task.alphas, task.durations)
        self.lower = task.x_ref - task.tolerance
        self.upper = task.x_ref + task.tolerance
        self._y_var = float(self.gpr._y_train_std) ** 2 if task.mde == "normalized" else 1.0
        self._count = 0
        self.model_calls = 0
        self.model_s = 0.0

    # ------------------------------------------------------------------ model
    def _transition(self, x: float, a: int, k: int) -> tuple[float, float, float, bool]:
        """One model query: next level, MDE, reward and terminal flag of ``(x, a)`` at depth k."""
        alpha, d = self.actions[a]
        t0 = time.perf_counter()
        zs = self.model.transform(np.array([[x, alpha, d]]))
        mean, std = self.gpr.predict(zs, return_std=True)
        self.model_s += time.perf_counter() - t0
        self.model_calls += 1
        level = float(mean[0])
        var = float(std[0]) ** 2
        if self.task.mde == "variance":
            mde = var
        elif self.task.mde == "std":
            mde = float(std[0])
        else:
            mde = var / (float(self.gpr.kernel_.diag(zs)[0]) * self._y_var)
        if self.task.monotone:
            level = max(level, x)
        if self.name == "mcts-inflated":
            level = level + self.config.w * mde
        terminal = k > self.task.n_max or level >= self.lower
        ok = terminal and level <= self.upper
        if self.task.reward == "goal-only":
            ok = ok and level >= self.lower
        reward = 1.0 + 1.0 / (k + 1.0) if ok else 0.0
        return level, mde, reward, terminal

    # -------------------------------------------------------------- phases
    def _new_node(
        self, parent: NaiveNode, a: int, outcome: tuple[float, float, float, bool]
    ) -> NaiveNode:
        node = NaiveNode(self._count, parent, a, parent.depth + 1, *outcome, tiebreak=0.0)
        self._count += 1
        return node

    def _expand(self, node: NaiveNode, full: bool = False) -> NaiveNode:
        """Create the children of ``node`` (one model query each); return the child to
        simulate from. ``full``: keep every child whatever the planner (the engine's
        expansion of a root that the search never expanded)."""
        rng = self.rng
        cands = [self._new_node(node, a, self._transition(node.state, a, node.depth))
                 for a in range(len(self.actions))]  # fmt: skip
        self._count -= len(cands)  # indices are given to the kept children below
        if full:
            pass
        elif self.name == "ua-mcts-1":
            mdes = [c.mde for c in cands]
            theta = sum(mdes) / len(mdes)
            keep = [
                rng.random() < 0.5 * (1.0 - math.tanh(0.5 * self.config.h * (m - theta)))
                for m in mdes
            ]
            if not any(keep):
                keep[mdes.index(min(mdes))] = True
            cands = [c for c, k in zip(cands, keep, strict=True) if k]
        elif self.name == "ua-mcts-0":
            u = [c.mde for c in cands]
            total = sum(u)
            if len(u) >= 2 and total > 0.0 and rng.random() < 1.0 - self.config.tau:
                drop = int(rng.choice(len(u), p=np.array(u) / total))
                cands = cands[:drop] + cands[drop + 1 :]
        for c in cands:
            c.index = self._count
            self._count += 1
            c.tiebreak = rng.random()
        node.children = cands
        if self.name == "ua-mcts-0" and not full:
            return cands[0]
        return cands[int(rng.integers(len(cands)))]

    def _select(self, node: NaiveNode) -> NaiveNode:
        kids = node.children
        c = self.config.c_uct
        log_n = math.log(node.N) if node.N > 0 else 0.0
        if self.name != "ua-mcts-1" and self.name != "ua-mcts-0":  # UCT, eq. 3
            scores = [
                math.inf if k.N == 0 else k.Q / k.N + c * math.sqrt(log_n / k.N) for k in kids
            ]
            return _pick(scores, kids)
        if self.name == "ua-mcts-1":
            factor = [1.0 - p for p in _softmax([k.mde for k in kids], self.config.tau)]
            first = [
                f if k.N == 0 and f > 0.0 else -math.inf for k, f in zip(kids, factor, strict=True)
            ]
            if max(first) > -math.inf:
                return _pick(first, kids)
            scores = []
            for k, f in zip(kids, factor, strict=True):
                if f <= 0.0:
                    scores.append(0.0)
                elif k.N == 0:
                    scores.append(math.inf)
                else:
                    scores.append((k.Q / k.N + c * math.sqrt(log_n / k.N)) * f)
            return _pick(scores, kids)
        # ua-mcts-0
        for k in kids:
            if k.N == 0:
                return k
        q = []
        for k in kids:
            vbar = (
                0.0 if k.terminal else (k.Q if k.N <= 1 else k.Q / (k.weighted_child_visits + 1.0))
            )
            q.append(vbar + k.reward)
        lo, hi = min(q), max(q)
        factor = [1.0 - p for p in _softmax([k.mde for k in kids], self.config.tau)]
        scores = [
            ((0.5 if hi == lo else (qi - lo) / (hi - lo)) + c * math.sqrt(log_n / k.N)) * f
            for qi, k, f in zip(q, kids, factor, strict=True)
        ]
        return _pick(scores, kids)

    def _simulate(self, node: NaiveNode) -> float:
        """Uniformly random rollouts from ``node``, one model query per rollout step; the
        UA-MCTS-0 planner runs ``n_rollouts`` of them side by side and weights them."""
        n = self.config.n_rollouts if self.name == "ua-mcts-0" else 1
        gamma = self.config.gamma if self.name == "ua-mcts-0" else 1.0
        levels = [node.state] * n
        G = [0.0] * n
        U = [0.0] * n
        active = list(range(n))
        k = node.depth
        disc = 1.0
        while active and k < self.config.max_depth:
            acts = [int(self.rng.integers(len(self.actions))) for _ in active]
            still = []
            for j, a in zip(active, acts, strict=True):
                level, mde, reward, terminal = self._transition(levels[j], a, k)
                G[j] += reward
                U[j] += disc * mde
                levels[j] = level
                if not terminal:
                    still.append(j)
            active = still
            k += 1
            disc *= gamma
        if n == 1:
            return G[0]
        w = _softmax([-x for x in U], self.config.tau)
        return sum(wi * g for wi, g in zip(w, G, strict=True))

    def _backup(self, path: list[NaiveNode], value: float) -> None:
        if self.name != "ua-mcts-0":
            below = 0.0
            for j, v in enumerate(reversed(path)):
                below = v.reward if j == 0 else below + v.reward
                v.Q += value + below
                v.N += 1
            return
        g = value
        for v in reversed(path):
            v.Q += g
            v.N += 1
            p = v.parent
            if p is None:
                break
            w = _softmax([-s.mde for s in p.children], self.config.tau)[p.children.index(v)]
            p.weighted_child_visits += w
            g = (self.config.gamma * g + v.reward) * w

    # ------------------------------------------------------------------ search
    def plan(
        self, level: float, *, iterations: int | None = None, seconds: float | None = None
    ) -> NaivePlanInfo:
        """Search from ``level`` for ``iterations`` and/or ``seconds``, whichever ends first."""
        if iterations is None and seconds is None:
            raise ValueError("a budget is required: iterations and/or seconds")
        self._count = 0
        self.model_calls = 0
        self.model_s = 0.0
        root = NaiveNode(0, None, -1, 0, float(level), 0.0, 0.0, False, 0.0)
        self._count = 1
        max_depth = self.config.max_depth
        limit = iterations if iterations is not None else math.inf
        t0 = time.perf_counter()
        if self.name == "ua-mcts-0":
            self._expand(root)
        done = 0
        while done < limit:
            if seconds is not None and time.perf_counter() - t0 >= seconds:
                break
            v = root
            path = [root]
            while v.children:
                v = self._select(v)
                path.append(v)
            if not v.terminal and v.N > 0 and v.depth < max_depth:
                v = self._expand(v)
                path.append(v)
            value = 0.0 if v.terminal or v.depth >= max_depth else self._simulate(v)
            self._backup(path, value)
            done += 1
        elapsed = time.perf_counter() - t0
        if not root.children:
            self._expand(root, full=True)
        best = min(
            root.children,
            key=lambda k: (-k.N, -(k.Q / k.N if k.N else 0.0), -k.tiebreak),
        )
        return NaivePlanInfo(
            best.action, done, elapsed, self.model_calls, self.model_s, root, self._count
        )


def naive_tree_arrays(root: NaiveNode) -> dict[str, Any]:
    """The naive tree as arrays in the engine's node order (creation order): ``parent``,
    ``action``, ``depth``, ``N``, ``W``, ``state``, ``mde``, ``reward``, ``terminal``."""
    nodes: list[NaiveNode] = []
    stack = [root]
    while stack:
        v = stack.pop()
        nodes.append(v)
        stack.extend(v.children)
    nodes.sort(key=lambda n: n.index)
    return {
        "parent": np.array([-1 if n.parent is None else n.parent.index for n in nodes]),
        "action": np.array([n.action for n in nodes]),
        "depth": np.array([n.depth for n in nodes]),
        "N": np.array([float(n.N) for n in nodes]),
        "Q": np.array([n.Q for n in nodes]),
        "state": np.array([n.state for n in nodes]),
        "mde": np.array([n.mde for n in nodes]),
        "reward": np.array([n.reward for n in nodes]),
        "terminal": np.array([n.terminal for n in nodes]),
    }
