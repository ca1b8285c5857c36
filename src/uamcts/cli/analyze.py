"""``uamcts analyze``: diagnose reproduction folders (failures, search effort, MDE quality)."""

from __future__ import annotations

import argparse
from typing import Any

from uamcts.cli._common import add_command

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p = add_command(sub, "analyze", "diagnose reproduction folders: failures and MDE quality")
    p.add_argument(
        "folders",
        nargs="+",
        help="output folders of `uamcts reproduce` (with --data-seeds too: the pooled table)",
    )
    p.add_argument(
        "--compare", action="store_true", help="success rates of the folders side by side"
    )
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    from uamcts.experiments.analysis import (
        compare_runs,
        diagnose,
        format_diagnosis,
        format_paired,
        load_run,
    )
    from uamcts.experiments.folders import folder_kind
    from uamcts.studies.data_seeds import read_pooled
    from uamcts.study.tasks import DEFAULT_TASK

    if args.compare:
        print(compare_runs(args.folders))
        return 0
    for folder in args.folders:
        if folder_kind(folder) == "data-seeds":
            print(f"{read_pooled(folder)}\n")
            continue
        run = load_run(folder)
        settings, records = run.settings, run.records
        trials = settings.get("trials")
        counted = f" of {trials} trials" if isinstance(trials, int) else ""
        if run.beyond:
            counted += (
                f" (the trials of settings.json; {run.beyond} more of later trials are "
                "recorded and not counted)"
            )
        print(
            f"{folder}: {len(records)} episodes{counted}, mde={settings.get('mde')}, "
            f"model={settings.get('model', 'gp')}"
        )
        task = str(settings.get("task", DEFAULT_TASK))
        print(format_diagnosis(diagnose(records, task), str(settings.get("mde")), task))
        paired = format_paired(records)
        if paired:
            print(f"\n{paired}")
        print()
    return 0
