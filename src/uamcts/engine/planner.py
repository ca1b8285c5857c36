"""The planner loop (Alg. 1) and ``make_planner``.

A :class:`Planner` runs the loop with one strategy per phase, chosen by the planner's
registered :class:`~uamcts.engine.registry.PlannerSpec`; ``plan`` returns
``(action, info)`` in the manner of JuliaPOMDP's MCTS.jl ``action_info``. Selection and
backup run in compiled kernels (:mod:`uamcts.engine._kernels`) when numba is installed;
both paths build the same tree. On a continuous action space (``Problem.action_space``)
the loop widens nodes as it descends (:mod:`uamcts.engine.widening`), on a
:class:`~uamcts.engine.wide_tree.WideTree`, with the same kernels.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from uamcts._validation import check_array, check_int
from uamcts.engine import _kernels, widening
from uamcts.engine.actions import ActionBox
from uamcts.engine.config import ChildInfo, PlanInfo, PlannerConfig, check_budget
from uamcts.engine.context import BoxContext, SearchContext
from uamcts.engine.problem import Problem
from uamcts.engine.registry import Phases, PlannerSpec, get_planner_spec, warn_no_kernel
from uamcts.engine.strategies import (
    Backup,
    FullExpansion,
    SumBackup,
    UA0Backup,
    UA0Selection,
    UCTSelection,
    UncertaintyAwareSelection,
)
from uamcts.engine.tree import ROOT, Tree
from uamcts.engine.wide_tree import WideTree

__all__ = ["Planner", "build_planner", "make_planner"]

#: Model-free iterations per compiled call at the start of a timed search (the size
#: then adapts to ``_CHUNK_S`` seconds per call), and at most per call.
_CHUNK = 64
_CHUNK_MAX = 1 << 16
#: Target duration of one compiled call in a timed search: the deadline overrun.
_CHUNK_S = 1e-4
#: The widening table of a search on a finite action table: none.
_NO_WIDENING = np.zeros(0, dtype=np.int64)


@dataclass
class _Growth:
    """Tally of the iterations that grew the tree (see :class:`PlanInfo`)."""

    iterations: int = 0
    seconds: float = 0.0


class Planner:
    """Monte Carlo Tree Search, Alg. 1, assembled from phase strategies.

    Per iteration: select from the root down to a node without children; expand it
    only if it has been visited before (``N(v_s) > 0``), is not terminal and lies above
    the depth limit, moving to the child the expansion names; simulate from that
    node's state (a terminal node contributes no further reward); back up. After the
    budget, the action of the most visited root child is returned; ties go to the
    higher mean value, then to the child's random key (drawn from the planner's generator
    when the child was created). The decision never looks at the MDE, so plain MCTS stays
    blind to it.
    """

    def __init__(
        self,
        problem: Problem,
        config: PlannerConfig,
        phases: Phases,
        *,
        rng: np.random.Generator | int | None = None,
        kernel: str | None = None,
    ) -> None:
        _check_problem(problem)
        self.problem = problem
        self.config = config
        self.phases = phases
        self.model_step = phases.model_step
        self.selection = phases.selection
        self.expansion = phases.expansion
        self.simulation = phases.simulation
        self.backup = phases.backup
        self.expand_root_first = phases.expand_root_first
        self.widening = phases.widening
        self._wide = problem.action_space is not None
        if self._wide and self.widening is None:
            raise ValueError(
                f"planner {config.name!r} has no widening strategy (Phases.widening), so it "
                "plans on a finite action table only; this problem has a continuous "
                "action_space"
            )
        self.rng = _as_generator(rng)
        self._kind, self._c, self._sel_tau, self._backup_tau, self._gamma = _kernel_constants(
            kernel, phases.selection, phases.backup
        )
        if self._kind >= 0 and _kernels.enabled():
            _kernels.warm_up()

    def __repr__(self) -> str:
        return f"Planner({self.config!r})"

    def plan(
        self,
        state: Any,
        *,
        iterations: int | None = None,
        seconds: float | None = None,
        rng: np.random.Generator | int | None = None,
    ) -> tuple[np.ndarray, PlanInfo]:
        """Search from ``state`` and return ``(action, info)``.

        ``iterations``/``seconds`` override the configured budget for this call (pass
        either or both; when both are omitted the configuration's budget applies).
        ``rng`` overrides the planner's generator for this call; by default successive
        calls draw from the planner's own generator, so a planner made with a seed
        gives the same sequence of decisions every time.
        """
        if iterations is None and seconds is None:
            iterations, seconds = self.config.iterations, self.config.seconds
        check_budget(iterations, seconds)
        gen = self.rng if rng is None else _as_generator(rng)
        x0 = check_array("state", state, shape=(self.problem.state_dim,))
        ctx: SearchContext
        if self._wide:
            ctx = BoxContext(self.problem, self.model_step, self.config.max_depth)
            tree: Tree = WideTree(x0, ctx.action_dim)
        else:
            ctx = SearchContext(self.problem, self.model_step, self.config.max_depth)
            if ctx.legal_actions(x0).size == 0:
                raise ValueError("state has no legal action: there is nothing to plan")
            tree = Tree(x0)
        max_iter = iterations if iterations is not None else np.iinfo(np.int64).max
        t0 = time.perf_counter()
        growth = _Growth()
        if self.expand_root_first:
            self._expand_root(tree, ctx, gen, own=True)
            growth.seconds = time.perf_counter() - t0
        if self._kind >= 0 and _kernels.enabled():
            _kernels.warm_up()  # a no-op after the first time (the kernels may be switched on late)
            done = self._search_compiled(tree, ctx, gen, max_iter, seconds, t0, growth)
        elif self._wide:
            done = widening.search(self, tree, ctx, gen, max_iter, seconds, t0, growth)  # type: ignore[arg-type]
        else:
            done = self._search(tree, ctx, gen, max_iter, seconds, t0, growth)
        if tree.n_children[ROOT] == 0:
            # The budget ended before the root was expanded (a single iteration): expand
            # it now so that the decision is still a legal action; with no visits the
            # random keys make it a uniformly random one. Part of the search's time.
            t_grow = time.perf_counter()
            self._expand_root(tree, ctx, gen, own=False)
            growth.seconds += time.perf_counter() - t_grow
        elapsed = time.perf_counter() - t0
        return self._decide(tree, ctx, done, elapsed, growth)

    def _expand_root(
        self, tree: Tree, ctx: SearchContext, gen: np.random.Generator, *, own: bool
    ) -> None:
        """Expand the root by the planner's own expansion (``own``) or by the full one; on
        a continuous action space, widen it by the planner's own widening or the plain
        one to the candidates of one visit, ``ceil(k_action)``."""
        if not self._wide:
            (self.expansion if own else FullExpansion()).expand(tree, ROOT, ctx, gen)
            return
        wide = self.widening if own else widening.PlainWidening()
        table = widening.widen_table(
            self.config.k_action, self.config.alpha_action, 1 + widening.LOOKAHEAD
        )
        assert wide is not None and isinstance(tree, WideTree) and isinstance(ctx, BoxContext)
        wide.widen(tree, ROOT, int(table[1]), int(table[widening.LOOKAHEAD]), ctx, gen)

    def _grow(
        self, tree: Tree, v: int, ctx: SearchContext, gen: np.random.Generator
    ) -> tuple[int, float, bool]:
        """Expansion and simulation of one iteration whose selected leaf ``v`` is neither
        terminal nor at the depth limit: expand ``v`` if it was visited before, then
        simulate from the node the expansion names. Returns ``(node simulated from,
        value, whether v was expanded)``; the caller backs the value up."""
        expanded = False
        if tree.N[v] > 0:
            child = self.expansion.expand(tree, v, ctx, gen)
            if child < 0:
                tree.terminal[v] = True  # no legal action: a dead end
            else:
                v = child
                expanded = True
        if tree.terminal[v] or tree.depth[v] >= self.config.max_depth:
            return v, 0.0, expanded
        return v, self.simulation.simulate(ctx, tree.states[v], int(tree.depth[v]), gen), expanded

    def _search(
        self,
        tree: Tree,
        ctx: SearchContext,
        gen: np.random.Generator,
        max_iter: int,
        deadline: float | None,
        t0: float,
        growth: _Growth,
    ) -> int:
        """The loop of Alg. 1 with the phase strategies (numpy); returns the iterations."""
        done = 0
        sel, bak = self.selection, self.backup
        max_depth = self.config.max_depth
        clock = time.perf_counter
        while done < max_iter:
            if deadline is not None and clock() - t0 >= deadline:
                break
            v = ROOT
            path = [ROOT]
            while tree.n_children[v] > 0:
                v = sel.select_child(tree, v)
                path.append(v)
            if tree.terminal[v] or tree.depth[v] >= max_depth:
                bak.backup(tree, path, 0.0)
                done += 1
                continue
            t_grow = clock()
            leaf, value, expanded = self._grow(tree, v, ctx, gen)
            if expanded:
                path.append(leaf)
            bak.backup(tree, path, value)
            done += 1
            growth.iterations += 1
            growth.seconds += clock() - t_grow
        return done

    def _fill_caches(self, tree: Tree, node: int) -> None:
        """Cache the sibling factors and weights of a new child block for the kernels."""
        if self._kind == _kernels.KIND_UA1:
            tree.fill_factor(node, self._sel_tau)
        elif self._kind == _kernels.KIND_UA0:
            tree.fill_factor(node, self._sel_tau)
            tree.fill_weight(node, self._backup_tau)

    def _search_compiled(
        self,
        tree: Tree,
        ctx: SearchContext,
        gen: np.random.Generator,
        max_iter: int,
        deadline: float | None,
        t0: float,
        growth: _Growth,
    ) -> int:
        """The same loop with selection and backup in compiled kernels: iterations that
        need no model call run in compiled chunks; expansion and simulation stay with the
        strategies (:meth:`_grow`). Builds the same tree as :meth:`_search` (the chunk
        sizes change no result).

        With an iteration budget a chunk runs up to the next model-needing leaf. With a
        time budget the clock is read between chunks, whose size adapts so that a chunk
        of model-free iterations lasts about ``_CHUNK_S`` seconds: the search overruns
        its deadline by at most about that."""
        max_depth = self.config.max_depth
        kind, c, gamma = self._kind, float(self._c), float(self._gamma)
        descend, backup = _kernels.descend, _kernels.backup
        k_action, alpha_action = self.config.k_action, self.config.alpha_action
        wtab = _NO_WIDENING
        path = np.zeros(max_depth + 2, dtype=np.int64)
        if tree.n_children[ROOT] > 0:
            self._fill_caches(tree, ROOT)
        clock = time.perf_counter
        done = 0
        chunk = _CHUNK
        full_since = -1.0  # start time of the last chunk if it ended on its limit
        while done < max_iter:
            if deadline is not None:
                now = clock()
                if now - t0 >= deadline:
                    break
                if full_since >= 0.0:
                    took = now - full_since
                    if took < 0.5 * _CHUNK_S and chunk < _CHUNK_MAX:
                        chunk *= 2
                    elif took > 2.0 * _CHUNK_S and chunk > _CHUNK:
                        chunk //= 2
                limit = min(max_iter - done, chunk)
            else:
                now = 0.0
                limit = min(max_iter - done, _CHUNK_MAX)
            logtab = _kernels.log_table(done + limit + 2)
            if self._wide and wtab.size < widening.table_size(done + limit):
                wtab = widening.widen_table(
                    k_action, alpha_action, widening.table_size(done + limit)
                )
            k, plen = descend(
                tree.ints, tree.floats, tree.terminal, logtab, path, kind, c, gamma,
                max_depth, limit, wtab,
            )  # fmt: skip
            done += k
            if plen == 0:
                full_since = now
                continue
            full_since = -1.0
            # The selected leaf is neither terminal nor at the depth limit.
            t_grow = clock()
            if self._wide:
                # The rest of the iteration from the node that needs the model.
                walked = path[:plen].tolist()
                value = widening.walk(self, tree, walked, ctx, gen, wtab)  # type: ignore[arg-type]
                path[plen : len(walked)] = walked[plen:]
                plen = len(walked)
            else:
                v = int(path[plen - 1])
                leaf, value, expanded = self._grow(tree, v, ctx, gen)
                if expanded:
                    self._fill_caches(tree, v)
                    path[plen] = leaf
                    plen += 1
            backup(tree.ints, tree.floats, path, plen, value, kind, gamma)
            done += 1
            growth.iterations += 1
            growth.seconds += clock() - t_grow
        return done

    def _decide(
        self, tree: Tree, ctx: SearchContext, done: int, elapsed: float, growth: _Growth
    ) -> tuple[np.ndarray, PlanInfo]:
        kids = tree.children(ROOT)
        n = tree.N[kids]
        mean = np.divide(tree.Q[kids], n, out=np.zeros(kids.size), where=n > 0)
        order = np.lexsort((-tree.tiebreak[kids], -mean, -n))
        best = int(kids[order[0]])
        a_idx = int(tree.action[best])
        # The action vectors: rows of the table, or the tree's own on a continuous space.
        if isinstance(tree, WideTree):
            rows = tree.action_values[kids]
        else:
            rows = ctx.actions[tree.action[kids]]
        children = tuple(
            ChildInfo(
                action_index=int(tree.action[c]),
                action=tuple(float(x) for x in rows[i]),
                N=int(tree.N[c]),
                mean_value=float(mean[i]),
                mde=float(tree.mde[c]),
                reward=float(tree.reward[c]),
                terminal=bool(tree.terminal[c]),
            )
            for i, c in enumerate(kids)
        )
        info = PlanInfo(
            planner=self.config.name,
            iterations=done,
            elapsed_s=elapsed,
            tree_size=tree.n_nodes,
            max_depth=tree.max_depth,
            model_calls=ctx.model_calls,
            model_rows=ctx.model_rows,
            action_index=a_idx,
            children=children,
            growth_iterations=growth.iterations,
            growth_s=growth.seconds,
            tree=tree if self.config.keep_tree else None,
        )
        return rows[int(order[0])].copy(), info

    def render_tree(self, tree: Tree, max_depth: int | None = 2, min_visits: int = 1) -> str:
        """Readable text of a search tree, with this problem's action and state labels."""
        from uamcts.engine.render import render_tree

        return render_tree(
            tree,
            max_depth,
            describe_action=self.problem.describe_action,
            describe_state=self.problem.describe_state,
            min_visits=min_visits,
            describe_values=self.problem.describe_action_values,
        )


_KERNEL_KINDS = {"uct": _kernels.KIND_UCT, "ua1": _kernels.KIND_UA1, "ua0": _kernels.KIND_UA0}


def _kernel_constants(
    kernel: str | None, selection: object, backup: Backup
) -> tuple[int, float, float, float, float]:
    """The compiled kernel named ``kernel`` (``-1``: none) with the constants it needs,
    ``(kind, c_uct, selection tau, backup tau, gamma)``. A kernel reproduces exactly one
    pair of built-in strategy classes (not their subclasses, which may behave otherwise);
    a kernel declared for other strategies is refused."""
    if kernel is None:
        return -1, 0.0, 0.0, 0.0, 1.0
    sel, bak = type(selection), type(backup)
    if kernel == "uct" and sel is UCTSelection and bak is SumBackup:
        return _KERNEL_KINDS[kernel], selection.c_uct, 0.0, 0.0, 1.0  # type: ignore[attr-defined]
    if kernel == "ua1" and sel is UncertaintyAwareSelection and bak is SumBackup:
        s: Any = selection
        return _KERNEL_KINDS[kernel], s.c_uct, s.tau, 0.0, 1.0
    if kernel == "ua0" and sel is UA0Selection and bak is UA0Backup:
        s, b = selection, backup
        return _KERNEL_KINDS[kernel], s.c_uct, s.tau, b.tau, b.gamma  # type: ignore[attr-defined]
    raise ValueError(
        f"kernel {kernel!r} does not reproduce {sel.__name__} with {bak.__name__}: "
        "declare kernel=None for these strategies (docs/architecture.md)"
    )


def _as_generator(rng: np.random.Generator | int | None) -> np.random.Generator:
    if isinstance(rng, np.random.Generator):
        return rng
    if rng is None or (isinstance(rng, int | np.integer) and not isinstance(rng, bool)):
        return np.random.default_rng(rng)
    raise TypeError(f"rng must be a numpy.random.Generator, an int seed or None, got {rng!r}")


def _check_problem(problem: Problem) -> None:
    if not isinstance(problem, Problem):
        raise TypeError(
            f"problem must be an instance of uamcts.Problem, got {type(problem).__name__}"
        )
    check_int("problem.state_dim", problem.state_dim, low=1)
    space = getattr(problem, "action_space", None)
    if space is not None:
        if not isinstance(space, ActionBox):
            raise TypeError(
                "problem.action_space must be an uamcts.engine.actions.ActionBox or None, got "
                f"{type(space).__name__}"
            )
        sampler = getattr(problem, "action_sampler", None)
        if sampler is not None and not callable(sampler):
            raise TypeError(
                "problem.action_sampler must be a callable (states, rng) -> actions or None, "
                f"got {type(sampler).__name__}"
            )
        return
    actions = getattr(problem, "actions", None)
    if actions is None:
        raise ValueError("problem.actions must be set to an (A, action_dim) array")
    arr = check_array("problem.actions", actions)
    if arr.ndim != 2:
        raise ValueError(f"problem.actions must be a 2-d array (A, action_dim), got {arr.shape}")
    if arr.shape[0] == 0:
        raise ValueError("problem.actions is empty: a problem needs at least one action")


def make_planner(
    name: str,
    problem: Problem,
    *,
    rng: np.random.Generator | int | None = None,
    **params: Any,
) -> Planner:
    """Build the registered planner ``name`` (``uamcts.planner_names()``) on ``problem``.

    ``params`` are fields of :class:`PlannerConfig` (``c_uct``, ``tau``, ``h``, ``w``,
    ``max_depth``, ``n_rollouts``, ``gamma``, ``k_action``, ``alpha_action``,
    ``iterations``, ``seconds``, ``keep_tree``). Every planner accepts every field, so
    one set of parameters can drive all of them; each uses the ones its phases need. ``rng`` is a
    ``numpy.random.Generator`` or a seed.
    """
    allowed = PlannerConfig.parameter_names()
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        hint = " (the UCT constant is c_uct)" if "c" in unknown else ""
        raise TypeError(
            f"unknown planner parameter(s) {', '.join(unknown)}{hint}; "
            f"allowed: {', '.join(sorted(allowed))}"
        )
    config = PlannerConfig(name=name, **params)
    return build_planner(problem, config, rng=rng)


def build_planner(
    problem: Problem, config: PlannerConfig, *, rng: np.random.Generator | int | None = None
) -> Planner:
    """The planner that ``config.name`` names, with the phase strategies its registered
    spec builds from ``config``."""
    spec: PlannerSpec = get_planner_spec(config.name)
    if spec.kernel is None and _kernels.enabled():
        warn_no_kernel(spec)
    return Planner(problem, config, spec.phases(config), rng=rng, kernel=spec.kernel)
