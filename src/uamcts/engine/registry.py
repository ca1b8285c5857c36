"""The planner registry: every planner is registered here once, by name.

A :class:`PlannerSpec` names a planner's phase strategies (built from a
:class:`~uamcts.engine.config.PlannerConfig`), the configuration fields it reads and a
line of help (whether a strategy has a compiled kernel is the strategy's ``kernel()``).
Every list of planner names in the package (command-line choices, experiments,
benchmarks, ROS parameters) comes from :func:`planner_names`. How to add a planner:
``docs/architecture.md``.
"""

from __future__ import annotations

import warnings
import zlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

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
    "Phases",
    "PlannerSpec",
    "get_planner_spec",
    "planner_names",
    "planner_seed_key",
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
            ``(low, high)`` of a log-uniform prior (``uamcts tune``); a subset of ``reads``.
    """

    name: str
    label: str
    phases: Callable[[PlannerConfig], Phases]
    reads: tuple[str, ...]
    help: str
    paper: bool = False
    search_space: Mapping[str, tuple[float, float]] = field(default_factory=dict)


def _check(spec: PlannerSpec) -> None:
    from uamcts.engine.config import PlannerConfig

    if not spec.name or not isinstance(spec.name, str) or spec.name != spec.name.strip():
        raise ValueError(f"a planner name must be a non-empty word, got {spec.name!r}")
    unknown = sorted(set(spec.reads) - set(PlannerConfig.parameter_names()))
    if unknown:
        raise ValueError(
            f"planner {spec.name!r} reads unknown configuration fields {unknown}; "
            f"allowed: {', '.join(PlannerConfig.parameter_names())}"
        )
    for key, bounds in spec.search_space.items():
        ok = len(bounds) == 2 and 0.0 < float(bounds[0]) < float(bounds[1])
        if key not in spec.reads or not ok:
            raise ValueError(
                f"search_space of planner {spec.name!r}: {key!r} must be a field it reads with "
                f"bounds 0 < low < high, got {bounds!r}"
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
