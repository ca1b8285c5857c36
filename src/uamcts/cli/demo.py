"""``uamcts demo``: the planners on a small uncertainty trap (``README.md``)."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from uamcts.cli._common import add_command, add_planners_option
from uamcts.engine.config import check_budget
from uamcts.engine.planner import make_planner

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p = add_command(sub, "demo", "run the planners on a small uncertainty trap")
    p.add_argument("--iterations", type=int, default=400, help="iterations per planner")
    p.add_argument("--seed", type=int, default=0, help="random seed")
    add_planners_option(p)
    p.add_argument("--depth", type=int, default=2, help="depth of the printed tree (0: none)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    from uamcts.engine.examples import trap_problem

    check_budget(args.iterations, None)
    problem = trap_problem()
    print(
        "Uncertainty trap: fill from 0 into [8, 12]. Actions: +1 (exact), +5 (exact), "
        "+10 (MDE 5: looks best, modelled badly)."
    )
    print(f"{args.iterations} iterations per planner, seed {args.seed}\n")
    print(f"{'planner':<14} {'action':>7} {'N':>5} {'mean value':>11} {'tree size':>10}")
    last = None
    for name in args.planners:
        planner = make_planner(
            name, problem, iterations=args.iterations, seconds=None, rng=args.seed, keep_tree=True
        )
        action, info = planner.plan(np.array([0.0]))
        best = next(c for c in info.children if c.action_index == info.action_index)
        print(
            f"{name:<14} {action[0]:>+7.0f} {best.N:>5} {best.mean_value:>11.3f} "
            f"{info.tree_size:>10}"
        )
        last = (planner, info)
    if last is not None and args.depth > 0:
        planner, info = last
        assert info.tree is not None
        print(f"\nSearch tree of {info.planner} (depth {args.depth}):")
        print(planner.render_tree(info.tree, max_depth=args.depth))
    return 0
