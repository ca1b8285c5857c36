"""What the command modules share: the help formatter and the planner-list option."""

from __future__ import annotations

import argparse
from typing import Any

from uamcts.engine.registry import planner_names

__all__ = ["Formatter", "add_command", "add_planners_option"]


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
