"""``uamcts reproduce``: the paper's closed-loop experiment (``docs/results.md``)."""

from __future__ import annotations

import argparse
from typing import Any

from uamcts.cli._common import (
    add_backend_options,
    add_command,
    add_planners_option,
    add_plant_option,
    backend_from_args,
    check_output_folder,
)

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    from uamcts.experiments.reproduce import MEASURES, ReproduceSettings
    from uamcts.models import get_model_spec, model_names
    from uamcts.pouring.task import ACTION_KINDS, MDE_KINDS, REWARDS

    d = ReproduceSettings()
    p = add_command(
        sub, "reproduce", "the paper's experiment: planners x models x trials (Tables I, II)"
    )
    p.add_argument("--trials", type=int, default=d.trials, help="trials per planner and model")
    p.add_argument(
        "--seconds",
        type=float,
        default=None,
        help=f"planning time per decision (the paper's {d.seconds:g} s unless --iterations "
        "is given alone)",
    )
    p.add_argument(
        "--iterations",
        type=int,
        default=None,
        help="iterations per decision (alone: a machine-independent budget; with --seconds: "
        "whichever ends first)",
    )
    p.add_argument("--seed", type=int, default=d.seed, help="seed of targets, plant, planners")
    p.add_argument("--data-seed", type=int, default=d.data_seed, help="seed of the GP data")
    add_backend_options(p)
    p.add_argument("--out", default="runs/reproduce", help="output folder (resumable)")
    add_planners_option(p)
    p.add_argument(
        "--sizes", nargs="+", type=int, default=list(d.sizes), help="GP training-set sizes"
    )
    p.add_argument("--h", type=float, default=d.h, help="sigmoid steepness of Alg. 3")
    p.add_argument("--tau", type=float, default=d.tau, help="softmax temperature (eq. 4)")
    p.add_argument("--w", type=float, default=d.w, help="MCTS-inflated's inflation factor")
    p.add_argument("--mde", choices=MDE_KINDS, default=d.mde, help="what the MDE reports")
    p.add_argument("--reward", choices=REWARDS, default=d.reward, help="reward of eq. 8")
    p.add_argument(
        "--measure", choices=MEASURES, default=d.measure, help="how the level is measured"
    )
    p.add_argument(
        "--model",
        choices=model_names(),
        default=d.model,
        help="the planners' model: "
        + "; ".join(f"{n}: {get_model_spec(n).help}" for n in model_names()),
    )
    add_plant_option(p)
    p.add_argument(
        "--actions",
        choices=ACTION_KINDS,
        default=d.actions,
        help="the planners' actions: the paper's grid, or any action of the plant's limits "
        "by progressive widening (docs/planners.md)",
    )
    p.add_argument(
        "--k-action",
        type=float,
        default=d.k_action,
        help="with --actions continuous: a node visited N times has at most "
        "ceil(k N^alpha) actions; k > 0",
    )
    p.add_argument(
        "--alpha-action",
        type=float,
        default=d.alpha_action,
        help="with --actions continuous: the widening exponent alpha, in (0, 1)",
    )
    p.add_argument(
        "--mde-rho",
        type=float,
        default=None,
        metavar="RHO",
        help="replace the model's MDE by one whose rank correlation with the mean's true "
        "error is RHO in [0, 1] (the MDE-quality knob, docs/model.md)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    import logging

    from uamcts.experiments.reproduce import ReproduceSettings, format_table2, run_reproduction
    from uamcts.experiments.table1 import format_table1

    logging.getLogger("uamcts").setLevel(logging.ERROR)  # fit warnings go to the report
    check_output_folder(args.out, "--out")
    # --iterations alone is a pure iteration budget; with neither, the paper's budget.
    seconds = args.seconds
    if seconds is None and args.iterations is None:
        seconds = ReproduceSettings().seconds
    settings = ReproduceSettings.from_args(args, seconds=seconds)
    outcome = run_reproduction(
        settings,
        args.out,
        jobs=args.jobs,
        progress=not args.quiet,
        plugins=args.plugins,
        backend=backend_from_args(args),
    )
    print(f"\nTable I: test MSE of the models, (% level)^2\n{format_table1(outcome.table1)}")
    print(f"\nTable II\n{format_table2(outcome.table2)}")
    print(f"\nran {outcome.ran} episodes ({outcome.skipped} resumed) with {outcome.jobs} job(s)")
    print(f"results in {outcome.out}: results.jsonl, summary.json, summary.csv, report.md")
    return 130 if outcome.interrupted else 0
