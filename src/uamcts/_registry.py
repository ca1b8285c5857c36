"""One registry of named specs, used four times: planners, models, tasks and plants.

A :class:`Registry` holds specs (frozen dataclasses with a ``name``) in a fixed order:
the built-in entries first, in the order they are declared, then the others in the
order they are registered. A built-in entry may be declared by the string
``"module:attribute"`` of its spec (as Gymnasium's ``entry_point`` strings are): it is
listed at once and imported on first use, so that what a registry lists never depends
on which modules were imported, and a layer can list a spec of a higher layer without
importing it. Where each registry declares its built-in entries:
``docs/architecture.md``.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Generic, Protocol, TypeVar

__all__ = ["Registry"]


class _Named(Protocol):
    @property
    def name(self) -> str: ...


T = TypeVar("T", bound=_Named)


class Registry(Generic[T]):
    """Specs of the class ``kind`` by name; ``what`` names one in messages (``"planner"``).

    ``builtin`` maps names to ``"module:attribute"`` of their specs (imported on first
    use); ``check(spec)`` refuses a spec before it is registered (:class:`ValueError`);
    ``hint`` ends the message of an unknown name.
    """

    def __init__(
        self,
        what: str,
        kind: type[T],
        *,
        builtin: Mapping[str, str] | None = None,
        check: Callable[[T], None] | None = None,
        hint: str = "",
    ) -> None:
        self.what, self.kind, self.check, self.hint = what, kind, check, hint
        self._entries: dict[str, T | str] = dict(builtin or {})

    def register(self, spec: T, *, replace: bool = False) -> T:
        """Add ``spec`` under its name and return it. Registering an equal spec again does
        nothing; a different spec of a registered name is refused unless ``replace``."""
        if not isinstance(spec, self.kind):
            raise TypeError(
                f"register_{self.what} takes a {self.kind.__name__}, got {type(spec).__name__}"
            )
        if spec.name in self._entries and not replace:
            if self.get(spec.name) == spec:
                return spec
            raise ValueError(f"a different {self.what} named {spec.name!r} is registered already")
        if self.check is not None:
            self.check(spec)
        self._entries[spec.name] = spec
        return spec

    def unregister(self, name: str) -> T:
        """Remove the spec called ``name`` and return it."""
        spec = self.get(name)
        del self._entries[name]
        return spec

    def names(self) -> tuple[str, ...]:
        """The registered names: the built-in ones in declared order, then the others in
        registration order (nothing is imported)."""
        return tuple(self._entries)

    def specs(self) -> tuple[T, ...]:
        """The registered specs in the order of :meth:`names`."""
        return tuple(self.get(name) for name in self._entries)

    def get(self, name: str, what: str | None = None) -> T:
        """The spec called ``name``; an unknown name raises :class:`ValueError` that calls
        the value ``what`` (the parameter or flag; default: the registry's ``what``) and
        lists the registered names."""
        entry = self._entries.get(name) if isinstance(name, str) else None
        if entry is None:
            raise ValueError(
                f"{what or self.what} must be one of {', '.join(self._entries)}; "
                f"got {name!r}{self.hint}"
            )
        if isinstance(entry, str):
            module, attr = entry.split(":")
            spec = getattr(importlib.import_module(module), attr)
            if not isinstance(spec, self.kind) or spec.name != name:
                raise TypeError(f"{entry} is not the {self.kind.__name__} of {name!r}")
            self._entries[name] = entry = spec
        return entry

    def __contains__(self, name: object) -> bool:
        return name in self._entries
