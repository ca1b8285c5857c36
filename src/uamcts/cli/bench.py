"""``uamcts bench``: planner speed beside the naive reference and the ``mcts`` package;
options default to :class:`BenchSettings` (what it prints: ``docs/performance.md``)."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from uamcts.bench.model_cost import ALL_MODELS, bench_model_names
from uamcts.bench.runner import BENCH_TASKS, BenchSettings, run_bench
from uamcts.bench.table import format_bench
from uamcts.cli._common import add_command, check_output_file
from uamcts.engine.registry import planner_names

__all__ = ["add_parser", "run"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``bench`` subcommand to an ``argparse`` subparsers object."""
    from uamcts.pouring.problem import ACTION_KINDS

    p = add_command(subparsers, "bench", "search speed of the planners against a naive reference")
    p.set_defaults(func=run)
    d = BenchSettings()  # every default comes from here; the help shows it
    add = p.add_argument
    on_off = argparse.BooleanOptionalAction
    add("--seconds", type=float, default=d.seconds, help="budget per decision")
    add(
        "--iterations",
        type=int,
        default=None,
        help="an iteration budget per decision instead of --seconds",
    )
    add(
        "--actions",
        choices=ACTION_KINDS,
        default=d.actions,
        help="continuous: every planner also with progressive widening on the continuous "
        "box, beside the grid at the same budget",
    )
    add(
        "--task",
        choices=BENCH_TASKS,
        default=d.task,
        help="mixing: every planner also on the mixing task, beside the pouring task in one run",
    )
    add("--targets", type=int, default=d.targets, help="targets; two decisions each")
    add("--sizes", nargs="+", type=int, default=list(d.sizes), metavar="N", help="GP sizes")
    names = planner_names()
    add("--planners", nargs="+", choices=names, default=list(d.planners), help="planners to time")
    add("--seed", type=int, default=d.seed, help="seed of targets and planners")
    add("--data-seed", type=int, default=d.data_seed, help="seed of the GP training data")
    add(
        "--models",
        nargs="+",
        default=list(d.models),
        metavar="NAME",
        help="models every planner also plans with, beside the GP of each size (and their "
        f"prediction cost): any of {', '.join(bench_model_names())}, or {ALL_MODELS}",
    )
    pouring_only = "(default: on for the pouring task on the grid alone; pouring only)"
    add("--naive", action=on_off, default=None, help=f"time the naive reference {pouring_only}")
    add("--mcts-package", action=on_off, default=None, help=f"time the mcts package {pouring_only}")
    add("--compiled", action=on_off, default=d.compiled, help="the compiled kernels (numba)")
    add(
        "--numpy",
        dest="compiled",
        action="store_false",
        default=argparse.SUPPRESS,
        help="the same as --no-compiled: numpy strategies only",
    )
    add("--json", action="store_true", help="print JSON instead of the table")
    add("--out", help="also write the JSON to this file")
    add("--quiet", action="store_true", help="no progress on stderr")
    return p


def run(args: argparse.Namespace) -> int:
    check_output_file(args.out, "--out")
    if args.task != BENCH_TASKS[0]:
        for flag, on in (("--naive", args.naive), ("--mcts-package", args.mcts_package)):
            if on:
                raise ValueError(
                    f"{flag} is for the pouring task only; drop it with --task {args.task}"
                )
    settings = BenchSettings(
        seconds=args.seconds,
        targets=args.targets,
        sizes=tuple(args.sizes),
        planners=tuple(args.planners),
        seed=args.seed,
        data_seed=args.data_seed,
        naive=args.naive,
        mcts_package=args.mcts_package,
        compiled=args.compiled,
        models=_models(args.models),
        iterations=args.iterations,
        actions=args.actions,
        task=args.task,
    )

    def say(msg: str) -> None:
        if not args.quiet:
            print(f"\r{msg:<70}", end="", file=sys.stderr, flush=True)

    plugins = tuple(getattr(args, "plugins", None) or ())
    result = run_bench(settings, progress=say, plugins=plugins)
    if not args.quiet:
        print(file=sys.stderr)
    text = json.dumps(result, indent=2)
    if args.out:
        with open(args.out, "w") as fh:
            fh.write(text + "\n")
    print(text if args.json else format_bench(result))
    return 0


def _models(names: list[str]) -> tuple[str, ...]:
    """``--models``: the names as given, or every model the bench can time for ``all``
    (unless a plugin registered a model of that name)."""
    every = bench_model_names()
    if ALL_MODELS in names and ALL_MODELS not in every:
        return every
    return tuple(names)
