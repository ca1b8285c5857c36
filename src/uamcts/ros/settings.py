"""The planner node's settings (its ROS parameters) and the ones ``ros-episode`` can set.

:class:`PlannerSettings` is read from the node's private parameters; its defaults come from
the package's config dataclasses. :data:`PLANNER_OPTIONS` is the one table of the settings
that ``uamcts ros-episode`` sets (as parameters, or as ``sim_loop.launch`` arguments of the
same names). Every parameter is described in ``docs/ros.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from typing import Any

from uamcts._params import check_fields, declarations, redeclare, setting
from uamcts.engine.config import PlannerConfig, check_budget
from uamcts.engine.planners import RiskParameters
from uamcts.engine.registry import get_planner_spec
from uamcts.pouring.plant import DEFAULT_ALPHA_GRID, DEFAULT_D_GRID
from uamcts.pouring.problem import ACTION_KINDS, MDE_KINDS, PouringProblemConfig
from uamcts.ros.protocol import LEVEL_MAX
from uamcts.study.migrate import CHANGES

__all__ = [
    "PLANNER_OPTIONS",
    "PlannerOption",
    "PlannerSettings",
    "parameter_type",
    "planner_overrides",
]


_UNSET = object()


def _planner(name: str, **changes: Any) -> Any:
    """A :class:`~uamcts.engine.config.PlannerConfig` parameter as a node parameter."""
    return PlannerConfig.redeclare(name, **changes)


def _node(default: Any, **option: Any) -> Any:
    """A parameter of the node only (``~NAME``)."""
    return setting(default, ros=True, **option)


def _is_zero(value: Any) -> bool:
    """A numeric 0 (which once meant "no limit" for ``seconds`` and ``iterations``)."""
    return isinstance(value, int | float) and not isinstance(value, bool) and value == 0


@dataclass(frozen=True)
class PlannerSettings:
    """The planner node's parameters (ROS parameters ``~name``, ``docs/ros.md``).

    ``seconds`` and ``iterations`` are the budget per decision, as in
    :class:`~uamcts.engine.config.PlannerConfig`: ``None`` means no limit of that kind, at
    least one must be set, and with both the search stops at whichever comes first.
    ``model_file``: a GP model file (``GPModel.save``), ``"oracle"`` for the noise-free plant
    (simulation only), or ``""`` to fit a GP at start-up on ``train_size`` simulated pours of
    data seed ``data_seed``. Actions are the grid points (0.25 rad, 0.1 s) inside
    ``[alpha_min, alpha_max] x [d_min, d_max]``, or with ``actions="continuous"`` any
    action of that box (progressive widening with ``k_action``, ``alpha_action``).
    """

    planner: str = _planner("name", default="ua-mcts-1")
    seconds: float | None = _planner(
        "seconds", high=600.0, help="planning time per decision, s (see the budget below)"
    )
    iterations: int | None = _planner(
        "iterations", help="iterations per decision; with `seconds`, whichever ends first"
    )
    h: float = _planner("h")
    tau: float = _planner("tau")
    w: float = _planner("w")
    c_uct: float = _planner("c_uct")
    max_depth: int = _planner("max_depth")
    n_rollouts: int = _planner("n_rollouts")
    gamma: float = _planner("gamma")
    delta: float = redeclare(RiskParameters, "delta", ros=True)
    model_file: str = _node(
        "",
        help="a saved model file of any registered model (`GPModel.save`, "
        "`uamcts.models.load_model`); the name of a registered model that needs no data "
        "(`oracle`, the noise-free plant); empty: fit a GP at start-up on `train_size` "
        "simulated pours",
    )
    data_seed: int = _node(0, help="data seed of that fit", integer=True, low=0)
    train_size: int = _node(40, help="pours of that fit", integer=True, low=2, high=1000)
    tolerance: float = _node(
        PouringProblemConfig.tolerance,
        help="goal tolerance, % level: done at `level >= target - tolerance`",
        low=0.0,
        high=50.0,
        low_open=True,
    )
    n_max: int = _node(
        PouringProblemConfig.n_max, help="`N_max` of the reward (eq. 9)", integer=True, low=0
    )
    mde: str = _node(PouringProblemConfig.mde, help="the MDE", choices=lambda: MDE_KINDS)
    max_actions: int = _node(10, help="pours per episode at most", integer=True, low=1)
    alpha_min: float = _node(
        DEFAULT_ALPHA_GRID[0],
        help="lowest tilt (rad): only actions inside the limits are considered (grid "
        "actions, or the box with `~actions continuous`), and nothing outside is published",
        low=0.0,
        high=math.pi,
    )
    alpha_max: float = _node(
        DEFAULT_ALPHA_GRID[-1], help="highest tilt (rad)", low=0.0, high=math.pi
    )
    d_min: float = _node(DEFAULT_D_GRID[0], help="shortest hold duration (s)", low=0.0, high=30.0)
    d_max: float = _node(DEFAULT_D_GRID[-1], help="longest hold duration (s)", low=0.0, high=30.0)
    max_age: float = _node(
        1.0, help="a measurement older than this (s) is refused", low=0.0, low_open=True
    )
    level_max: float = _node(
        LEVEL_MAX, help="a level outside `[0, level_max]` is refused", low=1.0, high=1000.0
    )
    seed: int = _node(
        0, help="planner generator seed; episode E uses `(seed, E)`", integer=True, low=0
    )
    command_timeout: float = _node(
        30.0,
        help="no answer from the robot in this time (s): plan again from the next measurement",
        low=0.0,
        low_open=True,
    )
    max_rejections: int = _node(
        3, help="refused commands in a row before the planner pauses", integer=True, low=1
    )
    actions: str = _node(
        PouringProblemConfig.actions,
        help="`grid`: the grid actions inside the limits; `continuous`: any action inside "
        "them, by progressive widening ([planners.md](planners.md))",
        choices=lambda: ACTION_KINDS,
    )
    k_action: float = _planner("k_action")
    alpha_action: float = _planner("alpha_action")

    def __post_init__(self) -> None:
        get_planner_spec(self.planner)
        if _is_zero(self.seconds):
            raise ValueError(
                "seconds must be > 0 (for no time limit, set iterations and leave seconds unset)"
            )
        if _is_zero(self.iterations):
            raise ValueError(
                "iterations must be >= 1 (for no iteration limit, leave iterations unset)"
            )
        check_budget(self.iterations, self.seconds)
        if not isinstance(self.model_file, str):
            raise TypeError(f"model_file must be a string, got {self.model_file!r}")
        check_fields(self, store=True, choices=True)
        if not self.alpha_min <= self.alpha_max:
            raise ValueError(f"alpha_min ({self.alpha_min:g}) must be <= alpha_max")
        if not self.d_min <= self.d_max:
            raise ValueError(f"d_min ({self.d_min:g}) must be <= d_max")
        if not self.alphas or not self.durations:
            raise ValueError(
                f"no grid action lies inside alpha [{self.alpha_min:g}, {self.alpha_max:g}] "
                f"rad x d [{self.d_min:g}, {self.d_max:g}] s (grid: alpha "
                f"{list(DEFAULT_ALPHA_GRID)}, d {DEFAULT_D_GRID[0]:g}..{DEFAULT_D_GRID[-1]:g})"
            )
        if self.actions == "continuous" and not (
            self.alpha_min < self.alpha_max and self.d_min < self.d_max
        ):
            raise ValueError(
                "continuous actions need alpha_min < alpha_max and d_min < d_max, got alpha "
                f"[{self.alpha_min:g}, {self.alpha_max:g}], d [{self.d_min:g}, {self.d_max:g}]"
            )

    @property
    def alphas(self) -> tuple[float, ...]:
        """The tilts of the grid inside the limits."""
        return tuple(a for a in DEFAULT_ALPHA_GRID if self.alpha_min <= a <= self.alpha_max)

    @property
    def alpha_box(self) -> tuple[float, float]:
        """The tilts of continuous actions: the limits."""
        return (self.alpha_min, self.alpha_max)

    @property
    def d_box(self) -> tuple[float, float]:
        """The hold durations of continuous actions: the limits."""
        return (self.d_min, self.d_max)

    @property
    def durations(self) -> tuple[float, ...]:
        """The hold durations of the grid inside the limits."""
        return tuple(d for d in DEFAULT_D_GRID if self.d_min <= d <= self.d_max)

    @property
    def budget(self) -> str:
        """The budget per decision in words, e.g. ``"0.5 s or 200 iterations"``."""
        parts = []
        if self.seconds is not None:
            parts.append(f"{self.seconds:g} s")
        if self.iterations is not None:
            parts.append(f"{self.iterations} iterations")
        return " or ".join(parts)

    def within_limits(self, alpha: float, d: float) -> bool:
        """Whether ``(alpha, d)`` is finite and inside the configured limits."""
        return (
            math.isfinite(alpha)
            and math.isfinite(d)
            and self.alpha_min <= alpha <= self.alpha_max
            and self.d_min <= d <= self.d_max
        )

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> PlannerSettings:
        """Settings from the given values, the defaults for the others. As on the package's
        command lines, ``iterations`` given without ``seconds`` is a pure iteration budget
        (no time limit)."""
        kw = dict(values)
        if kw.get("iterations") is not None and "seconds" not in kw:
            kw["seconds"] = None
        return cls(**kw)

    @classmethod
    def from_params(cls, get: Callable[[str, Any], Any]) -> PlannerSettings:
        """Settings from a parameter getter ``get(name, default)`` (``rospy.get_param`` of
        the private names): the parameters that are set, by :meth:`from_values`. A renamed
        parameter (:data:`~uamcts.study.migrate.CHANGES`) that is still set is refused
        (:class:`ValueError` naming the new name)."""
        for old, new in CHANGES["ros"].renamed.items():
            if get(old, _UNSET) is not _UNSET:
                raise ValueError(f"parameter ~{old} was renamed ~{new}")
        given = {name: get(name, _UNSET) for name in cls.names()}
        return cls.from_values({k: v for k, v in given.items() if v is not _UNSET})


def parameter_type(name: str) -> type:
    """The type of the node's parameter ``~name``: ``int``, ``float`` or ``str``."""
    option = next(o for f, o in declarations(PlannerSettings) if f.name == name)
    return int if option.integer else float if option.has_range else str


@dataclass(frozen=True)
class PlannerOption:
    """A planner setting that ``ros-episode`` sets: its option ``--NAME`` (dashes for
    underscores), the planner parameter ``~NAME`` and the launch argument ``NAME``; its
    type is the parameter's (:class:`PlannerSettings`)."""

    name: str
    help: str

    @property
    def flag(self) -> str:
        return "--" + self.name.replace("_", "-")

    @property
    def type(self) -> Callable[[str], Any]:
        return parameter_type(self.name)

    def default_text(self) -> str:
        """The planner node's default, for help texts (``none`` for no value)."""
        value = getattr(PlannerSettings(), self.name)
        if value is None or value == "":
            return "none"
        return f"{value:g}" if isinstance(value, float) else str(value)


PLANNER_OPTIONS: tuple[PlannerOption, ...] = (
    PlannerOption("planner", "a registered planner name"),
    PlannerOption(
        "seconds", "planning time per decision, s > 0; --iterations alone: no time limit"
    ),
    PlannerOption("iterations", "iterations per decision, >= 1"),
    PlannerOption("h", "sigmoid steepness of Alg. 3"),
    PlannerOption("tau", "softmax temperature of eq. 4"),
    PlannerOption("w", "MCTS-inflated factor"),
    PlannerOption("model_file", "GP model JSON, or 'oracle'; none: a GP fitted on simulated pours"),
    PlannerOption("max_actions", "pours per episode at most"),
    PlannerOption("tolerance", "goal tolerance, % level"),
    PlannerOption("actions", "grid, or continuous (any action inside the limits)"),
)
"""The settings ``ros-episode`` sets, in the order of its help."""


def planner_overrides(args: Any) -> dict[str, Any]:
    """The :data:`PLANNER_OPTIONS` given on a command line (``argparse`` namespace)."""
    return {
        o.name: getattr(args, o.name) for o in PLANNER_OPTIONS if getattr(args, o.name) is not None
    }
