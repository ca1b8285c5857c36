"""How much the GP fits depend on the BLAS kernels: fit under two kernel sets, compare.

    OPENBLAS_CORETYPE=Haswell     .venv/bin/python scripts/blas_sensitivity.py fit a.json
    OPENBLAS_CORETYPE=Sandybridge .venv/bin/python scripts/blas_sensitivity.py fit b.json
    .venv/bin/python scripts/blas_sensitivity.py compare a.json b.json
    .venv/bin/python scripts/blas_sensitivity.py episodes runs/quick runs/quick-sandybridge

``fit`` fits the reproduction's GPs (40, 20, 10, 5 points) for data seeds 0 to
``--data-seeds - 1`` and writes their hyperparameters and their predictions (mean and
variance) on a grid of levels and actions. ``compare`` prints, per hyperparameter and
for the predictions, the largest relative difference between the two files and how many
models differ at all. ``episodes`` compares two reproduction folders of the same
settings made under different kernels: per planner, the paired episodes whose pours
differ and those whose verdict differs (``docs/reproducibility.md``).
"""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path

import numpy as np


def fit(out: Path, data_seeds: int) -> None:
    from uamcts.environment import environment
    from uamcts.pouring.model_fit import fit_paper_models

    logging.disable(logging.WARNING)
    level, alpha, d = np.meshgrid(
        np.linspace(0.0, 90.0, 31), np.arange(1.5, 2.3, 0.25), np.arange(0.1, 1.55, 0.1)
    )
    Z = np.c_[level.ravel(), alpha.ravel(), d.ravel()]
    doc: dict[str, object] = {"environment": environment(), "models": {}}
    for seed in range(data_seeds):
        for size, model in fit_paper_models(seed, (40, 20, 10, 5))[1].items():
            mean, var = model.predict_mean_var(Z)
            doc["models"][f"{seed}/{size}"] = {  # type: ignore[index]
                "hyperparameters": model.to_dict()["content"]["hyperparameters"],
                "mean": mean.tolist(),
                "variance": var.tolist(),
            }
    out.write_text(json.dumps(doc))


def compare(a_path: Path, b_path: Path) -> None:
    a, b = (json.loads(Path(p).read_text()) for p in (a_path, b_path))
    print("A:", a["environment"]["blas"], a["environment"]["arithmetic"])
    print("B:", b["environment"]["blas"], b["environment"]["arithmetic"])
    worst: dict[str, float] = {}
    differ: dict[str, int] = {}
    for key, ma in a["models"].items():
        mb = b["models"][key]
        pairs = {f"hyperparameter {k}": (v, mb["hyperparameters"][k])
                 for k, v in ma["hyperparameters"].items()}  # fmt: skip
        for what in ("mean", "variance"):
            pairs[f"predicted {what}"] = (ma[what], mb[what])
        for what, (x, y) in pairs.items():
            x, y = np.atleast_1d(x), np.atleast_1d(y)
            rel = float(np.max(np.abs(x - y) / np.maximum(np.abs(x), 1e-300)))
            worst[what] = max(worst.get(what, 0.0), rel)
            differ[what] = differ.get(what, 0) + int(rel > 0.0)
    n = len(a["models"])
    for what in worst:
        print(f"{what:32s} differs in {differ[what]:3d} of {n} models, "
              f"largest relative difference {worst[what]:.2g}")  # fmt: skip


def episodes(a_dir: Path, b_dir: Path) -> None:
    def load(folder: Path) -> dict[tuple[str, int, int], dict]:
        out = {}
        for line in (folder / "results.jsonl").read_text().splitlines():
            r = json.loads(line)
            out[(r["planner"], r["dataset_size"], r["trial"])] = r
        return out

    a, b = load(a_dir), load(b_dir)
    pours: dict[str, int] = {}
    verdicts: dict[str, int] = {}
    paired: dict[str, int] = {}
    for key in sorted(a.keys() & b.keys()):
        ra, rb = a[key], b[key]
        planner = key[0]
        paired[planner] = paired.get(planner, 0) + 1
        steps = [[(s["alpha"], s["d"]) for s in r["steps"]] for r in (ra, rb)]
        pours[planner] = pours.get(planner, 0) + int(steps[0] != steps[1])
        verdicts[planner] = verdicts.get(planner, 0) + int(ra["success"] != rb["success"])
    for planner, n in paired.items():
        print(f"{planner:14s} {n:4d} paired episodes: other pours in {pours[planner]:3d}, "
              f"another verdict in {verdicts[planner]:3d}")  # fmt: skip


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    f = sub.add_parser("fit")
    f.add_argument("out", type=Path)
    f.add_argument("--data-seeds", type=int, default=12)
    c = sub.add_parser("compare")
    c.add_argument("a", type=Path)
    c.add_argument("b", type=Path)
    e = sub.add_parser("episodes")
    e.add_argument("a", type=Path)
    e.add_argument("b", type=Path)
    args = p.parse_args()
    if args.cmd == "fit":
        fit(args.out, args.data_seeds)
    elif args.cmd == "compare":
        compare(args.a, args.b)
    else:
        episodes(args.a, args.b)


if __name__ == "__main__":
    main()
