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

from uamcts._validation import check_int, check_real
from uamcts.engine.config import MAX_K_ACTION, PlannerConfig, check_budget
from uamcts.engine.registry import get_planner_spec
from uamcts.pouring.plant import DEFAULT_ALPHA_GRID, DEFAULT_D_GRID
from uamcts.pouring.task import ACTION_KINDS, MDE_KINDS, PouringTaskConfig
from uamcts.ros.protocol import LEVEL_MAX
from uamcts.study.migrate import CHANGES

__all__ = [
    "PLANNER_OPTIONS",
    "PlannerOption",
    "PlannerSettings",
    "planner_overrides",
]


_UNSET = object()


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

    planner: str = "ua-mcts-1"
    seconds: float | None = PlannerConfig.seconds
    iterations: int | None = None
    h: float = PlannerConfig.h
    tau: float = PlannerConfig.tau
    w: float = PlannerConfig.w
    c_uct: float = PlannerConfig.c_uct
    max_depth: int = PlannerConfig.max_depth
    n_rollouts: int = PlannerConfig.n_rollouts
    gamma: float = PlannerConfig.gamma
    model_file: str = ""
    data_seed: int = 0
    train_size: int = 40
    tolerance: float = PouringTaskConfig.tolerance
    n_max: int = PouringTaskConfig.n_max
    mde: str = PouringTaskConfig.mde
    max_actions: int = 10
    alpha_min: float = DEFAULT_ALPHA_GRID[0]
    alpha_max: float = DEFAULT_ALPHA_GRID[-1]
    d_min: float = DEFAULT_D_GRID[0]
    d_max: float = DEFAULT_D_GRID[-1]
    max_age: float = 1.0
    level_max: float = LEVEL_MAX
    seed: int = 0
    command_timeout: float = 30.0
    max_rejections: int = 3
    actions: str = PouringTaskConfig.actions
    k_action: float = PlannerConfig.k_action
    alpha_action: float = PlannerConfig.alpha_action

    def __post_init__(self) -> None:
        def put(name: str, value: Any) -> None:
            object.__setattr__(self, name, value)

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
        if self.seconds is not None:
            put("seconds", check_real("seconds", self.seconds, low=0.0, high=600.0))
        if self.iterations is not None:
            put("iterations", check_int("iterations", self.iterations, low=1))
        put("h", check_real("h", self.h, low=0.0))
        put("tau", check_real("tau", self.tau, low=0.0, low_open=True))
        put("w", check_real("w", self.w, low=0.0))
        put("c_uct", check_real("c_uct", self.c_uct, low=0.0, low_open=True))
        put("max_depth", check_int("max_depth", self.max_depth, low=1))
        put("n_rollouts", check_int("n_rollouts", self.n_rollouts, low=1))
        put("gamma", check_real("gamma", self.gamma, low=0.0, high=1.0, low_open=True))
        if not isinstance(self.model_file, str):
            raise TypeError(f"model_file must be a string, got {self.model_file!r}")
        put("data_seed", check_int("data_seed", self.data_seed, low=0))
        put("train_size", check_int("train_size", self.train_size, low=2, high=1000))
        put("tolerance", check_real("tolerance", self.tolerance, low=0.0, high=50.0, low_open=True))
        put("n_max", check_int("n_max", self.n_max, low=0))
        if self.mde not in MDE_KINDS:
            raise ValueError(f"mde must be one of {', '.join(MDE_KINDS)}; got {self.mde!r}")
        put("max_actions", check_int("max_actions", self.max_actions, low=1))
        for name in ("alpha_min", "alpha_max"):
            put(name, check_real(name, getattr(self, name), low=0.0, high=math.pi))
        for name in ("d_min", "d_max"):
            put(name, check_real(name, getattr(self, name), low=0.0, high=30.0))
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
        put("max_age", check_real("max_age", self.max_age, low=0.0, low_open=True))
        put("level_max", check_real("level_max", self.level_max, low=1.0, high=1000.0))
        put("seed", check_int("seed", self.seed, low=0))
        put(
            "command_timeout",
            check_real("command_timeout", self.command_timeout, low=0.0, low_open=True),
        )
        put("max_rejections", check_int("max_rejections", self.max_rejections, low=1))
        if self.actions not in ACTION_KINDS:
            raise ValueError(
                f"actions must be one of {', '.join(ACTION_KINDS)}; got {self.actions!r}"
            )
        put(
            "k_action",
            check_real("k_action", self.k_action, low=0.0, high=MAX_K_ACTION, low_open=True),
        )
        put(
            "alpha_action",
            check_real(
                "alpha_action", self.alpha_action, low=0.0, high=1.0, low_open=True, high_open=True
            ),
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


@dataclass(frozen=True)
class PlannerOption:
    """A planner setting that ``ros-episode`` sets: its option ``--NAME`` (dashes for
    underscores), the planner parameter ``~NAME`` and the launch argument ``NAME``."""

    name: str
    type: Callable[[str], Any]
    help: str

    @property
    def flag(self) -> str:
        return "--" + self.name.replace("_", "-")

    def default_text(self) -> str:
        """The planner node's default, for help texts (``none`` for no value)."""
        value = getattr(PlannerSettings(), self.name)
        if value is None or value == "":
            return "none"
        return f"{value:g}" if isinstance(value, float) else str(value)


PLANNER_OPTIONS: tuple[PlannerOption, ...] = (
    PlannerOption("planner", str, "a registered planner name"),
    PlannerOption(
        "seconds", float, "planning time per decision, s > 0; --iterations alone: no time limit"
    ),
    PlannerOption("iterations", int, "iterations per decision, >= 1"),
    PlannerOption("h", float, "sigmoid steepness of Alg. 3"),
    PlannerOption("tau", float, "softmax temperature of eq. 4"),
    PlannerOption("w", float, "MCTS-inflated factor"),
    PlannerOption(
        "model_file", str, "GP model JSON, or 'oracle'; none: a GP fitted on simulated pours"
    ),
    PlannerOption("max_actions", int, "pours per episode at most"),
    PlannerOption("tolerance", float, "goal tolerance, % level"),
    PlannerOption("actions", str, "grid, or continuous (any action inside the limits)"),
)
"""The settings ``ros-episode`` sets, in the order of its help."""


def planner_overrides(args: Any) -> dict[str, Any]:
    """The :data:`PLANNER_OPTIONS` given on a command line (``argparse`` namespace)."""
    return {
        o.name: getattr(args, o.name) for o in PLANNER_OPTIONS if getattr(args, o.name) is not None
    }
