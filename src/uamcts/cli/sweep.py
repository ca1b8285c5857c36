"""``uamcts sweep``: the reproduction over planning budgets; options default to
:class:`~uamcts.experiments.settings.ReproduceSettings` (``docs/performance.md``)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from uamcts.cli._common import (
    add_backend_options,
    add_command,
    add_plant_option,
    backend_from_args,
    check_output_folder,
)
from uamcts.engine.registry import planner_names
from uamcts.experiments.backend import DEFAULT_JOBS
from uamcts.experiments.settings import ReproduceSettings
from uamcts.studies.sweep import (
    DEFAULT_BUDGETS,
    REFERENCE_BUDGET,
    format_sweep,
    run_sweep,
)

__all__ = ["add_parser", "run"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``sweep`` subcommand to an ``argparse`` subparsers object."""
    p = add_command(
        subparsers, "sweep", "the reproduction at several planning budgets (success, actions)"
    )
    p.set_defaults(func=run)
    d = ReproduceSettings()  # every default comes from here; the help shows it
    add = p.add_argument
    add(
        "--budgets",
        nargs="+",
        type=float,
        default=list(DEFAULT_BUDGETS),
        metavar="SECONDS",
        help="planning budgets per decision",
    )
    add("--trials", type=int, default=d.trials, help="trials per planner, size and budget")
    add("--sizes", nargs="+", type=int, default=list(d.sizes), metavar="N", help="GP dataset sizes")
    names = planner_names()
    add("--planners", nargs="+", choices=names, default=list(d.planners), help="planners to run")
    add("--seed", type=int, default=d.seed, help="seed of targets, plant and planners")
    add("--data-seed", type=int, default=d.data_seed, help="seed of the GP training data")
    add_backend_options(p, jobs=DEFAULT_JOBS)
    from uamcts.models import get_model_spec, model_names
    from uamcts.pouring.problem import MDE_KINDS

    add(
        "--model",
        choices=model_names(),
        default=d.model,
        help="the planners' model: "
        + "; ".join(f"{n}: {get_model_spec(n).help}" for n in model_names()),
    )
    add("--mde", choices=MDE_KINDS, default=d.mde, help="what the MDE reports")
    add_plant_option(p)
    add("--out", default="runs/sweep", help="output folder (resumable)")
    add("--quiet", action="store_true", help="no progress line")
    return p


def run(args: argparse.Namespace) -> int:
    import logging

    check_output_folder(args.out, "--out", "sweep")
    logging.getLogger("uamcts").setLevel(logging.ERROR)
    base = ReproduceSettings.from_args(args, seconds=REFERENCE_BUDGET)
    backend = backend_from_args(args)
    doc = run_sweep(
        base,
        args.out,
        args.budgets,
        jobs=args.jobs,
        progress=not args.quiet,
        plugins=tuple(getattr(args, "plugins", None) or ()),
        backend=backend,
    )
    if doc.get("interrupted"):
        return 130  # the run said what it recorded and how to resume
    print(format_sweep(doc))
    print(f"\nwrote {Path(args.out) / 'sweep.json'} and {Path(args.out) / 'sweep.png'}")
    return 0
