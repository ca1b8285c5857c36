"""The planner registry: every planner is registered here once, by name.

A :class:`PlannerSpec` names a planner's phase strategies (built from a
:class:`~uamcts.engine.config.PlannerConfig`), the configuration fields it reads, the
hyperparameters it declares of its own (:func:`own_parameters`) and a line of help
(whether a strategy has a compiled kernel is the strategy's ``kernel()``).
Every list of planner names in the package (command-line choices, experiments,
benchmarks, ROS parameters) comes from :func:`planner_names`. How to add a planner:
``docs/architecture.md``.
"""

from __future__ import annotations

import dataclasses
import warnings
import zlib
from collections.abc import Callable, Mapping
from dataclasses import Field, dataclass, field
from typing import TYPE_CHECKING, Any, NamedTuple

from uamcts._params import Option, declarations, default_of
from uamcts._registry import Registry

if TYPE_CHECKING:
    from uamcts.engine.config import PlannerConfig
    from uamcts.engine.problem import Problem
    from uamcts.engine.strategies import (
        Backup,
        Expansion,
        ModelStep,
        Selection,
        Simulation,
    )
    from uamcts.engine.widening import Widening

__all__ = [
    "PLANNERS",
    "OwnParameter",
    "Phases",
    "PlannerSpec",
    "check_own",
    "get_planner_spec",
    "own_parameters",
    "planner_names",
    "planner_seed_key",
    "pop_own",
    "register_planner",
    "unregister_planner",
]


@dataclass(frozen=True)
class Phases:
    """One strategy per phase of Alg. 1; ``expand_root_first`` expands the root before
    the first iteration (the UA-MCTS-0 reference does). ``widening`` is the expansion's
    counterpart on a continuous action space (:mod:`uamcts.engine.widening`); a planner
    without one plans on finite action tables only. ``view`` builds the problem the
    search runs on from the user's (``ua-risk``'s :class:`~uamcts.engine.risk.RiskView`);
    it has a method ``lift(state)`` taking a state of the user's problem to its own."""

    model_step: ModelStep
    selection: Selection
    expansion: Expansion
    simulation: Simulation
    backup: Backup
    expand_root_first: bool = False
    widening: Widening | None = None
    view: Callable[[Problem], Any] | None = None


@dataclass(frozen=True)
class PlannerSpec:
    """A registered planner.

    Attributes:
        name: the name users type (``make_planner(name, ...)``, ``--planners``).
        label: the name in tables and figures (the paper's, e.g. ``"UA-MCTS-1"``).
        phases: builds the phase strategies from a configuration.
        reads: the :class:`PlannerConfig` fields the phases read.
        help: one line: what differs from plain MCTS.
        paper: one of the four planners of the paper (the default of every experiment).
        search_space: the hyperparameters a tuning study varies, each with the bounds
            ``(low, high)`` of a log-uniform prior (``uamcts tune``); among ``reads`` and
            ``parameters``.
        calibrated: the planner plans on the model's predictive distribution
            (``Problem.predictive``): an experiment gives it the calibrated form of its
            model (``uamcts.models.calibrated``), when the task can calibrate one.
        parameters: hyperparameters of its own, beyond :class:`PlannerConfig`'s: a frozen
            dataclass whose fields are declared with ``uamcts.setting(default, help=...,
            low=..., high=...)``. The phases read their values from ``cfg.own[NAME]``;
            each becomes an option ``--NAME`` of ``uamcts reproduce``. A name another
            planner declares too must have the same declaration (it is one option).
    """

    name: str
    label: str
    phases: Callable[[PlannerConfig], Phases]
    reads: tuple[str, ...]
    help: str
    paper: bool = False
    search_space: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    parameters: type | None = None
    calibrated: bool = False


class OwnParameter(NamedTuple):
    """A hyperparameter that planners declare of their own: its field (name, default),
    its option (help, range) and the planners that declare it."""

    field: Field[Any]
    option: Option
    planners: tuple[str, ...]


def _own(spec: PlannerSpec) -> list[tuple[Field[Any], Option]]:
    return declarations(spec.parameters) if spec.parameters is not None else []


def own_parameters(*, besides: str = "") -> dict[str, OwnParameter]:
    """The hyperparameters the registered planners (but ``besides``) declare of their
    own (``PlannerSpec.parameters``), by name, in registration order."""
    out: dict[str, OwnParameter] = {}
    for spec in PLANNERS.specs():
        for f, o in _own(spec) if spec.name != besides else ():
            known = out.get(f.name)
            out[f.name] = OwnParameter(f, o, (*(known.planners if known else ()), spec.name))
    return out


def pop_own(params: dict[str, Any]) -> dict[str, Any]:
    """Take the planners' own parameters (and an ``own`` mapping of them) out of
    ``params``, parameters given by name."""
    own = own_parameters()
    return {**params.pop("own", {}), **{n: params.pop(n) for n in own if n in params}}


def check_own(values: Mapping[str, Any]) -> dict[str, Any]:
    """``values`` of planners' own parameters by name, each checked against its range."""
    declared = own_parameters()
    unknown = sorted(set(values) - set(declared))
    if unknown:
        raise TypeError(
            f"unknown planner parameter(s) {', '.join(unknown)}; the planners declare "
            f"{', '.join(declared) or 'none of their own'}"
        )
    return {n: declared[n].option.check(n, v) for n, v in values.items()}


def _check(spec: PlannerSpec) -> None:
    from uamcts.engine.config import PlannerConfig

    if not spec.name or not isinstance(spec.name, str) or spec.name != spec.name.strip():
        raise ValueError(f"a planner name must be a non-empty word, got {spec.name!r}")
    config = [n for n in PlannerConfig.parameters() if n != "name"]
    unknown = sorted(set(spec.reads) - set(config))
    if unknown:
        raise ValueError(
            f"planner {spec.name!r} reads unknown configuration fields {unknown}; "
            f"allowed: {', '.join(config)}"
        )
    if spec.parameters is not None and (
        not dataclasses.is_dataclass(spec.parameters)
        or len(_own(spec)) != len(dataclasses.fields(spec.parameters))
    ):
        raise ValueError(
            f"parameters of planner {spec.name!r} must be a dataclass whose fields are "
            f"declared with uamcts.setting(default, help=..., ...), got {spec.parameters!r}"
        )
    others = own_parameters(besides=spec.name)
    for f, o in _own(spec):
        known = others.get(f.name)
        if f.name in {g.name for g in dataclasses.fields(PlannerConfig)}:
            raise ValueError(
                f"planner {spec.name!r} declares a parameter {f.name!r} of its own, but "
                f"PlannerConfig has it: name it in reads instead"
            )
        if known is not None and (default_of(known.field), known.option) != (default_of(f), o):
            raise ValueError(
                f"planner {spec.name!r} declares parameter {f.name!r} otherwise than planner "
                f"{known.planners[0]!r} does: one name, one declaration (default, help, "
                "range), whose option the planners share"
            )
    own = [f.name for f, _ in _own(spec)]
    for key, bounds in spec.search_space.items():
        ok = len(bounds) == 2 and 0.0 < float(bounds[0]) < float(bounds[1])
        if key not in (*spec.reads, *own) or not ok:
            raise ValueError(
                f"search_space of planner {spec.name!r}: {key!r} must be a field it reads "
                f"or a parameter of its own, with bounds 0 < low < high, got {bounds!r}"
            )


#: The planners by name; the paper's four are registered by :mod:`uamcts.engine.planners`.
PLANNERS: Registry[PlannerSpec] = Registry(
    "planner",
    PlannerSpec,
    check=_check,
    hint=(
        " (a planner from a plugin module needs that module imported first, e.g. --plugin MODULE)"
    ),
)
_WARNED: set[str] = set()

#: Add a planner (``replace=True``: in place of a different one of the same name).
register_planner = PLANNERS.register
#: Remove a planner and return its spec.
unregister_planner = PLANNERS.unregister
#: The planner ``name``; an unknown one raises :class:`ValueError` calling it ``what``.
get_planner_spec = PLANNERS.get


def planner_names(*, paper: bool = False) -> tuple[str, ...]:
    """The registered planner names in registration order (``paper=True``: only the
    paper's four, in the paper's order)."""
    return tuple(s.name for s in PLANNERS.specs() if s.paper or not paper)


def planner_seed_key(name: str) -> int:
    """A number that identifies a planner in seed sequences, the same in every process:
    the paper's planners count 0-3 in the paper's order; any other planner takes a
    checksum of its name (registration order may differ between processes)."""
    get_planner_spec(name)
    paper = planner_names(paper=True)
    if name in paper:
        return paper.index(name)
    return 16 + zlib.crc32(name.encode("utf-8"))


def warn_no_kernel(spec: PlannerSpec) -> None:
    """Say once per planner that it runs without a compiled kernel."""
    if spec.name in _WARNED:
        return
    _WARNED.add(spec.name)
    warnings.warn(
        f"planner {spec.name!r} has no compiled kernel: it runs on the numpy strategies "
        "(the same trees, slower search)",
        RuntimeWarning,
        stacklevel=3,
    )
