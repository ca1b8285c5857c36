"""What the command modules share: the help formatter and the planner-list option."""

from __future__ import annotations

import argparse
from typing import Any

from uamcts.engine.registry import planner_names

__all__ = [
    "Formatter",
    "UsageError",
    "add_command",
    "add_planners_option",
    "check_input_file",
    "check_output_file",
    "check_output_folder",
]


class Formatter(argparse.HelpFormatter):
    """Shows an option's default after its help text (unless it has none, or its help
    already names it)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if (
            default is None
            or default is False
            or default == argparse.SUPPRESS
            or "%(default)" in text
            or not action.option_strings
        ):
            return text
        return text + " (default: %(default)s)"


def add_command(sub: Any, name: str, help_text: str, **kwargs: Any) -> argparse.ArgumentParser:
    """A subcommand with the package's help formatter and ``help_text`` as its one-line
    description."""
    return sub.add_parser(
        name, help=help_text, description=help_text, formatter_class=Formatter, **kwargs
    )


def add_planners_option(p: argparse.ArgumentParser, help_text: str = "planners to run") -> None:
    """``--planners``: choices and default from the planner registry (the paper's four by
    default; planners of ``--plugin`` modules can be named too)."""
    p.add_argument(
        "--planners",
        nargs="+",
        choices=planner_names(),
        default=list(planner_names(paper=True)),
        metavar="NAME",
        help=f"{help_text}: any of {', '.join(planner_names())}",
    )


class UsageError(ValueError):
    """A bad command-line value; the message names the option the user typed."""


def check_output_folder(path: str | None, flag: str) -> None:
    """Refuse an output folder that is a file, cannot be created or is not writable,
    before anything runs."""
    import os

    if path is None:
        return
    if os.path.exists(path) and not os.path.isdir(path):
        raise UsageError(f"{flag} {path!r} is a file, not a folder")
    probe = path
    while probe and not os.path.exists(probe):
        probe = os.path.dirname(probe.rstrip(os.sep)) or "."
    if os.path.exists(probe) and not os.path.isdir(probe):
        raise UsageError(f"{flag} {path!r} cannot be created: {probe!r} is a file")
    if not os.access(probe or ".", os.W_OK | os.X_OK):
        raise UsageError(f"{flag} {path!r} is not writable (no write permission on {probe!r})")


def check_output_file(path: str | None, flag: str) -> None:
    """Refuse an output file whose folder does not exist or that is a folder."""
    import os

    if path is None:
        return
    if os.path.isdir(path):
        raise UsageError(f"{flag} {path!r} is a folder; give a file name")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise UsageError(f"{flag} {path!r}: the folder {folder!r} does not exist")
    if not os.access(folder, os.W_OK):
        raise UsageError(f"{flag} {path!r}: the folder {folder!r} is not writable")


def check_input_file(path: str | None, flag: str) -> None:
    """Refuse an input file that does not exist or is a folder."""
    import os

    if path is None:
        return
    if os.path.isdir(path):
        raise UsageError(f"{flag} {path!r} is a folder, not a file")
    if not os.path.exists(path):
        raise UsageError(f"{flag} {path!r} does not exist")
