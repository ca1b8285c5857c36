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
    from uamcts.experiments.tasks import DEFAULT_TASK, get_task, task_names
    from uamcts.models import get_model_spec, model_names
    from uamcts.pouring.task import ACTION_KINDS, REWARDS

    d = ReproduceSettings()
    p = add_command(
        sub, "reproduce", "the paper's experiment: planners x models x trials (Tables I, II)"
    )
    tasks = [get_task(n) for n in task_names()]
    p.add_argument(
        "--task",
        choices=task_names(),
        default=DEFAULT_TASK,
        help="the task: " + "; ".join(f"{t.name}: {t.help}" for t in tasks),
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
    mdes = list(dict.fromkeys(k for t in tasks for k in t.mde_kinds))
    p.add_argument(
        "--mde",
        choices=mdes,
        default=None,
        help="what the MDE reports; default the task's first: "
        + "; ".join(f"{t.name}: {', '.join(t.mde_kinds)}" for t in tasks),
    )
    p.add_argument("--reward", choices=REWARDS, default=d.reward, help="reward of eq. 8")
    p.add_argument(
        "--measure",
        choices=MEASURES,
        default=d.measure,
        help="camera: the pouring task's level, the mixing task's concentration from a "
        "simulated camera image (needs OpenCV); direct: a noisy direct reading",
    )
    p.add_argument(
        "--model",
        choices=model_names(task=None),
        default=None,
        help="the planners' model, one of the task's; default "
        + ", ".join(f"{t.default_model} ({t.name})" for t in tasks)
        + ": "
        + "; ".join(
            f"{n}: {get_model_spec(n).help} ({get_model_spec(n).task})"
            for n in model_names(task=None)
        ),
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
    p.add_argument(
        "--inflation-signs",
        nargs=2,
        type=int,
        default=None,
        metavar=("S_LEVEL", "S_CONC"),
        help="--task mixing: the direction MCTS-inflated pushes the level and the "
        "concentration, each -1, 0 or 1 (docs/mixing.md); required with mcts-inflated",
    )
    p.add_argument(
        "--tolerance-y",
        type=float,
        default=d.tolerance_y,
        help="--task mixing: half width of the concentration's goal, g/l",
    )
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    import logging

    from uamcts.experiments.reproduce import ReproduceSettings, format_table2, run_reproduction
    from uamcts.experiments.tasks import get_task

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
    print(f"\n{get_task(settings.task).study().format_table1(outcome.table1)}")
    print(f"\nTable II\n{format_table2(outcome.table2)}")
    workers = outcome.workers or f"{outcome.jobs} job(s)"
    print(f"\nran {outcome.ran} episodes ({outcome.skipped} resumed) with {workers}")
    print(f"results in {outcome.out}: results.jsonl, summary.json, summary.csv, report.md")
    return 130 if outcome.interrupted else 0
