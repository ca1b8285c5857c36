"""``uamcts check``: verify output folders without writing anything (``docs/folders.md``)."""

from __future__ import annotations

import argparse
from typing import Any

from uamcts.cli._common import add_command

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p = add_command(
        sub,
        "check",
        "verify output folders (kind, settings, records, duplicates, model checksums); "
        "writes nothing",
    )
    p.add_argument(
        "folders", nargs="+", metavar="FOLDER", help="output folders of any uamcts command"
    )
    p.add_argument("--quiet", action="store_true", help="print the problems only")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """One line per problem on stdout, then per folder a line of what was checked; exit
    status 1 if any folder has a problem."""
    from uamcts.experiments.check import check_folder_tree
    from uamcts.experiments.folders import KINDS

    bad = 0
    for folder in args.folders:
        check = check_folder_tree(folder)
        for line in check.problems:
            print(line)
        if not args.quiet:
            for line in check.notes:
                print(f"note: {line}")
        what = KINDS[check.kind].name if check.kind else "no uamcts"
        checked = f"{check.files} files" + (
            f", {check.episodes} episodes" if check.episodes or check.kind == "reproduction" else ""
        )
        checked += " checked"
        if check.ok:
            if not args.quiet:
                print(f"{folder}: ok ({what} folder; {checked})")
        else:
            bad += 1
            n = len(check.problems)
            print(f"{folder}: {n} problem{'s' if n > 1 else ''} ({what} folder; {checked})")
    return 1 if bad else 0
