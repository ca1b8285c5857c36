"""The ``uamcts`` command line: a thin layer over the package."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np

from uamcts.engine.planner import PLANNERS, make_planner

__all__ = ["main"]


def _cmd_demo(args: argparse.Namespace) -> int:
    from uamcts.examples import trap_problem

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


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="uamcts", description="Uncertainty-aware MCTS for planning with inaccurate models."
    )
    sub = parser.add_subparsers(dest="command", required=True)

    demo = sub.add_parser("demo", help="run the four planners on a small uncertainty trap")
    demo.add_argument("--iterations", type=int, default=400, help="iterations per planner")
    demo.add_argument("--seed", type=int, default=0, help="random seed")
    demo.add_argument(
        "--planners", nargs="+", choices=PLANNERS, default=list(PLANNERS), help="planners to run"
    )
    demo.add_argument("--depth", type=int, default=2, help="depth of the printed tree (0: none)")
    demo.set_defaults(func=_cmd_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``uamcts`` console script."""
    parser = _build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except (ValueError, TypeError) as exc:
        print(f"uamcts: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
