"""The frozen configuration of a planner and what ``plan`` reports (``docs/defaults.md``).

:class:`PlannerConfig` is the immutable solver configuration, kept apart from the running
:class:`~uamcts.engine.planner.Planner` in the manner of MCTS.jl; :class:`PlanInfo` and
:class:`ChildInfo` are the ``info`` of ``(action, info) = planner.plan(state)``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields
from typing import TYPE_CHECKING, Any

from uamcts._validation import check_int, check_real

if TYPE_CHECKING:
    from uamcts.engine.tree import Tree

__all__ = [
    "MAX_ITERATIONS",
    "MAX_K_ACTION",
    "MAX_SECONDS",
    "ChildInfo",
    "PlanInfo",
    "PlannerConfig",
    "check_budget",
]

#: The largest budgets of one decision: beyond them a search runs for hours and its tree
#: may not fit in memory, so they are refused before anything is allocated.
MAX_ITERATIONS = 10**9
MAX_SECONDS = 3600.0
#: The largest widening constant: a node visited once then samples this many actions.
MAX_K_ACTION = 10_000.0


@dataclass(frozen=True)
class PlannerConfig:
    """Immutable settings of a planner; every field is validated on construction.

    Every planner accepts every field, so that one set of parameters can drive all of
    them; each reads the fields its phases need (``uamcts.planner_spec(name).reads``).

    Attributes:
        name: a registered planner (``uamcts.planner_names()``).
        c_uct: UCT exploration constant ``c`` of eq. (3), ``> 0``. Default ``sqrt(2)``,
            the textbook constant and the UA-MCTS-0 reference value.
        tau: softmax temperature of eq. (4) and UA-MCTS-0's uncertainty factor, ``> 0``
            (paper: 0.1).
        h: sigmoid steepness of Alg. 3, ``>= 0`` (paper: 10; 0 keeps each child with
            probability 1/2).
        w: MCTS-inflated's inflation factor, ``>= 0`` (paper: 2).
        max_depth: depth limit of tree and rollouts, an integer ``>= 1``: a node at this
            depth is a leaf and rollouts stop there.
        n_rollouts: UA-MCTS-0 rollouts per simulation, ``>= 1`` (reference: 10).
        gamma: UA-MCTS-0 discount of the rollout uncertainty and of the backup, in
            ``(0, 1]`` (reference: 1).
        k_action: progressive widening on a continuous action space
            (``Problem.action_space``): a node visited ``N`` times before has at most
            ``ceil(k_action * N ** alpha_action)`` candidate actions; ``> 0``, at most
            :data:`MAX_K_ACTION`. Default 2: with ``alpha_action`` 0.5, the root of a
            1000-iteration search holds about as many actions (64) as the pouring grid (60).
        alpha_action: the widening exponent, in ``(0, 1)``. Default 0.5 (the usual choice,
            as in MCTS.jl's DPW solver): children and their visits both grow as ``sqrt N``.
        iterations: iteration budget per decision, an integer ``>= 1``, or ``None``.
        seconds: wall-clock budget per decision, ``> 0``, or ``None``. With both set,
            the search stops at whichever comes first; at least one must be set.
        keep_tree: return the search tree in ``info.tree``.
    """

    name: str = "mcts"
    c_uct: float = math.sqrt(2.0)
    tau: float = 0.1
    h: float = 10.0
    w: float = 2.0
    max_depth: int = 50
    n_rollouts: int = 10
    gamma: float = 1.0
    k_action: float = 2.0
    alpha_action: float = 0.5
    iterations: int | None = None
    seconds: float | None = 0.5
    keep_tree: bool = False

    def __post_init__(self) -> None:
        from uamcts.engine.registry import get_planner_spec

        get_planner_spec(self.name)  # raises for an unknown name, listing the known ones
        check_real("c_uct", self.c_uct, low=0.0, low_open=True)
        check_real("tau", self.tau, low=0.0, low_open=True)
        check_real("h", self.h, low=0.0)
        check_real("w", self.w, low=0.0)
        check_int("max_depth", self.max_depth, low=1)
        check_int("n_rollouts", self.n_rollouts, low=1)
        check_real("gamma", self.gamma, low=0.0, high=1.0, low_open=True)
        check_real("k_action", self.k_action, low=0.0, high=MAX_K_ACTION, low_open=True)
        check_real(
            "alpha_action", self.alpha_action, low=0.0, high=1.0, low_open=True, high_open=True
        )
        check_budget(self.iterations, self.seconds)
        if not isinstance(self.keep_tree, bool):
            raise TypeError(f"keep_tree must be True or False, got {self.keep_tree!r}")

    def replace(self, **changes: Any) -> PlannerConfig:
        """A copy with some fields changed (validated again)."""
        return PlannerConfig(**{**asdict(self), **changes})

    @classmethod
    def parameter_names(cls) -> tuple[str, ...]:
        """The fields ``make_planner`` accepts as keyword parameters (all but ``name``)."""
        return tuple(f.name for f in fields(cls) if f.name != "name")

    @classmethod
    def params_of(cls, settings: Any) -> dict[str, Any]:
        """The planner parameters that a settings object (of an experiment, a node)
        carries under their own names: ``make_planner(name, problem, **params_of(s))``."""
        return {n: getattr(settings, n) for n in cls.parameter_names() if hasattr(settings, n)}


def check_budget(iterations: int | None, seconds: float | None) -> None:
    """Refuse a missing or out-of-range budget (iterations ``>= 1``, seconds ``> 0``)."""
    if iterations is None and seconds is None:
        raise ValueError(
            "a budget is required: set iterations (an integer >= 1) and/or seconds (> 0)"
        )
    if iterations is not None:
        check_int("iterations", iterations, low=1, high=MAX_ITERATIONS)
    if seconds is not None:
        check_real("seconds", seconds, low=0.0, high=MAX_SECONDS, low_open=True)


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
