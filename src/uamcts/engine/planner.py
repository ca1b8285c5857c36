"""The planner loop (Alg. 1), its frozen configuration, and ``make_planner``.

A planner is an immutable :class:`PlannerConfig` plus one strategy per phase
(:mod:`uamcts.engine.strategies`); the four planners of the paper are
:data:`PLANNERS` and differ only in those strategies. ``plan`` returns
``(action, info)`` in the manner of JuliaPOMDP's MCTS.jl ``action_info``.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np

from uamcts._validation import check_array, check_int, check_real
from uamcts.engine import _kernels
from uamcts.engine.problem import Problem
from uamcts.engine.strategies import (
    Backup,
    Expansion,
    FullExpansion,
    InflatedModelStep,
    ModelStep,
    SearchContext,
    Selection,
    SigmoidExpansion,
    Simulation,
    SumBackup,
    UA0Backup,
    UA0Expansion,
    UA0Rollout,
    UA0Selection,
    UCTSelection,
    UncertaintyAwareSelection,
    UniformRollout,
    mde_transform,
)
from uamcts.engine.tree import Tree

__all__ = [
    "PLANNERS",
    "ChildInfo",
    "PlanInfo",
    "Planner",
    "PlannerConfig",
    "make_planner",
]

PLANNERS = ("mcts", "ua-mcts-0", "mcts-inflated", "ua-mcts-1")

#: Model-free iterations per compiled call at the start of a timed search (the size
#: then adapts to ``_CHUNK_S`` seconds per call), and at most per call.
_CHUNK = 64
_CHUNK_MAX = 1 << 16
#: Target duration of one compiled call in a timed search: the deadline overrun.
_CHUNK_S = 1e-4


@dataclass(frozen=True)
class PlannerConfig:
    """Immutable settings of a planner; every field is validated on construction.

    Attributes:
        name: one of :data:`PLANNERS`.
        c: UCT exploration constant of eq. (3), ``> 0``. Default ``sqrt(2)``, the
            textbook constant and the UA-MCTS-0 reference value, shared by all four
            planners (the pouring rewards lie in ``[0, 2]``).
        tau: softmax temperature of eq. (4) and UA-MCTS-0's uncertainty factor, ``> 0``
            (paper: 0.1).
        h: sigmoid steepness of Alg. 3, ``>= 0`` (paper: 10; 0 keeps each child with
            probability 1/2).
        w: MCTS-inflated's inflation factor, ``>= 0`` (paper: 2).
        max_depth: depth limit of tree and rollouts, an integer ``>= 1``: a node at this
            depth is a leaf and rollouts stop there. The pouring task also ends plans
            at its own ``N_max``.
        n_rollouts: UA-MCTS-0 rollouts per simulation, ``>= 1`` (reference: 10).
        gamma: UA-MCTS-0 discount, in ``(0, 1]`` (reference: 1).
        mde_transform: ``"identity"`` or ``"sqrt"``, applied to the problem's MDE before
            the planner uses it.
        iterations: iteration budget per decision, an integer ``>= 1``, or ``None``.
        seconds: wall-clock budget per decision, ``> 0``, or ``None``. With both set,
            the search stops at whichever comes first; at least one must be set.
        keep_tree: return the search tree in ``info.tree``.
    """

    name: str = "mcts"
    c: float = math.sqrt(2.0)
    tau: float = 0.1
    h: float = 10.0
    w: float = 2.0
    max_depth: int = 50
    n_rollouts: int = 10
    gamma: float = 1.0
    mde_transform: str = "identity"
    iterations: int | None = None
    seconds: float | None = 0.5
    keep_tree: bool = False

    def __post_init__(self) -> None:
        if self.name not in PLANNERS:
            raise ValueError(f"name must be one of {', '.join(PLANNERS)}; got {self.name!r}")
        check_real("c", self.c, low=0.0, low_open=True)
        check_real("tau", self.tau, low=0.0, low_open=True)
        check_real("h", self.h, low=0.0)
        check_real("w", self.w, low=0.0)
        check_int("max_depth", self.max_depth, low=1)
        check_int("n_rollouts", self.n_rollouts, low=1)
        check_real("gamma", self.gamma, low=0.0, high=1.0, low_open=True)
        mde_transform(self.mde_transform)
        _check_budget(self.iterations, self.seconds)
        if not isinstance(self.keep_tree, bool):
            raise TypeError(f"keep_tree must be True or False, got {self.keep_tree!r}")

    def replace(self, **changes: Any) -> PlannerConfig:
        """A copy with some fields changed (validated again)."""
        return PlannerConfig(**{**asdict(self), **changes})


def _check_budget(iterations: int | None, seconds: float | None) -> None:
    if iterations is None and seconds is None:
        raise ValueError(
            "a budget is required: set iterations (an integer >= 1) and/or seconds (> 0)"
        )
    if iterations is not None:
        check_int("iterations", iterations, low=1)
    if seconds is not None:
        check_real("seconds", seconds, low=0.0, low_open=True)


@dataclass(frozen=True)
class ChildInfo:
    """Statistics of one root child after a search."""

    action_index: int
    action: tuple[float, ...]
    N: int
    mean_value: float
    mde: float
    reward: float
    terminal: bool


@dataclass(frozen=True)
class PlanInfo:
    """What ``plan`` reports besides the action."""

    planner: str
    iterations: int
    elapsed_s: float
    tree_size: int
    max_depth: int
    model_calls: int
    model_rows: int
    action_index: int
    children: tuple[ChildInfo, ...]
    #: Iterations that grew the tree: expanded a leaf or simulated from it (the ones
    #: that call the model; the others end at a terminal leaf or the depth limit).
    growth_iterations: int = 0
    #: Seconds spent in the expansion, simulation and backup of those iterations (and
    #: in the root expansion of ``expand_root_first``), model calls included.
    growth_s: float = 0.0
    tree: Tree | None = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-serializable copy (without the tree)."""
        d = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "tree"}
        d["children"] = [asdict(c) for c in self.children]
        return d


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
        *,
        model_step: ModelStep,
        selection: Selection,
        expansion: Expansion,
        simulation: Simulation,
        backup: Backup,
        expand_root_first: bool = False,
        rng: np.random.Generator | int | None = None,
    ) -> None:
        _check_problem(problem)
        self.problem = problem
        self.config = config
        self.model_step = model_step
        self.selection = selection
        self.expansion = expansion
        self.simulation = simulation
        self.backup = backup
        self.expand_root_first = expand_root_first
        self.rng = _as_generator(rng)
        self._transform = mde_transform(config.mde_transform)
        self._kind, self._c, self._sel_tau, self._backup_tau, self._gamma = _kernel_kind(
            selection, backup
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
        _check_budget(iterations, seconds)
        gen = self.rng if rng is None else _as_generator(rng)
        x0 = check_array("state", state, shape=(self.problem.state_dim,))
        ctx = SearchContext(self.problem, self.model_step, self._transform, self.config.max_depth)
        if ctx.legal_actions(x0).size == 0:
            raise ValueError("state has no legal action: there is nothing to plan")
        tree = Tree(x0)
        max_iter = iterations if iterations is not None else np.iinfo(np.int64).max
        deadline = None if seconds is None else seconds
        t0 = time.perf_counter()
        growth = _Growth()
        if self.expand_root_first:
            self.expansion.expand(tree, 0, ctx, gen)
            growth.seconds = time.perf_counter() - t0
        if self._kind >= 0 and _kernels.enabled():
            _kernels.warm_up()  # a no-op after the first time (the kernels may be switched on late)
            done = self._search_compiled(tree, ctx, gen, max_iter, deadline, t0, growth)
        else:
            done = self._search(tree, ctx, gen, max_iter, deadline, t0, growth)
        if tree.n_children[0] == 0:
            # The budget ended before the root was expanded (a single iteration): expand
            # it now so that the decision is still a legal action; with no visits the
            # random keys make it a uniformly random one. Part of the search's time.
            t_grow = time.perf_counter()
            FullExpansion().expand(tree, 0, ctx, gen)
            growth.seconds += time.perf_counter() - t_grow
        elapsed = time.perf_counter() - t0
        return self._decide(tree, ctx, done, elapsed, gen, growth)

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
        sel, exp, sim, bak = self.selection, self.expansion, self.simulation, self.backup
        max_depth = self.config.max_depth
        clock = time.perf_counter
        while done < max_iter:
            if deadline is not None and clock() - t0 >= deadline:
                break
            v = 0
            path = [0]
            while tree.n_children[v] > 0:
                v = sel.select_child(tree, v)
                path.append(v)
            if tree.terminal[v] or tree.depth[v] >= max_depth:
                bak.backup(tree, path, 0.0)
                done += 1
                continue
            t_grow = clock()
            if tree.N[v] > 0:
                child = exp.expand(tree, v, ctx, gen)
                if child < 0:
                    tree.terminal[v] = True  # no legal action: a dead end
                else:
                    v = child
                    path.append(v)
            if tree.terminal[v] or tree.depth[v] >= max_depth:
                value = 0.0
            else:
                value = sim.simulate(ctx, tree.states[v], int(tree.depth[v]), gen)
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
        """The same loop with selection and backup in compiled kernels
        (:mod:`uamcts.engine._kernels`): iterations that need no model call run in
        compiled chunks; expansion and simulation stay with the strategies. Builds the
        same tree as :meth:`_search` (the chunk sizes change no result).

        With an iteration budget a chunk runs up to the next model-needing leaf. With a
        time budget the clock is read between chunks, whose size adapts so that a chunk
        of model-free iterations lasts about ``_CHUNK_S`` seconds: the search overruns
        its deadline by at most about that."""
        exp, sim = self.expansion, self.simulation
        max_depth = self.config.max_depth
        kind, c, gamma = self._kind, float(self._c), float(self._gamma)
        descend, backup = _kernels.descend, _kernels.backup
        path = np.zeros(max_depth + 2, dtype=np.int64)
        if tree.n_children[0] > 0:
            self._fill_caches(tree, 0)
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
            k, plen = descend(
                tree.ints, tree.floats, tree.terminal, logtab, path, kind, c, gamma,
                max_depth, limit,
            )  # fmt: skip
            done += k
            if plen == 0:
                full_since = now
                continue
            full_since = -1.0
            # The selected leaf is neither terminal nor at the depth limit.
            t_grow = clock()
            v = int(path[plen - 1])
            if tree.N[v] > 0:
                child = exp.expand(tree, v, ctx, gen)
                if child < 0:
                    tree.terminal[v] = True  # no legal action: a dead end
                else:
                    self._fill_caches(tree, v)
                    v = child
                    path[plen] = v
                    plen += 1
            if tree.terminal[v] or tree.depth[v] >= max_depth:
                value = 0.0
            else:
                value = sim.simulate(ctx, tree.states[v], int(tree.depth[v]), gen)
            backup(tree.ints, tree.floats, path, plen, value, kind, gamma)
            done += 1
            growth.iterations += 1
            growth.seconds += clock() - t_grow
        return done

    def _decide(
        self,
        tree: Tree,
        ctx: SearchContext,
        done: int,
        elapsed: float,
        gen: np.random.Generator,
        growth: _Growth,
    ) -> tuple[np.ndarray, PlanInfo]:
        kids = tree.children(0)
        n = tree.N[kids]
        mean = np.divide(tree.W[kids], n, out=np.zeros(kids.size), where=n > 0)
        order = np.lexsort((-tree.tiebreak[kids], -mean, -n))
        best = int(kids[order[0]])
        a_idx = int(tree.action[best])
        children = tuple(
            ChildInfo(
                action_index=int(tree.action[c]),
                action=tuple(float(x) for x in ctx.actions[tree.action[c]]),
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
            tree_size=tree.size,
            max_depth=tree.max_depth,
            model_calls=ctx.model_calls,
            model_rows=ctx.model_rows,
            action_index=a_idx,
            children=children,
            growth_iterations=growth.iterations,
            growth_s=growth.seconds,
            tree=tree if self.config.keep_tree else None,
        )
        return ctx.actions[a_idx].copy(), info

    def render_tree(self, tree: Tree, max_depth: int | None = 2, min_visits: int = 1) -> str:
        """Readable text of a search tree, with this problem's action and state labels."""
        return tree.render(
            max_depth,
            describe_action=self.problem.describe_action,
            describe_state=self.problem.describe_state,
            min_visits=min_visits,
        )


def _kernel_kind(selection: Selection, backup: Backup) -> tuple[int, float, float, float, float]:
    """Which compiled kernel reproduces this pair of strategies (``-1``: none), with the
    constants it needs: ``(kind, c, selection tau, backup tau, gamma)``. Only the
    built-in classes themselves qualify (a subclass may change their behaviour)."""
    if type(backup) is SumBackup:
        if type(selection) is UCTSelection:
            return _kernels.KIND_UCT, selection.c, 0.0, 0.0, 1.0
        if type(selection) is UncertaintyAwareSelection:
            return _kernels.KIND_UA1, selection.c, selection.tau, 0.0, 1.0
    if type(backup) is UA0Backup and type(selection) is UA0Selection:
        return _kernels.KIND_UA0, selection.c, selection.tau, backup.tau, backup.gamma
    return -1, 0.0, 0.0, 0.0, 1.0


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
    sd = check_int("problem.state_dim", problem.state_dim, low=1)
    del sd
    actions = getattr(problem, "actions", None)
    if actions is None:
        raise ValueError("problem.actions must be set to an (A, action_dim) array")
    arr = check_array("problem.actions", actions)
    if arr.ndim != 2:
        raise ValueError(f"problem.actions must be a 2-d array (A, action_dim), got {arr.shape}")
    if arr.shape[0] == 0:
        raise ValueError("problem.actions is empty: a problem needs at least one action")


_PARAMS = {f.name for f in fields(PlannerConfig)} - {"name"}


def make_planner(
    name: str,
    problem: Problem,
    *,
    rng: np.random.Generator | int | None = None,
    **params: Any,
) -> Planner:
    """Build one of the paper's four planners on ``problem``.

    ``name`` is ``"mcts"``, ``"ua-mcts-0"``, ``"mcts-inflated"`` or ``"ua-mcts-1"``;
    ``params`` are fields of :class:`PlannerConfig` (``c``, ``tau``, ``h``, ``w``,
    ``max_depth``, ``n_rollouts``, ``gamma``, ``mde_transform``, ``iterations``,
    ``seconds``, ``keep_tree``). Every planner accepts every field, so one set of
    parameters can drive all four; each uses the ones its phases need. ``rng`` is a
    ``numpy.random.Generator`` or a seed.
    """
    unknown = sorted(set(params) - _PARAMS)
    if unknown:
        raise TypeError(
            f"unknown planner parameter(s) {', '.join(unknown)}; "
            f"allowed: {', '.join(sorted(_PARAMS))}"
        )
    config = PlannerConfig(name=name, **params)
    return build_planner(problem, config, rng=rng)


def build_planner(
    problem: Problem, config: PlannerConfig, *, rng: np.random.Generator | int | None = None
) -> Planner:
    """The planner that ``config.name`` names, with its phase strategies."""
    c, tau = config.c, config.tau
    parts: dict[str, Any]
    if config.name == "mcts":
        parts = dict(model_step=ModelStep(), selection=UCTSelection(c), expansion=FullExpansion())
    elif config.name == "mcts-inflated":
        parts = dict(
            model_step=InflatedModelStep(config.w),
            selection=UCTSelection(c),
            expansion=FullExpansion(),
        )
    elif config.name == "ua-mcts-1":
        parts = dict(
            model_step=ModelStep(),
            selection=UncertaintyAwareSelection(c, tau),
            expansion=SigmoidExpansion(config.h),
        )
    else:  # ua-mcts-0
        return Planner(
            problem,
            config,
            model_step=ModelStep(),
            selection=UA0Selection(c, tau),
            expansion=UA0Expansion(tau),
            simulation=UA0Rollout(config.n_rollouts, tau, config.gamma),
            backup=UA0Backup(tau, config.gamma),
            expand_root_first=True,
            rng=rng,
        )
    return Planner(
        problem, config, simulation=UniformRollout(), backup=SumBackup(), rng=rng, **parts
    )
