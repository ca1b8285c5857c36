"""``uamcts knob``: the planners with an MDE of known quality rho, across plants;
options default to :class:`~uamcts.studies.knob.KnobSettings` (``docs/results.md``)."""

from __future__ import annotations

import argparse
from typing import Any

from uamcts.cli._common import (
    add_backend_options,
    add_command,
    add_planners_option,
    backend_from_args,
    check_output_folder,
)

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    from uamcts.pouring.plants import plant_names
    from uamcts.studies.calibrate import fittable_models
    from uamcts.studies.knob import KnobSettings

    d = KnobSettings()
    p = add_command(
        sub,
        "knob",
        "how good must the MDE be: the planners with an MDE of known rank correlation rho",
    )
    add = p.add_argument
    add(
        "--plants",
        nargs="+",
        choices=plant_names(),
        default=list(d.plants),
        metavar="NAME",
        help=f"plants (noise levels): any of {', '.join(plant_names())}",
    )
    add(
        "--rhos",
        nargs="+",
        type=float,
        default=list(d.rhos),
        metavar="RHO",
        help="Spearman correlations of the MDE with the true error, each in [0, 1]",
    )
    add("--trials", type=int, default=d.trials, help="paired trials per cell")
    add("--iterations", type=int, default=d.iterations, help="iterations per decision")
    add("--sizes", nargs="+", type=int, default=list(d.sizes), metavar="N", help="data sizes")
    add_planners_option(p, "planners to run (mcts, the baseline, must be among them)")
    add("--seed", type=int, default=d.seed, help="seed of targets, plant noise, planners")
    add("--data-seed", type=int, default=d.data_seed, help="seed of the training data")
    add(
        "--model",
        choices=fittable_models(),
        default=d.model,
        help="the model whose mean the planners use",
    )
    add_backend_options(p)
    add("--out", default="runs/knob", help="output folder (resumable)")
    add("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    import logging

    from uamcts.studies.knob import run_knob, settings_from_args

    logging.getLogger("uamcts").setLevel(logging.ERROR)
    check_output_folder(args.out, "--out", "knob")
    settings = settings_from_args(args)
    backend = backend_from_args(args)
    try:
        summary = run_knob(
            settings,
            args.out,
            jobs=args.jobs,
            backend=backend,
            plugins=args.plugins,
            progress=not args.quiet,
            say=(lambda m: None) if args.quiet else None,
        )
    except KeyboardInterrupt:
        return 130  # the reproduction said what it recorded and how to resume
    from uamcts.studies.knob_report import format_knob

    print(format_knob(summary))
    print(f"wrote {args.out}/knob.md, knob.png and knob_summary.json")
    return 0
