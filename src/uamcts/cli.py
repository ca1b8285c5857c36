"""The ``uamcts`` command line: a thin layer over the package."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np

from uamcts.engine.planner import make_planner
from uamcts.engine.registry import planner_names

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


def _cmd_table1(args: argparse.Namespace) -> int:
    import logging

    from uamcts.experiments.table1 import (
        fit_models,
        format_table1,
        load_datasets,
        save_datasets,
        table1,
        table1_over_seeds,
    )
    from uamcts.pouring.data import make_paper_datasets

    logging.getLogger("uamcts").setLevel(logging.ERROR)  # warnings are listed below
    plant_config = None
    if args.pour_std is not None:
        from uamcts.pouring.plant import PlantConfig

        plant_config = PlantConfig(discharge_rel_std=args.pour_std, glug_cap_rel_std=args.pour_std)
    if args.data:
        train, test = load_datasets(args.data)
        source = f"pours from {args.data}"
    else:
        data = make_paper_datasets(args.seed, plant_config)
        train, test = data.train, data.test
        source = f"pours from the simulated plant, data seed {args.seed}"
        if args.out:
            for path in save_datasets(data, args.out):
                print(f"wrote {path}")
    models = fit_models(train)
    rows = table1(models, test)
    spread = None
    if args.seeds > 1 and not args.data:
        spread = table1_over_seeds(range(args.seed, args.seed + args.seeds), plant_config)
    print(f"Table I: GP test MSE on {rows[0].n_test} test pours, (% level)^2 ({source})\n")
    print(format_table1(rows, spread))
    warned = [(r.dataset_size, w) for r in rows for w in r.fit_warnings]
    if warned:
        print("\nGP fit warnings:")
        for n, w in warned:
            print(f"  {n}-point GP: {w}")
    if args.out:
        from pathlib import Path

        for size, model in models.items():
            path = model.save(Path(args.out) / f"gp_{size}.json")
            print(f"wrote {path}")
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    import logging

    from uamcts.experiments.reproduce import (
        ReproduceSettings,
        format_table2,
        run_reproduction,
    )
    from uamcts.experiments.table1 import format_table1

    logging.getLogger("uamcts").setLevel(logging.ERROR)  # fit warnings go to the report
    # --iterations alone is a pure iteration budget; with neither, the paper's 0.5 s.
    seconds = args.seconds
    if seconds is None and args.iterations is None:
        seconds = 0.5
    settings = ReproduceSettings(
        trials=args.trials,
        seconds=seconds,
        iterations=args.iterations,
        seed=args.seed,
        data_seed=args.data_seed,
        planners=tuple(args.planners),
        sizes=tuple(args.sizes),
        h=args.h,
        tau=args.tau,
        w=args.w,
        mde=args.mde,
        reward=args.reward,
        measure=args.measure,
        model=args.model,
    )
    outcome = run_reproduction(settings, args.out, jobs=args.jobs, progress=not args.quiet)
    print(f"\nTable I: GP test MSE, (% level)^2\n{format_table1(outcome.table1)}")
    print(f"\nTable II\n{format_table2(outcome.table2)}")
    print(f"\nran {outcome.ran} episodes ({outcome.skipped} resumed) with {outcome.jobs} job(s)")
    print(f"results in {outcome.out}: results.jsonl, summary.json, summary.csv, report.md")
    return 130 if outcome.interrupted else 0


def _cmd_analyze(args: argparse.Namespace) -> int:
    from uamcts.experiments.analysis import compare_runs, diagnose, format_diagnosis, read_run

    if args.compare:
        print(compare_runs(args.folders))
        return 0
    for folder in args.folders:
        settings, records = read_run(folder)
        print(
            f"{folder}: {len(records)} episodes, mde={settings.get('mde')}, "
            f"model={settings.get('model', 'gp')}"
        )
        print(format_diagnosis(diagnose(records), str(settings.get("mde"))))
        print()
    return 0


def _triple(text: str) -> tuple[int, ...]:
    parts = text.replace(",", " ").split()
    try:
        return tuple(int(p) for p in parts)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected integers like 0,100,40, got {text!r}") from exc


def _cmd_perceive(args: argparse.Namespace) -> int:
    from uamcts.pouring.perception import NoLiquidFound, perceive_image, write_stage_panel

    try:
        level, debug = perceive_image(
            args.image,
            args.roi,
            args.hsv_low,
            args.hsv_high,
            full_path=args.full,
            ar_full=args.ar_full,
            blur_ksize=args.blur,
            ar_empty=args.ar_empty,
            min_area=args.min_area,
        )
    except NoLiquidFound as exc:
        print(f"uamcts: no liquid found: {exc}", file=sys.stderr)
        return 3
    print(f"level: {level:.2f} %  (bounding box aspect ratio {debug.aspect_ratio:.4f})")
    if args.panel:
        write_stage_panel(debug, args.panel)
        print(f"wrote {args.panel}")
    return 0


def _cmd_camera(args: argparse.Namespace) -> int:
    from uamcts.pouring import camera

    if args.examples:
        for path in camera.render_example_images(args.examples, seed=args.seed).values():
            print(f"wrote {path}")
    if args.robustness:
        rows = camera.robustness_study(args.n_per_level, args.seed)
        print(camera.format_robustness_table(rows))
    if not (args.examples or args.robustness):
        print("nothing to do: give --examples DIR and/or --robustness", file=sys.stderr)
        return 2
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
        "--planners",
        nargs="+",
        choices=planner_names(),
        default=list(planner_names(paper=True)),
        help="planners to run",
    )
    demo.add_argument("--depth", type=int, default=2, help="depth of the printed tree (0: none)")
    demo.set_defaults(func=_cmd_demo)

    t1 = sub.add_parser("table1", help="fit the four GPs and print Table I beside the paper's")
    t1.add_argument("--seed", type=int, default=0, help="data seed of the simulated pours")
    t1.add_argument(
        "--seeds", type=int, default=1, help="also show the spread over this many data seeds"
    )
    t1.add_argument(
        "--data", help="folder with train_40/20/10/5.csv and test.csv instead of the plant"
    )
    t1.add_argument("--out", help="write the data sets and fitted models (JSON) to this folder")
    t1.add_argument(
        "--pour-std",
        type=float,
        help="pour-to-pour variability of the plant (relative std of the discharge "
        "coefficient and the glug cap; default 0.10), for the calibration study",
    )
    t1.set_defaults(func=_cmd_table1)

    rep = sub.add_parser(
        "reproduce", help="the paper's experiment: planners x models x trials (Tables I, II)"
    )
    rep.add_argument("--trials", type=int, default=30, help="trials per planner and model")
    rep.add_argument(
        "--seconds",
        type=float,
        default=None,
        help="planning time per decision (default 0.5 s, the paper's, unless --iterations "
        "is given alone)",
    )
    rep.add_argument(
        "--iterations",
        type=int,
        default=None,
        help="iterations per decision (alone: a machine-independent budget; with --seconds: "
        "whichever ends first)",
    )
    rep.add_argument("--seed", type=int, default=0, help="seed of targets, plant and planners")
    rep.add_argument("--data-seed", type=int, default=0, help="seed of the GP training data")
    rep.add_argument("--jobs", type=int, default=1, help="worker processes (-1: all cores)")
    rep.add_argument("--out", default="runs/reproduce", help="output folder (resumable)")
    rep.add_argument(
        "--planners", nargs="+", choices=planner_names(), default=list(planner_names(paper=True))
    )
    rep.add_argument("--sizes", nargs="+", type=int, default=[40, 20, 10, 5])
    rep.add_argument("--h", type=float, default=10.0, help="sigmoid steepness (Alg. 3)")
    rep.add_argument("--tau", type=float, default=0.1, help="softmax temperature (eq. 4)")
    rep.add_argument("--w", type=float, default=2.0, help="MCTS-inflated factor")
    rep.add_argument("--mde", choices=["variance", "std", "normalized"], default="variance")
    rep.add_argument("--reward", choices=["paper", "goal-only"], default="paper")
    rep.add_argument("--measure", choices=["direct", "camera"], default="direct")
    rep.add_argument(
        "--model",
        choices=["gp", "oracle"],
        default="gp",
        help="gp: the fitted GPs (the paper); oracle: the noise-free plant with MDE 0, "
        "the ceiling of any model",
    )
    rep.add_argument("--quiet", action="store_true", help="no progress line")
    rep.set_defaults(func=_cmd_reproduce)

    per = sub.add_parser(
        "perceive", help="measure the liquid level in an image (the paper's Sec. V-B pipeline)"
    )
    per.add_argument("image", help="BGR image file (PNG, JPEG)")
    per.add_argument("--roi", type=_triple, required=True, help="x,y,w,h of the container")
    per.add_argument("--hsv-low", type=_triple, required=True, help="H,S,V (hue 0-179)")
    per.add_argument(
        "--hsv-high", type=_triple, required=True, help="H,S,V; a lower hue than --hsv-low wraps"
    )
    per.add_argument("--full", help="image of the container filled to 100 % (calibration)")
    per.add_argument("--ar-full", type=float, help="aspect ratio of the full container")
    per.add_argument(
        "--ar-empty",
        type=float,
        default=0.0,
        help="two-point correction (0: the paper's l = 100 ar / ar_full); see docs/perception.md",
    )
    per.add_argument("--min-area", type=float, default=0.0, help="smallest blob area, pixels")
    per.add_argument("--blur", type=int, default=5, help="Gaussian blur kernel size (odd)")
    per.add_argument("--panel", help="write a PNG panel of the pipeline's stages (Fig. 2)")
    per.set_defaults(func=_cmd_perceive)

    cam = sub.add_parser("camera", help="the camera simulator: example images, robustness study")
    cam.add_argument("--examples", metavar="DIR", help="write rendered images and params.txt")
    cam.add_argument("--robustness", action="store_true", help="print the robustness table")
    cam.add_argument("--n-per-level", type=int, default=5, help="images per level and condition")
    cam.add_argument("--seed", type=int, default=0)
    cam.set_defaults(func=_cmd_camera)

    from uamcts.experiments.bench import add_bench_parser
    from uamcts.experiments.sweep import add_sweep_parser

    add_bench_parser(sub)
    add_sweep_parser(sub)

    ana = sub.add_parser("analyze", help="diagnose reproduction folders: failures and MDE quality")
    ana.add_argument("folders", nargs="+", help="output folders of `uamcts reproduce`")
    ana.add_argument(
        "--compare", action="store_true", help="success rates of the folders side by side"
    )
    ana.set_defaults(func=_cmd_analyze)
    __import__("uamcts.ros.episode", fromlist=["add_ros_parser"]).add_ros_parser(sub)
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
