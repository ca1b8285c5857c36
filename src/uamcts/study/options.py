"""Settings fields declared once, with their command-line option.

A field of a settings dataclass made with :func:`setting` carries an :class:`Option` in
its metadata: the help text, the flag, the allowed range of a number and how the field
is written on a command line. :func:`add_options` adds the ``argparse`` options of a
settings class from them, :func:`check_ranges` checks the numbers against their ranges
and :func:`command_words` writes the options that give a settings object back, so that
a new field gets its flag, its check and its place in ``command_line`` where it is
declared (``uamcts reproduce``: the parts of ``ReproduceSettings``, its
``declared_parts``).
"""

from __future__ import annotations

import argparse
import shlex
from collections.abc import Callable, Iterable, Mapping
from dataclasses import MISSING, Field, dataclass, field, fields
from typing import Any

from uamcts._validation import check_int, check_real

__all__ = ["Option", "add_options", "check_ranges", "command_words", "option_of", "setting"]

Text = str | Callable[[], str]


@dataclass(frozen=True)
class Option:
    """The command-line option of a settings field.

    ``flag``: the option (default ``--name`` with dashes for underscores); ``None``, a
    field with no option of its own (a digest, read from the file the option names).
    ``help``: its help text, or a function that writes it when the parser is built (from
    the registries). ``low``/``high`` (with ``low_open``/``high_open``): the range of a
    number, checked by :func:`check_ranges` (``integer``: an integer in that range).
    ``kind``: the option's type (default the field's default's type). ``cli_default``:
    the option's default is the field's (shown in the help), else ``None`` (the field's
    default then applies unless the help names another). ``always``: written on every
    command line, not only off the default. ``omit``: a function of the settings, true
    where the field is not written (it does not apply). ``shown``: a function of the
    settings, the value written instead of the field's. ``add``: whether
    :func:`add_options` adds the option (false: another field's option writes it).
    """

    help: Text = ""
    flag: str | None = ""
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    integer: bool = False
    kind: Callable[[str], Any] | None = None
    nargs: int | str | None = None
    metavar: str | tuple[str, ...] | None = None
    choices: Callable[[], Iterable[str]] | None = None
    cli_default: bool = True
    always: bool = False
    omit: Callable[[Any], bool] | None = None
    shown: Callable[[Any], Any] | None = None
    add: bool = True

    def flag_of(self, name: str) -> str | None:
        if self.flag == "":
            return "--" + name.replace("_", "-")
        return self.flag

    @property
    def has_range(self) -> bool:
        return self.integer or self.low is not None or self.high is not None


def setting(
    default: Any = MISSING, *, factory: Any = MISSING, compare: bool = True, **option: Any
) -> Any:
    """A dataclass field with ``default`` (or ``factory``) and its :class:`Option`."""
    meta = {"option": Option(**option)}
    if factory is not MISSING:
        return field(default_factory=factory, compare=compare, metadata=meta)
    return field(default=default, compare=compare, metadata=meta)


def option_of(f: Field[Any]) -> Option | None:
    """The :class:`Option` of a field, or ``None`` for a field without one."""
    opt = f.metadata.get("option")
    return opt if isinstance(opt, Option) else None


def _declared(cls: Any) -> list[tuple[Field[Any], Option]]:
    """The declared fields of a settings class or object, or of the classes its
    ``declared_parts()`` names (settings made of parts), each name once."""
    parts = getattr(cls, "declared_parts", None)
    found: dict[str, tuple[Field[Any], Option]] = {}
    for part in parts() if parts is not None else (cls,):
        for f in fields(part):
            if (o := option_of(f)) is not None:
                found.setdefault(f.name, (f, o))
    return list(found.values())


def check_ranges(obj: Any) -> None:
    """Check every number field of ``obj`` that declares a range (``None`` is left to
    the class: it means "not set")."""
    for f, o in _declared(obj):
        value = getattr(obj, f.name)
        if value is None or not o.has_range:
            continue
        if o.integer:
            low = None if o.low is None else int(o.low)
            high = None if o.high is None else int(o.high)
            check_int(f.name, value, low=low, high=high)
        else:
            check_real(
                f.name, value, low=o.low, high=o.high, low_open=o.low_open, high_open=o.high_open
            )


def _default(f: Field[Any]) -> Any:
    if f.default_factory is not MISSING:
        return f.default_factory()
    return None if f.default is MISSING else f.default


def add_options(
    parser: argparse.ArgumentParser | argparse._ArgumentGroup,
    cls: Any,
    names: Iterable[str] | None = None,
    *,
    skip: Iterable[str] = (),
    overrides: Mapping[str, Mapping[str, Any]] | None = None,
) -> None:
    """Add the options of the fields of ``cls`` (those of ``names``, in their order, or
    all but ``skip``, in the class's order); ``overrides`` gives a field's option other
    keyword arguments of ``add_argument`` (a type that only the CLI knows)."""
    declared = {f.name: (f, o) for f, o in _declared(cls)}
    chosen = list(declared) if names is None else list(names)
    for name in chosen:
        f, o = declared[name]
        flag = o.flag_of(name)
        if name in skip or flag is None or not o.add:
            continue
        default = _default(f)
        kw: dict[str, Any] = {"help": o.help() if callable(o.help) else o.help}
        if isinstance(default, (list, tuple)):
            kw["default"] = list(default) if o.cli_default else None
        else:
            kw["default"] = default if o.cli_default else None
        kind = o.kind
        if (
            kind is None
            and not isinstance(default, (str, bool, list, tuple))
            and default is not None
        ):
            kind = type(default)
        if o.integer and o.kind is None:
            kind = int
        if kind is not None:
            kw["type"] = kind
        if o.nargs is not None:
            kw["nargs"] = o.nargs
        if o.metavar is not None:
            kw["metavar"] = o.metavar
        if o.choices is not None:
            kw["choices"] = list(o.choices())
        kw.update((overrides or {}).get(name, {}))
        parser.add_argument(flag, dest=name, **kw)


def _word(value: Any) -> str:
    if isinstance(value, float):
        return repr(value)  # the shortest text that reads back as the same float
    return shlex.quote(str(value))


def command_words(settings: Any, default: Any, first: Iterable[str] = ()) -> list[str]:
    """The options that give ``settings`` back: every field with a flag whose value is
    set (not ``None``), applies (``omit``) and differs from ``default``'s (or is written
    ``always``), as ``--flag value...``; the fields of ``first``, then the class's order."""
    words: list[str] = []
    front = list(first)
    declared = _declared(settings)
    declared.sort(key=lambda fo: front.index(fo[0].name) if fo[0].name in front else len(front))
    for f, o in declared:
        flag = o.flag_of(f.name)
        if flag is None or (o.omit is not None and o.omit(settings)):
            continue
        value = o.shown(settings) if o.shown is not None else getattr(settings, f.name)
        if value is None or (not o.always and value == getattr(default, f.name)):
            continue
        values = value if isinstance(value, (list, tuple)) else (value,)
        words.append(" ".join([flag, *map(_word, values)]))
    return words
