"""Profile the planners' search on the pouring task with pyinstrument.

    pip install pyinstrument
    .venv/bin/python scripts/profile.py ua-mcts-0 --iterations 400     # tree growth
    .venv/bin/python scripts/profile.py mcts --seconds 0.5             # the paper's budget

Plans the benchmark's decisions (``uamcts bench``: the reproduction's first two targets,
from the empty container and from half-way) with the benchmark's GP of the given size,
``--repeats`` times each with seeds 0, 1, ..., and prints pyinstrument's call tree,
followed by the model's share of the search time and of the growing iterations.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np


def main(argv: list[str] | None = None) -> int:
    from uamcts.bench import (
        BenchSettings,
        bench_decisions,
        fit_bench_models,
        timed_task,
    )
    from uamcts.engine import _kernels
    from uamcts.engine.planner import make_planner
    from uamcts.engine.registry import planner_names

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("planner", choices=planner_names())
    p.add_argument("--size", type=int, default=40, choices=(5, 10, 20, 40), help="GP points")
    budget = p.add_mutually_exclusive_group()
    budget.add_argument("--iterations", type=int, help="iterations per decision")
    budget.add_argument("--seconds", type=float, help="seconds per decision (default 0.5)")
    p.add_argument("--repeats", type=int, default=2, help="seeds per decision (default 2)")
    p.add_argument("--numpy", action="store_true", help="without the compiled kernels")
    p.add_argument("--interval", type=float, default=1e-4, help="sampling interval, s")
    args = p.parse_args(argv)
    if args.iterations is not None and args.iterations < 1:
        p.error(f"--iterations must be >= 1, got {args.iterations}")
    if args.seconds is not None and not args.seconds > 0:
        p.error(f"--seconds must be > 0, got {args.seconds}")
    if args.repeats < 1:
        p.error(f"--repeats must be >= 1, got {args.repeats}")
    try:
        from pyinstrument import Profiler
    except ImportError:
        print("scripts/profile.py needs pyinstrument: pip install pyinstrument", file=sys.stderr)
        return 2
    seconds = 0.5 if args.iterations is None and args.seconds is None else args.seconds
    settings = BenchSettings(sizes=(args.size,))
    model = fit_bench_models(settings)[args.size]
    _kernels.set_enabled(not args.numpy)
    _kernels.warm_up()
    profiler = Profiler(interval=args.interval)
    elapsed = model_s = growth_s = 0.0
    calls = rows = 0
    profiler.start()
    for x_ref, level in bench_decisions(settings):
        for seed in range(args.repeats):
            task = timed_task(model, x_ref)
            planner = make_planner(
                args.planner, task, rng=seed, iterations=args.iterations, seconds=seconds,
                c_uct=float(np.sqrt(2.0)),
            )  # fmt: skip
            _, info = planner.plan(np.array([level]))
            elapsed += info.elapsed_s
            model_s += task.model_s
            growth_s += info.growth_s
            calls += info.model_calls
            rows += info.model_rows
    profiler.stop()
    print(profiler.output_text(unicode=False, color=False))
    print(
        f"search {elapsed:.3f} s; model {model_s:.3f} s = {100 * model_s / elapsed:.1f} % of it "
        f"and {100 * model_s / growth_s:.1f} % of the growing iterations ({growth_s:.3f} s); "
        f"{calls} model calls, {rows} rows"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
