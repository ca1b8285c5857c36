"""The planner loop (Alg. 1) and ``make_planner``.

A :class:`Planner` runs the loop with one strategy per phase, chosen by the planner's
registered :class:`~uamcts.engine.registry.PlannerSpec`; ``plan`` returns
``(action, info)`` in the manner of JuliaPOMDP's MCTS.jl ``action_info``. The loop is
the same on every action space: an expander (:mod:`uamcts.engine.expanders`) grows the
tree, by expansion over an action table or by progressive widening on a continuous
action space. Selection and backup run in compiled kernels (:mod:`uamcts.engine._kernels`)
when numba is installed and both strategies have one (their ``kernel()``); both paths
build the same tree.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from uamcts._validation import check_array, check_int
from uamcts.engine import _kernels
from uamcts.engine.actions import ActionBox
from uamcts.engine.config import ChildInfo, PlanInfo, PlannerConfig, check_budget
from uamcts.engine.expanders import Expander, expander_for
from uamcts.engine.problem import Problem
from uamcts.engine.registry import Phases, PlannerSpec, get_planner_spec, warn_no_kernel
from uamcts.engine.strategies import Backup, Selection
from uamcts.engine.tree import ROOT, Tree

__all__ = ["Planner", "build_planner", "make_planner"]

#: Model-free iterations per compiled call at the start of a timed search (the size
#: then adapts to ``_CHUNK_S`` seconds per call), and at most per call.
_CHUNK = 64
_CHUNK_MAX = 1 << 16
#: Target duration of one compiled call in a timed search: the deadline overrun.
_CHUNK_S = 1e-4


class _Strategies:
    """Selection and backup by the numpy strategies: the descent of an iteration starts
    at the root (the loop selects), and a full iteration never runs here."""

    def __init__(self, backup: Backup) -> None:
        self.strategy = backup

    def descend(
        self, tree: Tree, table: np.ndarray, limit: int, horizon: int
    ) -> tuple[int, list[int] | None]:
        """Run up to ``limit`` iterations (``horizon``: the iterations after them) that
        need no model call; return how many, and the start of the next one's path
        (``None``: none started)."""
        return 0, [ROOT]

    def grown(self, tree: Tree, node: int) -> None:
        """Prepare the new child block of ``node`` for the selection and backup."""

    def backup(self, tree: Tree, path: list[int], value: float) -> None:
        self.strategy.backup(tree, path, value)


class _Compiled(_Strategies):
    """Selection and backup by the compiled kernels. :meth:`descend` runs up to ``limit``
    iterations that need no model call (their selected leaf is terminal or at the depth
    limit) in one call, and returns the selected path of the first one that does; the
    loop goes on from its end. :meth:`grown` caches what the kernels read of a new child
    block."""

    def __init__(self, selection: Selection, backup: Backup, max_depth: int) -> None:
        sel, bak = selection.kernel(), backup.kernel()
        assert sel is not None and bak is not None
        self.kinds = (sel.kind, sel.constant, bak.kind, bak.constant)
        self.max_depth = max_depth
        self.path = np.zeros(max_depth + 2, dtype=np.int64)
        self.prepare = [k.prepare for k in (sel, bak) if k.prepare is not None]

    def descend(
        self, tree: Tree, table: np.ndarray, limit: int, horizon: int
    ) -> tuple[int, list[int] | None]:
        sel, c, bak, gamma = self.kinds
        logtab = _kernels.log_table(horizon + 2)
        k, plen = _kernels.descend(
            tree.ints, tree.floats, tree.terminal, logtab, self.path, sel, c, bak, gamma,
            self.max_depth, limit, table,
        )  # fmt: skip
        return k, (self.path[:plen].tolist() if plen else None)

    def grown(self, tree: Tree, node: int) -> None:
        for prepare in self.prepare:
            prepare(tree, node)

    def backup(self, tree: Tree, path: list[int], value: float) -> None:
        n = len(path)
        self.path[:n] = path
        _, _, bak, gamma = self.kinds
        _kernels.backup(tree.ints, tree.floats, self.path, n, value, bak, gamma)


class Planner:
    """Monte Carlo Tree Search, Alg. 1, assembled from phase strategies.

    Per iteration: select from the root down to a node that grows or has no children;
    a node grows (:meth:`Expander.due`) if it is not terminal, lies above the depth
    limit and its expander says so: on an action table, a leaf visited before
    (``N(v_s) > 0``) is expanded and the search moves to the child the expansion names;
    on a continuous action space, a node widens and the selection goes on. Then
    simulate from the node reached (a terminal node contributes no further reward), and
    back up. After the budget, the action of the most visited root child is returned;
    ties go to the higher mean value, then to the child's random key (drawn from the
    planner's generator when the child was created). The decision never looks at the
    MDE, so plain MCTS stays blind to it.
    """

    def __init__(
        self,
        problem: Problem,
        config: PlannerConfig,
        phases: Phases,
        *,
        rng: np.random.Generator | int | None = None,
    ) -> None:
        _check_problem(problem)
        #: the dimension of the states :meth:`plan` takes (those of ``problem``)
        self.state_dim = problem.state_dim
        self._lift: Callable[[np.ndarray], np.ndarray] | None = None
        if phases.view is not None:  # the search runs on a view of the problem
            view = phases.view(problem)
            _check_problem(view)
            self._lift = view.lift
            problem = view
        self.problem = problem
        self.config = config
        self.phases = phases
        self.selection = phases.selection
        self.simulation = phases.simulation
        self.backup = phases.backup
        self.expander: Expander = expander_for(problem)(problem, phases, config)
        self.rng = _as_generator(rng)
        if self._compiled():
            _kernels.warm_up()

    def __repr__(self) -> str:
        return f"Planner({self.config!r})"

    def _compiled(self) -> bool:
        """Whether this search runs its selection and backup in the compiled kernels."""
        has = self.selection.kernel() is not None and self.backup.kernel() is not None
        return has and _kernels.enabled()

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
        exp = self.expander
        start = check_array("state", state, shape=(self.state_dim,))
        exp.start(start if self._lift is None else self._lift(start))
        max_iter = iterations if iterations is not None else np.iinfo(np.int64).max
        t0 = time.perf_counter()
        growth_s = 0.0
        if self.phases.expand_root_first:
            exp.expand_root(gen, own=True)
            growth_s = time.perf_counter() - t0
        done, grown, grow_s = self._search(exp, gen, max_iter, seconds, t0)
        growth_s += grow_s
        if exp.tree.n_children[ROOT] == 0:
            # The budget ended before the root was expanded (a single iteration): expand
            # it now so that the decision is still a legal action; with no visits the
            # random keys make it a uniformly random one. Part of the search's time.
            t_grow = time.perf_counter()
            exp.expand_root(gen, own=False)
            growth_s += time.perf_counter() - t_grow
        elapsed = time.perf_counter() - t0
        return self._decide(exp, done, elapsed, grown, growth_s)

    def _search(
        self,
        exp: Expander,
        gen: np.random.Generator,
        max_iter: int,
        deadline: float | None,
        t0: float,
    ) -> tuple[int, int, float]:
        """The loop of Alg. 1: per iteration select, grow, simulate, back up (in the
        manner of mctx's ``search``). Returns the iterations, those that called the
        model (grew the tree or simulated) and their seconds.

        The selection and backup are the strategies' or their compiled kernels'
        (:class:`_Compiled`, the same tree; the chunk sizes change no result). With an
        iteration budget a compiled descent runs up to the next iteration that needs the
        model. With a time budget the clock is read between descents, whose size adapts
        so that one of model-free iterations lasts about ``_CHUNK_S`` seconds: the
        search overruns its deadline by at most about that."""
        tree, ctx = exp.tree, exp.ctx
        phases: _Strategies
        if self._compiled():
            _kernels.warm_up()  # a no-op after the first time (the kernels may be switched on late)
            phases = _Compiled(self.selection, self.backup, self.config.max_depth)
        else:
            phases = _Strategies(self.backup)
        if tree.n_children[ROOT] > 0:
            phases.grown(tree, ROOT)
        clock = time.perf_counter
        done = grown = 0
        grow_s = 0.0
        chunk = _CHUNK
        full_since = -1.0  # start time of the last descent if it ended on its limit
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
            k, path = phases.descend(tree, exp.table(done + limit), limit, done + limit)
            done += k
            if path is None:
                full_since = now
                continue
            full_since = -1.0
            t_grow = clock()
            calls = ctx.model_calls
            value = self._walk(exp, phases, path, gen)
            phases.backup(tree, path, value)
            done += 1
            if ctx.model_calls != calls:
                grown += 1
                grow_s += clock() - t_grow
        return done, grown, grow_s

    def _walk(
        self, exp: Expander, phases: _Strategies, path: list[int], rng: np.random.Generator
    ) -> float:
        """The rest of one iteration from the last node of ``path``: at each node, stop at
        a terminal node or the depth limit (value 0); grow the node if it is due (going
        on from the node the expander names); simulate from a node without children;
        else descend to the child the selection picks. Appends the nodes it descends to
        and returns the value to back up."""
        tree = exp.tree
        max_depth = self.config.max_depth
        select = self.selection.select_child
        v = path[-1]
        while True:
            if tree.terminal[v] or tree.depth[v] >= max_depth:
                return 0.0
            if exp.due(v):
                nxt = exp.grow(v, rng)
                if nxt < 0:
                    return 0.0  # a dead end, now terminal
                phases.grown(tree, v)
                if nxt != v:
                    path.append(nxt)
                    v = nxt
                    continue
            if tree.n_children[v] == 0:
                return float(
                    self.simulation.simulate(exp.ctx, tree.states[v], int(tree.depth[v]), rng)
                )
            v = select(tree, v)
            path.append(v)

    def _decide(
        self, exp: Expander, done: int, elapsed: float, grown: int, growth_s: float
    ) -> tuple[np.ndarray, PlanInfo]:
        tree = exp.tree
        kids = tree.children(ROOT)
        n = tree.N[kids]
        mean = np.divide(tree.Q[kids], n, out=np.zeros(kids.size), where=n > 0)
        order = np.lexsort((-tree.tiebreak[kids], -mean, -n))
        best = int(kids[order[0]])
        a_idx = int(tree.action[best])
        rows = exp.action_rows(kids)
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
            model_calls=exp.ctx.model_calls,
            model_rows=exp.ctx.model_rows,
            action_index=a_idx,
            children=children,
            growth_iterations=grown,
            growth_s=growth_s,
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
    ``iterations``, ``seconds``, ``keep_tree``) or parameters that registered planners
    declare of their own (``PlannerSpec.parameters``). Every planner accepts every one, so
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
    config = PlannerConfig.of(name, **params)
    return build_planner(problem, config, rng=rng)


def build_planner(
    problem: Problem, config: PlannerConfig, *, rng: np.random.Generator | int | None = None
) -> Planner:
    """The planner that ``config.name`` names, with the phase strategies its registered
    spec builds from ``config``."""
    spec: PlannerSpec = get_planner_spec(config.name)
    phases = spec.phases(config)
    if _kernels.enabled() and None in (phases.selection.kernel(), phases.backup.kernel()):
        warn_no_kernel(spec)
    return Planner(problem, config, phases, rng=rng)
