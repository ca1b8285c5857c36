"""``uamcts camera``: the camera simulator's example images, robustness and accuracy
tables (``docs/perception.md``)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from uamcts.cli._common import UsageError, add_command, check_output_folder

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p = add_command(
        sub, "camera", "the camera simulator: example images, robustness and accuracy tables"
    )
    p.add_argument("--examples", metavar="DIR", help="write rendered images and params.txt")
    p.add_argument("--robustness", action="store_true", help="print the robustness table")
    p.add_argument(
        "--by-level", action="store_true", help="print the measurement error by true level"
    )
    p.add_argument(
        "--concentration",
        action="store_true",
        help="print the Beer-Lambert concentration measurement's error by true concentration",
    )
    p.add_argument(
        "--concentrate", type=float, default=10.0, help="the concentrate's g/l (--concentration)"
    )
    p.add_argument("--n-per-level", type=int, default=5, help="images per level and condition")
    p.add_argument("--seed", type=int, default=0, help="seed of the rendered scenes' noise")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    from uamcts.pouring import camera

    if not (args.examples or args.robustness or args.by_level or args.concentration):
        print(
            "uamcts: error: nothing to do: give --examples DIR, --robustness, --by-level "
            "and/or --concentration",
            file=sys.stderr,
        )
        return 2
    check_output_folder(args.examples, "--examples", "camera-examples")
    if args.n_per_level < 1:
        raise UsageError(f"--n-per-level must be an integer >= 1, got {args.n_per_level}")
    if args.by_level:
        print("| true level | mean error | max abs error | no blob |")
        print("|---|---|---|---|")
        for lv, mean, mx, none in camera.accuracy_by_level(
            n_per_level=args.n_per_level, seed=args.seed
        ):
            print(f"| {lv:g} | {mean:+.2f} | {mx:.2f} | {none} |")
    if args.concentration:
        if not (0.0 < args.concentrate <= 1000.0):
            raise UsageError(f"--concentrate must be in (0, 1000] g/l, got {args.concentrate}")
        acc = camera.concentration_accuracy(args.n_per_level, args.seed, args.concentrate)
        print("| true c (g/l) | n | mean error | std | max abs error |")
        print("|---|---|---|---|---|")
        for r in acc:
            c = "all" if r.concentration is None else f"{r.concentration:g}"
            print(f"| {c} | {r.n} | {r.mean:+.3f} | {r.std:.3f} | {r.max_abs:.3f} |")
    if args.examples:
        from uamcts.experiments.folders import make_folder

        make_folder(args.examples, "camera-examples")
        for path in camera.render_example_images(args.examples, seed=args.seed).values():
            print(f"wrote {path}")
    if args.robustness:
        rows = camera.robustness_study(args.n_per_level, args.seed)
        print(camera.format_robustness_table(rows))
    return 0
