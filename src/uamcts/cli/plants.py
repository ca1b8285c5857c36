"""``uamcts plants``: Table I, the pour spread and the oracle ceiling of each named plant
beside the paper's evidence; options default to
:class:`~uamcts.studies.plant_comparison.EvidenceSettings` (``docs/plant.md``)."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from uamcts.cli._common import add_command

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    from uamcts.pouring.plants import plant_names
    from uamcts.studies.plant_comparison import EvidenceSettings

    d = EvidenceSettings()
    p = add_command(
        sub, "plants", "the paper's evidence on each named plant: Table I, pour spread, oracle"
    )
    add = p.add_argument
    add(
        "--plants",
        nargs="+",
        choices=plant_names(),
        default=list(plant_names()),
        metavar="NAME",
        help=f"plants to measure: any of {', '.join(plant_names())}",
    )
    add("--data-seeds", type=int, default=d.data_seeds, help="data seeds Table I averages over")
    add("--trials", type=int, default=d.trials, help="trials of the oracle ceiling")
    add("--iterations", type=int, default=d.iterations, help="iterations per decision")
    add("--seed", type=int, default=d.seed, help="first data seed, and seed of the trials")
    add("--pours", type=int, default=d.pours, help="states of the pour-spread measurement")
    add("--repeats", type=int, default=d.repeats, help="repeats of each pour")
    add("--jobs", type=int, default=1, help="worker processes of the oracle trials")
    add("--json", action="store_true", help="print JSON instead of the text")
    add("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    import logging
    import warnings

    from uamcts.cli._common import UsageError
    from uamcts.studies.plant_comparison import EvidenceSettings, format_evidence, plant_evidence

    logging.getLogger("uamcts").setLevel(logging.ERROR)
    if args.jobs < 1:
        raise UsageError(f"--jobs must be an integer >= 1, got {args.jobs}")
    settings = EvidenceSettings(
        data_seeds=args.data_seeds,
        trials=args.trials,
        iterations=args.iterations,
        seed=args.seed,
        pours=args.pours,
        repeats=args.repeats,
    )

    def say(msg: str) -> None:
        if not args.quiet:
            print(f"\r{msg:<70}", end="", file=sys.stderr, flush=True)

    rows = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # GP fit warnings: the point is the MSE
        for name in args.plants:
            rows.append(plant_evidence(name, settings, args.jobs, say))
    if not args.quiet:
        print(file=sys.stderr)
    if args.json:
        print(json.dumps({"settings": vars(settings), "plants": rows}, indent=2))
    else:
        print(format_evidence(rows, settings))
    return 0
