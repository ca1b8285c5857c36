"""``uamcts table1``: fit the four GPs and print Table I beside the paper's."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from uamcts.cli._common import UsageError, add_command, add_plant_option, check_output_folder

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p = add_command(sub, "table1", "fit the four GPs and print Table I beside the paper's")
    p.add_argument("--seed", type=int, default=0, help="data seed of the simulated pours")
    p.add_argument(
        "--seeds", type=int, default=1, help="also show the spread over this many data seeds"
    )
    p.add_argument(
        "--data",
        help="folder with train_40/20/10/5.csv and test.csv instead of the plant",
    )
    p.add_argument("--out", help="write the data sets and fitted models (JSON) to this folder")
    p.add_argument(
        "--pour-std",
        type=float,
        help="pour-to-pour variability of the plant (relative std of the discharge "
        "coefficient and the glug cap; the plant's own when not given), for the "
        "calibration study",
    )
    add_plant_option(p)
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    import logging
    import sys

    from uamcts.experiments.folders import make_folder
    from uamcts.models.gp.estimator import explain_fit_warnings
    from uamcts.pouring.data import make_paper_datasets
    from uamcts.pouring.model_fit import (
        fit_models,
        format_table1,
        load_datasets,
        save_datasets,
        table1,
        table1_over_seeds,
    )

    logging.getLogger("uamcts").setLevel(logging.ERROR)  # warnings are listed below
    check_output_folder(args.out, "--out", "table1")
    if args.seeds < 1:
        raise UsageError(f"--seeds must be an integer >= 1, got {args.seeds}")
    if args.seed < 0:
        raise UsageError(f"--seed must be an integer >= 0, got {args.seed}")
    from dataclasses import replace

    from uamcts.pouring.plants import plant_config as named_plant

    plant_config = named_plant(args.plant, "--plant")
    if args.pour_std is not None:
        if not 0.0 <= args.pour_std <= 0.3:
            raise UsageError(f"--pour-std must be in [0, 0.3], got {args.pour_std:g}")
        plant_config = replace(
            plant_config, discharge_rel_std=args.pour_std, glug_cap_rel_std=args.pour_std
        )
    if args.data:
        train, test = load_datasets(args.data)
        source = f"pours from {args.data}"
    else:
        data = make_paper_datasets(args.seed, plant_config)
        train, test = data.train, data.test
        source = f"pours from the simulated plant {args.plant!r}, data seed {args.seed}"
        if args.out:
            make_folder(args.out, "table1")
            for path in save_datasets(data, args.out):
                print(f"wrote {path}")
    models = fit_models(train)
    rows = table1(models, test)
    spread = None
    if args.seeds > 1 and not args.data:

        def progress(done: int, total: int) -> None:
            print(f"\rdata seed {done}/{total} fitted", end="", file=sys.stderr, flush=True)

        spread = table1_over_seeds(
            range(args.seed, args.seed + args.seeds), plant_config, progress=progress
        )
        print(file=sys.stderr)
    print(f"Table I: GP test MSE on {rows[0].n_test} test pours, (% level)^2 ({source})\n")
    print(format_table1(rows, spread))
    warned = [r for r in rows if r.fit_warnings]
    if warned:
        print("\nGP fit warnings, one line per model (the warnings: the model files):")
        for r in warned:
            print(f"  {r.dataset_size}-point GP: {explain_fit_warnings(list(r.fit_warnings))}")
    if args.out:
        make_folder(args.out, "table1")
        for size, model in models.items():
            path = model.save(Path(args.out) / f"gp_{size}.json")
            print(f"wrote {path}")
    return 0
