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


class _OneLineParser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line (the flag, what is allowed and
    where the help is), exit status 2, instead of the usage text and then the error."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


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
    return parser


def _plugins_in(argv: Sequence[str]) -> list[str]:
    """The ``--plugin`` values before the command (parsed before the full parser exists)."""
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--plugin", action="append", default=[])
    known, _ = pre.parse_known_args(list(argv))
    return list(known.plugin)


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
    from uamcts.plugins import load_plugins

    args_in = list(sys.argv[1:] if argv is None else argv)
    if "--version" in args_in and set(args_in) <= {"--version", "--verbose"}:
        return _print_version(verbose="--verbose" in args_in)
    try:
        plugins = load_plugins(_plugins_in(args_in))
    except ValueError as exc:
        print(f"uamcts: error: {exc}", file=sys.stderr)
        return 2
    if plugins:  # child processes (experiment workers, launched ROS nodes) load them too
        import os

        from uamcts.plugins import ENV_VAR

        os.environ[ENV_VAR] = ",".join(plugins)
    parser = build_parser()
    args = parser.parse_args(args_in)
    args.plugins = plugins
    warnings.formatwarning = _one_line_warning
    try:
        return int(args.func(args))
    except BrokenPipeError:  # the reader of our output went away (``uamcts ... | head``)
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except (ValueError, TypeError) as exc:
        print(f"uamcts: error: {_as_typed(str(exc), parser, args)}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file or folder problem no option check caught
        where = f": {exc.filename!r}" if exc.filename else ""
        print(f"uamcts: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("uamcts: interrupted", file=sys.stderr)
        return 130
