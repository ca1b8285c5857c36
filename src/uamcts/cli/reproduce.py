"""``uamcts reproduce``: the paper's closed-loop experiment (``docs/results.md``)."""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from uamcts.cli._common import (
    UsageError,
    add_backend_options,
    add_command,
    backend_from_args,
    check_output_folder,
)

__all__ = ["add_parser", "run", "settings_from_args"]


def _model_choice(names: Sequence[str]) -> Callable[[str], str]:
    """``--model``'s type: a registered name, or anything that looks like a file (a path
    with a folder, a ``.json`` name or an existing file), read by :func:`_sources`."""
    known = tuple(names)

    def parse(value: str) -> str:
        if value in known or os.sep in value or value.endswith(".json") or os.path.exists(value):
            return value
        raise argparse.ArgumentTypeError(
            f"invalid choice: {value!r} (choose from {', '.join(map(repr, known))}, "
            "or give a model file)"
        )

    return parse


def add_parser(sub: Any) -> argparse.ArgumentParser:
    """``reproduce``: one option per field of ``ReproduceSettings`` (declared there, with
    its help and range; :mod:`uamcts._params`), the run's options between."""
    from uamcts._params import add_options
    from uamcts.experiments.reproduce import ReproduceSettings
    from uamcts.models import model_names

    p = add_command(
        sub, "reproduce", "the paper's experiment: planners x models x trials (Tables I, II)"
    )
    first = ("task", "trials", "seconds", "iterations", "seed", "data_seed")
    add_options(p, ReproduceSettings, first)
    add_backend_options(p)
    p.add_argument("--out", default="runs/reproduce", help="output folder (resumable)")
    model_type = {"type": _model_choice(model_names(task=None))}
    add_options(p, ReproduceSettings, skip=first, overrides={"model": model_type})
    p.add_argument(
        "--data-seeds",
        nargs="+",
        type=int,
        metavar="N|S",
        help="many draws of the data: a count N (data seeds --data-seed .. --data-seed + "
        "N - 1) or a list of data seeds; one reproduction per data seed in "
        "OUT/data-seed-S, pooled in OUT/pooled.md",
    )
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.set_defaults(func=run)
    return p


def settings_from_args(args: argparse.Namespace) -> tuple[Any, list[str]]:
    """The settings of a ``reproduce`` command line and what to tell the user about
    where its models come from (:func:`_sources`)."""
    from uamcts.experiments.reproduce import ReproduceSettings

    # --iterations alone is a pure iteration budget; with neither, the paper's budget.
    seconds = args.seconds
    if seconds is None and args.iterations is None:
        seconds = ReproduceSettings().seconds
    overrides, notes = _sources(args)
    return ReproduceSettings.from_args(args, seconds=seconds, **overrides), notes


def run(args: argparse.Namespace) -> int:
    import logging

    from uamcts.experiments.reproduce import format_table2, run_reproduction
    from uamcts.study.tasks import get_task

    logging.getLogger("uamcts").setLevel(logging.ERROR)  # fit warnings go to the report
    if args.data_seeds is not None:
        return _run_data_seeds(args)
    check_output_folder(args.out, "--out", "reproduction")
    settings, notes = settings_from_args(args)
    outcome = run_reproduction(
        settings,
        args.out,
        jobs=args.jobs,
        progress=not args.quiet,
        plugins=args.plugins,
        backend=backend_from_args(args),
    )
    for note in notes:
        print(f"\n{note}")
    print(f"\n{get_task(settings.task).study().format_table1(outcome.table1)}")
    print(f"\nTable II\n{format_table2(outcome.table2)}")
    workers = outcome.workers or f"{outcome.jobs} job(s)"
    print(f"\nran {outcome.ran} episodes ({outcome.skipped} resumed) with {workers}")
    print(f"results in {outcome.out}: results.jsonl, summary.json, summary.csv, report.md")
    return 130 if outcome.interrupted else 0


def _run_data_seeds(args: argparse.Namespace) -> int:
    from uamcts.studies.data_seeds import REPORT, data_seed_list, run_data_seeds

    seeds = data_seed_list(args.data_seeds, first=args.data_seed)
    check_output_folder(args.out, "--out", "data-seeds")
    settings, notes = settings_from_args(args)
    try:
        run_data_seeds(
            settings,
            seeds,
            args.out,
            jobs=args.jobs,
            backend=backend_from_args(args),
            plugins=args.plugins,
            progress=not args.quiet,
        )
    except KeyboardInterrupt:
        print("interrupted: the finished episodes are kept; run the same command to resume")
        return 130
    for note in notes:
        print(f"\n{note}")
    print("\n" + (Path(args.out) / REPORT).read_text().rstrip())
    return 0


def _sources(args: argparse.Namespace) -> tuple[dict[str, Any], list[str]]:
    """The settings that say where the models come from (the sizes, the model file's or
    the data's digest) and what to tell the user about them;
    a flag that does not apply is a :class:`UsageError` naming it."""
    from uamcts.experiments.settings import NO_DATA_SIZE, ReproduceSettings
    from uamcts.models import get_model_spec, model_names
    from uamcts.pouring.model_fit import load_user_datasets
    from uamcts.study.model_files import read_model_file
    from uamcts.study.tasks import get_task

    out: dict[str, Any] = {}
    task = get_task(args.task)
    name = task.default_model if args.model is None else args.model
    if name not in model_names(task=None):
        if args.data_dir is not None:
            raise UsageError(
                "--data and --model FILE exclude each other: a model file is fitted already"
            )
        features = getattr(task.study(), "n_features", None)
        try:
            loaded = read_model_file(name, task.name, features, what="--model")
        except ValueError as exc:
            raise UsageError(str(exc)) from exc
        if args.sizes is not None and len(args.sizes) != 1:
            raise UsageError(
                "--sizes must be one size with --model FILE (the label of its runs), got "
                + " ".join(map(str, args.sizes))
            )
        if args.sizes is None and loaded.rows is None:
            raise UsageError(
                f"--model {name!r} does not say how many pours it was fitted on: give the "
                "label of its runs with --sizes N"
            )
        label = args.sizes[0] if args.sizes is not None else loaded.rows
        fitted = f"fitted on {loaded.rows} pours" if loaded.rows is not None else "fitted"
        out.update(model=loaded.name, model_sha256=loaded.sha256, model_file=name, sizes=[label])
        return out, [
            f"model: the {loaded.name!r} model of {name} ({fitted}, sha256 "
            f"{loaded.sha256[:12]}...); its runs are size {label} in the tables"
        ]
    spec = get_model_spec(name)
    data_free = spec.fit is None and spec.make is not None
    if args.data_dir is not None:
        if data_free:
            raise UsageError(f"--data does not apply to --model {name}: it needs no data")
        if task.name != "pouring":
            raise UsageError("--data holds pours of the pouring task; it is not for --task mixing")
        try:
            user = load_user_datasets(args.data_dir, args.sizes, what="--data")
        except ValueError as exc:
            raise UsageError(str(exc)) from exc
        sizes = list(user.train)
        out.update(data_sha256=user.digest, data_dir=args.data_dir, sizes=sizes)
        return out, [
            f"data: your pours in {args.data_dir} (sizes {', '.join(map(str, sizes))}; "
            f"{len(user.test)} test pours; digest {user.digest[:12]}...); the episodes run on "
            f"the simulated plant {args.plant!r}"
        ]
    if data_free:
        if args.sizes is not None and len(args.sizes) != 1:
            raise UsageError(
                f"--sizes must be one size with --model {name}: it needs no data and runs "
                f"once, labelled with that size (default {NO_DATA_SIZE}); got "
                + " ".join(map(str, args.sizes))
            )
        label = NO_DATA_SIZE if args.sizes is None else args.sizes[0]
        out["sizes"] = [label]
        return out, [
            f"model {name!r} needs no data: it runs once per planner and trial, recorded "
            f"as size {label}, and there is no Table I"
        ]
    out["sizes"] = list(ReproduceSettings().sizes) if args.sizes is None else args.sizes
    return out, []
