"""The ``uamcts`` command line: one module per command, each adding its own parser.

A command module has ``add_parser(subparsers)``, which adds its subcommand and sets
``func`` to its ``run(args) -> int``. :func:`main` loads plugin modules first
(``--plugin MODULE``, ``UAMCTS_PLUGINS``), so that the option lists derive from the
registries with the plugins' planners and models in them. How to add a command:
``docs/architecture.md``.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings
from collections.abc import Sequence
from typing import NoReturn

__all__ = ["COMMANDS", "build_parser", "main"]

#: The command modules, in the order of ``uamcts --help``.
COMMANDS = (
    "demo",
    "table1",
    "plants",
    "calibrate",
    "reproduce",
    "analyze",
    "check",
    "sweep",
    "tune",
    "knob",
    "bench",
    "perceive",
    "camera",
    "ros_episode",
)


def _version() -> str:
    from uamcts import __version__

    return __version__


def _print_version(verbose: bool) -> int:
    """``uamcts --version [--verbose]``: the version, or one line per component of
    :func:`uamcts.environment.environment`."""
    if not verbose:
        print(f"uamcts {_version()}")
        return 0
    from uamcts.environment import environment

    env = environment()
    width = max(map(len, env))
    for key, value in env.items():
        print(f"{key:<{width}}  {value}")
    return 0


#: What a refused planner or model name may need, unless the folder of ``--out`` says more
#: (:func:`~uamcts.cli._common.plugin_hint`).
PLUGIN_HINT = "a planner or model of a plugin needs --plugin MODULE"
_NAMED_BY_PLUGINS = tuple(
    f"argument --{flag}: invalid choice" for flag in ("planners", "planner", "model")
)


class _OneLineParser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line (the flag, what is allowed and
    where the help is), exit status 2, instead of the usage text and then the error; the
    line has the style of every other refusal (:func:`~uamcts.cli._common.error_line`).
    A refused planner or model name adds :attr:`plugin_hint`."""

    #: Set by :func:`main` for the folder the command line names.
    plugin_hint = PLUGIN_HINT

    def error(self, message: str) -> NoReturn:
        from uamcts.cli._common import error_line

        if message.startswith(_NAMED_BY_PLUGINS):
            message = f"{message}; {self.plugin_hint}"
        self.exit(2, f"{error_line(message)} (see {self.prog} --help)\n")


class _QuietParser(argparse.ArgumentParser):
    """A parser that raises :class:`ValueError` instead of printing its errors."""

    def error(self, message: str) -> NoReturn:
        raise ValueError(message)


def build_parser() -> argparse.ArgumentParser:
    """The full parser: the global options and every command of :data:`COMMANDS`."""
    parser = _OneLineParser(
        prog="uamcts", description="Uncertainty-aware MCTS for planning with inaccurate models."
    )
    parser.add_argument(
        "--version",
        action="store_true",
        help="print the version and exit; with --verbose also the versions of the libraries "
        "underneath, the BLAS and the arithmetic fingerprint (what records state)",
    )
    parser.add_argument("--verbose", action="store_true", help="with --version: in full")
    parser.add_argument(
        "--plugin",
        action="append",
        default=[],
        metavar="MODULE",
        help="import MODULE first, to register its planners or models (repeatable; also "
        "the comma-separated environment variable UAMCTS_PLUGINS)",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"uamcts.cli.{name}").add_parser(sub)
    for command in sub.choices.values():  # main loads them from either place
        command.add_argument(
            "--plugin",
            action="append",
            dest="plugin_after_command",
            default=argparse.SUPPRESS,
            metavar="MODULE",
            help="import MODULE first, to register its planners or models (repeatable; "
            "the same as uamcts --plugin MODULE before the command)",
        )
    return parser


def _plugins_in(argv: Sequence[str]) -> list[str]:
    """The ``--plugin`` values, before or after the command (parsed before the full
    parser exists, so that its option lists have the plugins' planners and models)."""
    return list(_pre_parse(argv).plugin)


def _pre_parse(argv: Sequence[str]) -> argparse.Namespace:
    """``--plugin`` and ``--out`` wherever they stand, without the full parser."""
    pre = _QuietParser(add_help=False)
    pre.add_argument("--plugin", action="append", default=[])
    pre.add_argument("--out", default=None)
    try:
        known, _ = pre.parse_known_args(list(argv))
    except ValueError:  # a malformed line: the full parser says what is wrong
        return argparse.Namespace(plugin=[], out=None)
    return known


def _as_typed(message: str, parser: argparse.ArgumentParser, args: argparse.Namespace) -> str:
    """``message`` with a leading parameter name replaced by the option the user typed
    (``trials must be ...`` becomes ``--trials must be ...``)."""
    flags: dict[str, str] = {}
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            command = action.choices.get(getattr(args, "command", ""))
            for a in command._actions if command is not None else ():
                if a.option_strings:
                    flags.setdefault(a.dest, max(a.option_strings, key=len))
    head = message.split(" ", 1)[0]
    name = head.split("[", 1)[0]
    if name in flags and not head.startswith("-"):
        return flags[name] + message[len(name) :]
    return message


def _one_line_warning(
    message: Warning | str, category: type[Warning], *args: object, **kwargs: object
) -> str:
    return f"uamcts: warning: {message}\n"


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``uamcts`` console script. A bad value ends with one line on
    stderr and exit status 2."""
    from uamcts.cli._common import attach_negative_values, plugin_hint, print_error
    from uamcts.plugins import load_plugins

    args_in = attach_negative_values(sys.argv[1:] if argv is None else argv)
    if "--version" in args_in and set(args_in) <= {"--version", "--verbose"}:
        return _print_version(verbose="--verbose" in args_in)
    pre = _pre_parse(args_in)
    try:
        plugins = load_plugins(pre.plugin)
    except ValueError as exc:
        print_error(str(exc))
        return 2
    _OneLineParser.plugin_hint = plugin_hint(pre.out) or PLUGIN_HINT
    if plugins:  # child processes (experiment workers, launched ROS nodes) load them too
        import os

        from uamcts.plugins import ENV_VAR

        os.environ[ENV_VAR] = ",".join(plugins)
    parser = build_parser()
    args = parser.parse_args(args_in)
    if args.version:  # given beside a command: the version, not the command
        return _print_version(verbose=args.verbose)
    args.plugins = plugins
    warnings.formatwarning = _one_line_warning
    try:
        return int(args.func(args))
    except BrokenPipeError:  # the reader of our output went away (``uamcts ... | head``)
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except (ValueError, TypeError) as exc:
        hint = plugin_hint(getattr(args, "out", None))
        print_error(_as_typed(str(exc), parser, args) + (f"; {hint}" if hint else ""))
        return 2
    except OSError as exc:  # a file or folder problem no option check caught
        where = f": {exc.filename!r}" if exc.filename else ""
        print_error(f"{exc.strerror or exc}{where}")
        return 2
    except KeyboardInterrupt:
        print("uamcts: interrupted", file=sys.stderr)
        return 130
