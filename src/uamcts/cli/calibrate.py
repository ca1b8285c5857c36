"""``uamcts calibrate``: how well each model's MDE tracks its error on held-out pours;
options default to :class:`CalibrateSettings` (what it prints: ``docs/model.md``)."""

from __future__ import annotations

import argparse
import json
import logging
import sys
from typing import Any

from uamcts.cli._common import add_command, add_plant_option
from uamcts.studies import calibrate as study

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    d = study.CalibrateSettings()
    p = add_command(
        sub,
        "calibrate",
        "score each model's MDE against its error on held-out pours (MSE, Spearman, AUROC, "
        "NLL) and its intervals' coverage, raw and calibrated",
    )
    add = p.add_argument
    add(
        "--models",
        nargs="+",
        metavar="NAME",
        help="models to fit and score (default: all that can be fitted): any of "
        + ", ".join(study.fittable_models()),
    )
    add("--sizes", nargs="+", type=int, default=list(d.sizes), metavar="N", help="training sizes")
    add("--data-seed", type=int, default=d.data_seed, help="seed of the simulated pours")
    add(
        "--data",
        help="folder with train_40/20/10/5.csv and test.csv: score on its test.csv instead of "
        "the plant's held-out pours",
    )
    add(
        "--n-eval",
        type=int,
        default=d.n_eval,
        help="held-out pours of the simulated plant (ignored with --data)",
    )
    add(
        "--tolerance",
        type=float,
        default=d.tolerance,
        help="an absolute error above this (%% level) counts as large, for the AUROC",
    )
    add("--seed", type=int, default=d.seed, help="seed of the fits (bootstrap, folds, restarts)")
    add_plant_option(p)
    add("--json", action="store_true", help="print JSON instead of the table")
    add("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    logging.getLogger("uamcts").setLevel(logging.ERROR)  # fit warnings would only repeat
    settings = study.CalibrateSettings.from_args(args)

    def progress(done: int, total: int, what: str) -> None:
        if not args.quiet:
            print(f"\r{f'fitted {done}/{total}: {what}':<70}", end="", file=sys.stderr, flush=True)

    result = study.calibrate(settings, progress=progress)
    if not args.quiet:
        print(file=sys.stderr)
    if args.json:
        print(json.dumps(study.calibration_json(settings, result), indent=2))
    else:
        print(study.format_calibration(result, settings.tolerance))
    return 0
