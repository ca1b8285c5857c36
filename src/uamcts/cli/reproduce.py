"""``uamcts reproduce``: the paper's closed-loop experiment (``docs/results.md``)."""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable, Sequence
from typing import Any

from uamcts.cli._common import (
    UsageError,
    add_backend_options,
    add_command,
    add_planners_option,
    add_plant_option,
    backend_from_args,
    check_output_folder,
)

__all__ = ["add_parser", "run"]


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
    from uamcts.experiments.reproduce import MEASURES, ReproduceSettings
    from uamcts.experiments.settings import BUILTIN_POURS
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
        "--sizes",
        nargs="+",
        type=int,
        default=None,
        metavar="N",
        help=f"training-set sizes: any of 2 to {BUILTIN_POURS} (nested subsets of the built-in "
        f"data's {BUILTIN_POURS} pours; default {' '.join(map(str, d.sizes))}); with --data, "
        "sizes of the folder's train_<n>.csv (default all); with --model FILE, the one size "
        "its runs are labelled with (default the pours it was fitted on); with a model that "
        "needs no data (oracle), the label of its one run (default 0)",
    )
    p.add_argument(
        "--data",
        metavar="DIR",
        default=None,
        help="fit the models on your own pours: a folder with train_<n>.csv (n pours each) "
        "and test.csv, the CSV format of uamcts table1 --data; the episodes run on the "
        "simulated plant (--task pouring)",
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
        type=_model_choice(model_names(task=None)),
        default=None,
        metavar="NAME|FILE",
        help="the planners' model: a saved model file (as uamcts table1 --out writes them), "
        "or one of the task's; default "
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
        default=None,
        help="with --actions continuous: a node visited N times has at most "
        f"ceil(k N^alpha) actions; k > 0 (default {d.k_action:g})",
    )
    p.add_argument(
        "--alpha-action",
        type=float,
        default=None,
        help=f"with --actions continuous: the widening exponent alpha, in (0, 1) (default "
        f"{d.alpha_action:g})",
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
    check_output_folder(args.out, "--out", "reproduction")
    # --iterations alone is a pure iteration budget; with neither, the paper's budget.
    seconds = args.seconds
    if seconds is None and args.iterations is None:
        seconds = ReproduceSettings().seconds
    overrides, notes = _sources(args)
    settings = ReproduceSettings.from_args(args, seconds=seconds, **overrides)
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


def _sources(args: argparse.Namespace) -> tuple[dict[str, Any], list[str]]:
    """The settings that say where the models come from (the sizes, the model file's or
    the data's digest, the widening parameters) and what to tell the user about them;
    a flag that does not apply is a :class:`UsageError` naming it."""
    from uamcts.experiments.settings import NO_DATA_SIZE, ReproduceSettings
    from uamcts.experiments.sources import read_model_file
    from uamcts.experiments.table1 import load_user_datasets
    from uamcts.experiments.tasks import get_task
    from uamcts.models import get_model_spec, model_names

    d = ReproduceSettings()
    widening = (("--k-action", args.k_action), ("--alpha-action", args.alpha_action))
    given = [flag for flag, value in widening if value is not None]
    if given and args.actions != "continuous":
        raise UsageError(
            f"{given[0]} is for --actions continuous (progressive widening); the grid's "
            "actions are fixed"
        )
    out: dict[str, Any] = {
        "k_action": d.k_action if args.k_action is None else args.k_action,
        "alpha_action": d.alpha_action if args.alpha_action is None else args.alpha_action,
    }
    task = get_task(args.task)
    name = task.default_model if args.model is None else args.model
    if name not in model_names(task=None):
        if args.data is not None:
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
    if args.data is not None:
        if data_free:
            raise UsageError(f"--data does not apply to --model {name}: it needs no data")
        if task.name != "pouring":
            raise UsageError("--data holds pours of the pouring task; it is not for --task mixing")
        try:
            user = load_user_datasets(args.data, args.sizes, what="--data")
        except ValueError as exc:
            raise UsageError(str(exc)) from exc
        sizes = list(user.train)
        out.update(data_sha256=user.digest, data_dir=args.data, sizes=sizes)
        return out, [
            f"data: your pours in {args.data} (sizes {', '.join(map(str, sizes))}; "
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
    out["sizes"] = list(d.sizes) if args.sizes is None else args.sizes
    return out, []
