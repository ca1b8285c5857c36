"""The frozen configuration of a planner and what ``plan`` reports (``docs/defaults.md``).

:class:`PlannerConfig` is the immutable solver configuration, kept apart from the running
:class:`~uamcts.engine.planner.Planner` in the manner of MCTS.jl; :class:`PlanInfo` and
:class:`ChildInfo` are the ``info`` of ``(action, info) = planner.plan(state)``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields
from typing import TYPE_CHECKING, Any

from uamcts._params import Option, check_fields, declarations, default_of, redeclare, setting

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
    Each field is declared once with its help, range, option and ROS parameter
    (:meth:`parameters`); the checks, the ROS node's parameters (``uamcts.ros.settings``)
    and the table of ``docs/defaults.md`` derive from the declarations. ``iterations``
    and ``seconds`` are the budget per decision: ``None`` is no limit of that kind, at
    least one must be set, and with both the search stops at whichever comes first.
    ``own`` holds the values of the hyperparameters planners declare of their own
    (``PlannerSpec.parameters``), by name: this planner's at their defaults unless given;
    its phases read ``cfg.own[NAME]`` (:meth:`of` sorts parameters given by name).
    """

    name: str = setting(
        "mcts",
        help="a registered planner (uamcts.planner_names())",
        flag="--planner",
        ros="planner",
        why="the paper's baseline; every run names its planners",
    )
    c_uct: float = setting(
        math.sqrt(2.0),
        help="UCT exploration constant c of eq. 3",
        low=0.0,
        low_open=True,
        ros=True,
        why="silent in the paper; the textbook constant √2 and the UA-MCTS-0 reference "
        "value, shared by all four planners so that they differ only in what the paper changes",
    )
    tau: float = setting(
        0.1,
        help="softmax temperature of eq. 4 and UA-MCTS-0's uncertainty factor",
        low=0.0,
        low_open=True,
        ros=True,
        why="the paper's value, also the UA-MCTS-0 reference value",
    )
    h: float = setting(
        10.0,
        help="sigmoid steepness of Alg. 3 (0 keeps each child with probability 1/2)",
        low=0.0,
        ros=True,
        why="the paper's value",
    )
    w: float = setting(
        2.0, help="MCTS-inflated's inflation factor", low=0.0, ros=True, why="the paper's value"
    )
    max_depth: int = setting(
        50,
        help="depth limit of the tree and the rollouts: a node at this depth is a leaf",
        integer=True,
        low=1,
        ros=True,
        why="a safety limit for problems whose terminal check never fires; the pouring task "
        "ends plans at its own `N_max` first",
    )
    n_rollouts: int = setting(
        10,
        help="UA-MCTS-0's rollouts per simulation",
        integer=True,
        low=1,
        ros=True,
        why="the reference runs",
    )
    gamma: float = setting(
        1.0,
        help="UA-MCTS-0's discount of the rollout uncertainty and of the backup",
        low=0.0,
        high=1.0,
        low_open=True,
        ros=True,
        why="the reference runs; it discounts the rollout uncertainty `U_j = Σ γ^t u_t` and "
        "the backup `g = (γ g + r) w`, never the rollout return `G_j = Σ r_t` (the "
        "baseline's rule)",
    )
    k_action: float = setting(
        2.0,
        help="progressive widening on a continuous action space: a node visited N times "
        "before has at most ceil(k_action N^alpha_action) candidate actions",
        low=0.0,
        high=MAX_K_ACTION,
        low_open=True,
        ros=True,
        why="with `alpha_action` 0.5 the root of a 1000-iteration search (the quick "
        "reproduction's budget) holds `ceil(2 √999)` = 64 actions, about the grid's 60; a "
        "node visited once takes `ceil(k)` candidates; above 10⁴ one visit would sample "
        "that many actions. Chosen before any continuous run",
    )
    alpha_action: float = setting(
        0.5,
        help="the widening exponent",
        low=0.0,
        high=1.0,
        low_open=True,
        high_open=True,
        ros=True,
        why="the usual choice (MCTS.jl's DPW default): a node's children and each child's "
        "visits both grow as √N",
    )
    iterations: int | None = setting(
        None,
        help="iterations per decision (None: no iteration limit)",
        integer=True,
        low=1,
        high=MAX_ITERATIONS,
        ros=True,
        why="a machine-independent budget; larger values are typos, refused before "
        "anything is allocated",
    )
    seconds: float | None = setting(
        0.5,
        help="planning time per decision, s (None: no time limit)",
        low=0.0,
        high=MAX_SECONDS,
        low_open=True,
        ros=True,
        why="the paper's budget; larger values are typos",
    )
    keep_tree: bool = setting(False, help="return the search tree in info.tree", flag=None)
    own: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        from uamcts.engine.registry import check_own, get_planner_spec, own_parameters

        get_planner_spec(self.name)  # raises for an unknown name, listing the known ones
        check_fields(self)
        check_budget(self.iterations, self.seconds)
        if not isinstance(self.keep_tree, bool):
            raise TypeError(f"keep_tree must be True or False, got {self.keep_tree!r}")
        own = own_parameters().items()
        mine = {n: default_of(p.field) for n, p in own if self.name in p.planners}
        object.__setattr__(self, "own", {**mine, **check_own(self.own)})

    @classmethod
    def of(cls, name: str = "mcts", **params: Any) -> PlannerConfig:
        """The configuration of planner ``name`` with ``params`` by name (the fields, and
        the planners' own parameters, which go into ``own``)."""
        from uamcts.engine.registry import pop_own

        own = pop_own(params)
        return cls(name=name, own=own, **params)

    def replace(self, **changes: Any) -> PlannerConfig:
        """A copy with some fields (or own parameters) changed (validated again)."""
        d = asdict(self)
        return PlannerConfig.of(**{**d.pop("own"), **d, **changes})

    @classmethod
    def parameters(cls) -> dict[str, Option]:
        """Every field's declaration (help, range, flag, ROS parameter, reason), in order;
        a field's default is the class attribute of its name."""
        return {f.name: o for f, o in declarations(cls)}

    @classmethod
    def redeclare(cls, name: str, **changes: Any) -> Any:
        """Field ``name`` declared again for another settings class (the same default,
        range, flag and ROS parameter; ``changes`` to its option): ``c_uct: float =
        PlannerConfig.redeclare("c_uct")``. ``add_options(parser, PlannerConfig, names)``
        adds the options of the fields themselves."""
        return redeclare(cls, name, **changes)

    @classmethod
    def parameter_names(cls) -> tuple[str, ...]:
        """The parameters ``make_planner`` accepts by name: the fields but ``name`` and
        ``own``, then the planners' own parameters."""
        from uamcts.engine.registry import own_parameters

        mine = (f.name for f in fields(cls) if f.name not in ("name", "own"))
        return (*mine, *own_parameters())

    @classmethod
    def params_of(cls, settings: Any) -> dict[str, Any]:
        """The planner parameters that a settings object (of an experiment, a node)
        carries under their own names: ``make_planner(name, problem, **params_of(s))``."""
        return {n: getattr(settings, n) for n in cls.parameter_names() if hasattr(settings, n)}


_BUDGET = PlannerConfig.parameters()


def check_budget(iterations: int | None, seconds: float | None) -> None:
    """Refuse a missing or out-of-range budget (iterations ``>= 1``, seconds ``> 0``)."""
    if iterations is None and seconds is None:
        raise ValueError(
            "a budget is required: set iterations (an integer >= 1) and/or seconds (> 0)"
        )
    if iterations is not None:
        _BUDGET["iterations"].check("iterations", iterations)
    if seconds is not None:
        _BUDGET["seconds"].check("seconds", seconds)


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
