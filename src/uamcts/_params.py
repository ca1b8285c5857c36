"""Settings fields declared once, with their option, range and ROS parameter.

A field of a frozen settings dataclass made with :func:`setting` carries an
:class:`Option` in its metadata: the help text, the flag, the allowed range of a number
(or its choices), the ROS parameter and how the field is written on a command line.
:func:`check_fields` validates an object against them (scikit-learn's
``_parameter_constraints`` in dataclass form), :func:`add_options` adds the ``argparse``
options of a class, :func:`command_words` writes the options that give an object back
and :func:`declarations` lists them (for tables of parameters), so that a new field gets
its check, its flag, its place in ``command_line`` and its row where it is declared
(``PlannerConfig``, ``ReproduceSettings``, the task and plant configurations).
"""

from __future__ import annotations

import argparse
import shlex
from collections.abc import Callable, Iterable, Mapping
from dataclasses import MISSING, Field, dataclass, field, fields, replace
from typing import Any

from uamcts._validation import check_int, check_real, range_text

__all__ = [
    "Option",
    "add_options",
    "applies",
    "check_applies",
    "check_fields",
    "check_ranges",
    "command_words",
    "declarations",
    "declare_again",
    "default_of",
    "option_of",
    "redeclare",
    "setting",
]

Text = str | Callable[[], str]
#: A bound of a range: a number, or a function of the object (a bound that depends on
#: another field, checked before: ``high=lambda c: c.onset_delay_s``).
Bound = float | Callable[[Any], float] | None


def _int(bound: float | None) -> int | None:
    return None if bound is None else int(bound)


@dataclass(frozen=True)
class Option:
    """The command-line option of a settings field.

    ``flag``: the option (default ``--name`` with dashes for underscores); ``None``, a
    field with no option of its own (a digest, read from the file the option names).
    ``help``: its help text, or a function that writes it when the parser is built (from
    the registries). ``low``/``high`` (with ``low_open``/``high_open``): the range of a
    number, checked by :func:`check_fields` (``integer``: an integer in that range; a
    bound may be a function of the object).
    ``kind``: the option's type (default the field's default's type). ``cli_default``:
    the option's default is the field's (shown in the help), else ``None`` (the field's
    default then applies unless the help names another). ``always``: written on every
    command line, not only off the default. ``omit``: a function of the settings, true
    where the field is not written. ``applies``: a function of the settings, false where
    the field does not apply (``applies_to`` says where it does, after "FLAG is for"):
    there it is not written, not among a report's settings, and a command line that sets
    it off its default is refused (:func:`check_applies`). ``shown``: a function of the
    settings, the value written instead of the field's. ``add``: whether
    :func:`add_options` adds the option (false: another field's option writes it).
    ``ros``: the ROS parameter ``~NAME`` that sets the field (``True``: the field's
    name; ``False``: none). ``why``: the reason for the default (``docs/defaults.md``).
    """

    help: Text = ""
    flag: str | None = ""
    low: Bound = None
    high: Bound = None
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
    applies: Callable[[Any], bool] | None = None
    applies_to: str = ""
    shown: Callable[[Any], Any] | None = None
    add: bool = True
    ros: str | bool = False
    why: str = ""

    def flag_of(self, name: str) -> str | None:
        if self.flag == "":
            return "--" + name.replace("_", "-")
        return self.flag

    def ros_of(self, name: str) -> str | None:
        """The ROS parameter of field ``name`` (without the ``~``), or ``None``."""
        if self.ros is False:
            return None
        return name if self.ros is True else str(self.ros)

    @property
    def has_range(self) -> bool:
        return self.integer or self.low is not None or self.high is not None

    def bounds(self, obj: Any = None) -> tuple[float | None, float | None]:
        """``(low, high)``, a bound that depends on other fields computed from ``obj``
        (without ``obj``: ``None``)."""
        low, high = (
            b(obj) if callable(b) and obj is not None else b for b in (self.low, self.high)
        )
        low, high = (None if callable(b) else b for b in (low, high))
        if self.integer:
            low, high = (None if b is None else int(b) for b in (low, high))
        return low, high

    def allowed(self, obj: Any = None) -> str:
        """The allowed values in words: ``"> 0"``, ``"an integer >= 1"``, ``"in (0, 1]"``,
        ``"one of grid, continuous"``; ``""`` for a field without a declared range."""
        if self.integer:
            low, high = self.bounds(obj)
            return "an integer " + range_text(_int(low), _int(high), False, False)
        if self.has_range:
            return range_text(*self.bounds(obj), self.low_open, self.high_open)
        if self.choices is not None:
            return "one of " + ", ".join(self.choices())
        return ""

    def check(self, name: str, value: Any, *, obj: Any = None, choices: bool = False) -> Any:
        """``value`` checked against the range (as ``check_int``/``check_real`` return it;
        ``obj``: the object whose other fields a bound depends on) or, with ``choices``,
        against the choices."""
        low, high = self.bounds(obj)
        if self.integer:
            return check_int(name, value, low=_int(low), high=_int(high))
        if self.has_range:
            return check_real(
                name, value, low=low, high=high, low_open=self.low_open, high_open=self.high_open
            )
        if choices and self.choices is not None:
            known = tuple(self.choices())
            if value not in known:
                raise ValueError(f"{name} must be one of {', '.join(known)}; got {value!r}")
        return value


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


def declarations(cls: Any) -> list[tuple[Field[Any], Option]]:
    """The declared fields of a settings class (or object) and their options, in order;
    of settings made of parts, those of the classes its ``declared_parts()`` names, each
    name once."""
    parts = getattr(cls, "declared_parts", None)
    found: dict[str, tuple[Field[Any], Option]] = {}
    for part in parts() if parts is not None else (cls,):
        for f in fields(part):
            if (o := option_of(f)) is not None:
                found.setdefault(f.name, (f, o))
    return list(found.values())


def redeclare(cls: Any, name: str, default: Any = MISSING, **changes: Any) -> Any:
    """Field ``name`` of ``cls`` declared again for another class: the same default (or
    ``default``) and option, with ``changes`` to the option (a narrower range, a help)."""
    f, o = next((f, o) for f, o in declarations(cls) if f.name == name)
    return declare_again(f, o, default, **changes)


def declare_again(f: Field[Any], o: Option, default: Any = MISSING, **changes: Any) -> Any:
    """The declared field ``f`` (option ``o``) as a new field (:func:`redeclare`)."""
    meta = {"option": replace(o, **changes)}
    if default is MISSING and f.default_factory is not MISSING:
        return field(default_factory=f.default_factory, compare=f.compare, metadata=meta)
    value = f.default if default is MISSING else default
    return field(default=value, compare=f.compare, metadata=meta)


def check_fields(obj: Any, *, store: bool = False, choices: bool = False) -> None:
    """Check every declared field of the frozen ``obj``, in order, against its range, and
    with ``choices`` its choices; ``None`` passes where the field's type admits it (it
    means "not set"). ``store``: keep the checked values (a float given an int holds a
    float)."""
    for f, o in declarations(obj):
        if getattr(obj, f.name) is None and "None" in str(f.type):
            continue
        value = o.check(f.name, getattr(obj, f.name), obj=obj, choices=choices)
        if store:
            object.__setattr__(obj, f.name, value)


def applies(o: Option, settings: Any) -> bool:
    """Whether a field of option ``o`` applies to ``settings`` (``Option.applies``)."""
    return o.applies is None or bool(o.applies(settings))


def check_applies(settings: Any, given: Any) -> None:
    """Refuse a field that ``given`` (the command line's parsed options) sets off its
    default where it does not apply to ``settings``: ``--k-action is for --actions
    continuous ...``."""
    for f, o in declarations(settings):
        value = getattr(given, f.name, None)
        if not applies(o, settings) and value is not None and value != default_of(f):
            raise ValueError(f"{o.flag_of(f.name)} is for {o.applies_to}")


def check_ranges(obj: Any) -> None:
    """Check every number field of ``obj`` that declares a range."""
    check_fields(obj)


def default_of(f: Field[Any]) -> Any:
    """A field's default (a new one of a ``default_factory``; ``None`` for none)."""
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
    declared = {f.name: (f, o) for f, o in declarations(cls)}
    chosen = list(declared) if names is None else list(names)
    for name in chosen:
        f, o = declared[name]
        flag = o.flag_of(name)
        if name in skip or flag is None or not o.add:
            continue
        default = default_of(f)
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
    set (not ``None``), is written (``omit``), applies (``applies``) and differs from
    ``default``'s (or is written ``always``), as ``--flag value...``; the fields of
    ``first``, then the class's order."""
    words: list[str] = []
    front = list(first)
    declared = declarations(settings)
    declared.sort(key=lambda fo: front.index(fo[0].name) if fo[0].name in front else len(front))
    for f, o in declared:
        flag = o.flag_of(f.name)
        if flag is None or (o.omit is not None and o.omit(settings)) or not applies(o, settings):
            continue
        value = o.shown(settings) if o.shown is not None else getattr(settings, f.name)
        if value is None or (not o.always and value == getattr(default, f.name)):
            continue
        values = value if isinstance(value, (list, tuple)) else (value,)
        words.append(" ".join([flag, *map(_word, values)]))
    return words
