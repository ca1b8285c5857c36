"""``uamcts tune``: the hyperparameter study (TPE per planner and model size, then
held-out trials against the paper's values); options default to
:class:`~uamcts.studies.tune.TuneSettings` (``docs/results.md``)."""

from __future__ import annotations

import argparse
from typing import Any

from uamcts.cli._common import (
    add_backend_options,
    add_command,
    add_plant_option,
    backend_from_args,
    check_output_folder,
)

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    from uamcts.engine.registry import planner_names
    from uamcts.studies.tune import TuneSettings, tunable_planners

    d = TuneSettings()
    p = add_command(
        sub,
        "tune",
        "tune the planners' hyperparameters (Optuna), then test them on held-out trials",
    )
    p.add_argument(
        "--planners",
        nargs="+",
        choices=planner_names(),
        default=list(d.planners),
        metavar="NAME",
        help=f"planners to tune: any of {', '.join(tunable_planners())} (a planner with a "
        "search space; planners of --plugin modules too)",
    )
    p.add_argument("--sizes", nargs="+", type=int, default=list(d.sizes), help="GP sizes")
    p.add_argument("--candidates", type=int, default=d.candidates, help="TPE proposals per cell")
    p.add_argument("--tuning-trials", type=int, default=d.tuning_trials, help="trials per proposal")
    p.add_argument(
        "--held-out-trials", type=int, default=d.held_out_trials, help="trials of the test"
    )
    p.add_argument("--iterations", type=int, default=d.iterations, help="iterations/decision")
    p.add_argument("--seconds", type=float, default=d.seconds, help="seconds per decision")
    p.add_argument("--seed", type=int, default=d.seed, help="seed of the tuning trials")
    p.add_argument(
        "--held-out-seed", type=int, default=d.held_out_seed, help="seed of the held-out trials"
    )
    p.add_argument("--data-seed", type=int, default=d.data_seed, help="seed of the GP data")
    p.add_argument("--sampler-seed", type=int, default=d.sampler_seed, help="seed of TPE")
    add_backend_options(p)
    add_plant_option(p)
    p.add_argument("--out", default="runs/tune", help="output folder (resumable)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    import logging

    from uamcts.studies.tune import run_tune, settings_from_args

    logging.getLogger("uamcts").setLevel(logging.ERROR)
    check_output_folder(args.out, "--out", "tune")
    settings = settings_from_args(args)
    backend = backend_from_args(args)
    summary = run_tune(
        settings,
        args.out,
        jobs=args.jobs,
        backend=backend,
        plugins=args.plugins,
        say=(lambda m: None) if args.quiet else None,
    )
    for r in summary["rows"]:
        d = r["tuned_minus_paper"]
        lo, hi = d["ci95"]
        print(
            f"{r['planner']:<14} {r['dataset_size']:>3} pt  held out: paper's "
            f"{100 * r['held_out_paper']:3.0f} %, tuned {100 * r['held_out_tuned']:3.0f} % "
            f"({100 * d['difference']:+.0f} [{100 * lo:+.0f}, {100 * hi:+.0f}])  tuned: "
            + ", ".join(f"{k}={v:.3g}" for k, v in r["tuned"].items())
        )
    print(f"\nreport: {args.out}/tune.md")
    return 0
