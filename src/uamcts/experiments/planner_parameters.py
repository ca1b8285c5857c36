"""The planners' part of a reproduction's settings (:class:`PlannerParameters`): the
parameters of :class:`~uamcts.engine.config.PlannerConfig` as declared there, and those
the registered planners declare of their own (``PlannerSpec.parameters``, :func:`own_part`).
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass, field, make_dataclass
from typing import Any

from uamcts._params import check_ranges, declarations, declare_again, default_of
from uamcts.engine.config import PlannerConfig
from uamcts.engine.planners import WIDEN
from uamcts.engine.registry import OwnParameter, check_own, own_parameters, pop_own

__all__ = ["PlannerParameters", "own_part"]

#: The fields of ``PlannerConfig`` that are the run's: ``--planners`` and the budget.
_RUN = ("name", "iterations", "seconds")
#: The widening parameters apply to continuous actions only.
_CONTINUOUS: dict[str, Any] = {
    "applies": lambda s: s.actions == "continuous",
    "applies_to": "--actions continuous (progressive widening); the grid's actions are fixed",
}


def _from_config(cls: type) -> type:
    """``cls`` with ``PlannerConfig``'s fields that have an option (but the run's)."""
    for f, o in declarations(PlannerConfig):
        if f.name not in _RUN and o.flag_of(f.name) is not None:
            cls.__annotations__[f.name] = f.type
            setattr(cls, f.name, declare_again(f, o, **(_CONTINUOUS if f.name in WIDEN else {})))
    return cls


@dataclass(frozen=True)
@_from_config
class PlannerParameters:
    """The planners' part of a reproduction's settings: the fields of
    :class:`~uamcts.engine.config.PlannerConfig` besides the budget (the run's), each as
    declared there, and in ``own`` the planners' own parameters set off their defaults
    (read by name: ``parameters.toy_bonus``)."""

    own: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_ranges(self)
        declared = own_parameters()
        own = check_own(self.own).items()
        object.__setattr__(
            self, "own", {n: v for n, v in own if v != default_of(declared[n].field)}
        )

    @classmethod
    def of(cls, **params: Any) -> PlannerParameters:
        """The parameters by name (the planners' own ones go into ``own``)."""
        own = pop_own(params)
        return cls(own=own, **params)

    def __getattr__(self, name: str) -> Any:
        known = own_parameters().get(name) if not name.startswith("__") else None
        if known is None:
            raise AttributeError(f"{type(self).__name__!r} has no field {name!r}")
        return self.own.get(name, default_of(known.field))


def own_part() -> type:
    """The planners' own parameters as ``uamcts reproduce`` declares them: a dataclass of
    their fields (each name once), each of which applies where a planner that declares it
    runs (an option given off its default without one is refused)."""
    return _own_part(tuple(own_parameters().items()))


@functools.cache
def _own_part(own: tuple[tuple[str, OwnParameter], ...]) -> type:
    def declared(p: OwnParameter) -> Any:
        names = frozenset(p.planners)
        to = "--planners " + " or ".join(p.planners)
        return declare_again(
            p.field, p.option, applies=lambda s: not names.isdisjoint(s.planners), applies_to=to
        )

    return make_dataclass(
        "OwnParameters", [(n, p.field.type, declared(p)) for n, p in own], frozen=True
    )
