"""Fingerprints of the planners' search trees, to check that a change alters no result.

    .venv/bin/python scripts/tree_fingerprints.py > before.json     # on the old commit
    .venv/bin/python scripts/tree_fingerprints.py > after.json      # on the new one
    .venv/bin/python scripts/tree_fingerprints.py --compare before.json after.json

For the benchmark's 5- and 40-point GPs, every planner, three seeds, four start states
and targets and two MDE kinds (192 configurations), it plans two successive decisions
at a fixed iteration budget and hashes every tree array (parents, actions, depths,
visit counts, value sums, MDEs, rewards, terminal flags, UA-MCTS-0 sums, random keys,
states), the decisions and the model call and row counts. The same for every planner on
the continuous actions (progressive widening, 5- and 40-point GPs, 48 configurations) and
on the mixing task (``mixing-gp`` of 10 points, 24 configurations). ``--numpy`` runs
without the compiled kernels (the hashes must be the same).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

_FIELDS = (
    "parent", "action", "depth", "N", "Q", "mde", "reward", "terminal",
    "weighted_child_visits", "tiebreak", "states",
)  # fmt: skip
_STARTS = ((47.0, 0.0), (47.0, 22.2), (79.2, 0.0), (30.0, 10.0))


def _digest(planner, level) -> str:
    h = hashlib.sha256()
    for _ in range(2):
        action, info = planner.plan(np.array(level, dtype=float))
        tree = info.tree
        for f in _FIELDS:
            if not hasattr(tree, f):
                continue
            arr = np.ascontiguousarray(getattr(tree, f)[: tree.size])
            h.update(arr.tobytes())
        h.update(np.asarray(action).tobytes())
        h.update(repr((info.model_calls, info.model_rows, info.iterations)).encode())
    return h.hexdigest()


def fingerprints(compiled: bool) -> dict[str, str]:
    import uamcts
    from uamcts.bench import BenchSettings, fit_bench_models
    from uamcts.bench.mixing import (
        MIXING_INFLATION_SIGNS,
        fit_mixing_models,
        mixing_decisions,
    )
    from uamcts.engine import _kernels
    from uamcts.mixing.problem import MixingProblem, MixingProblemConfig
    from uamcts.pouring.problem import PouringProblem, PouringProblemConfig

    _kernels.set_enabled(compiled)
    out = {}
    models = fit_bench_models(BenchSettings())
    for size, model in models.items():
        for name in uamcts.planner_names(paper=True):
            for seed in range(3):
                for x_ref, level in _STARTS:
                    task = PouringProblem(
                        model, PouringProblemConfig(x_ref=x_ref, actions="continuous")
                    )
                    planner = uamcts.make_planner(
                        name, task, rng=seed, seconds=None, keep_tree=True,
                        iterations=200 if name == "ua-mcts-0" else 1000,
                    )  # fmt: skip
                    out[f"continuous/{size}/{name}/seed {seed}/{x_ref}/{level}"] = _digest(
                        planner, [level]
                    )
    for size, model in fit_mixing_models(0, (10,)).items():
        for name in uamcts.planner_names(paper=True):
            for seed in range(2):
                for x_ref, y_ref, level, conc in mixing_decisions(seed, 3):
                    cfg = MixingProblemConfig(
                        x_ref=x_ref, y_ref=y_ref, inflation_signs=MIXING_INFLATION_SIGNS
                    )
                    planner = uamcts.make_planner(
                        name, MixingProblem(model, cfg), rng=seed, seconds=None, keep_tree=True,
                        iterations=200 if name == "ua-mcts-0" else 1000,
                    )  # fmt: skip
                    out[f"mixing/{size}/{name}/seed {seed}/{x_ref:.3f}/{y_ref:.3f}/{level}"] = (
                        _digest(planner, [level, conc])
                    )
    for size, model in models.items():
        for name in uamcts.planner_names(paper=True):
            for seed in range(3):
                for x_ref, level in _STARTS:
                    for mde in ("variance", "normalized"):
                        task = PouringProblem(model, PouringProblemConfig(x_ref=x_ref, mde=mde))
                        planner = uamcts.make_planner(
                            name, task, rng=seed, seconds=None, keep_tree=True,
                            iterations=400 if name == "ua-mcts-0" else 3000,
                        )  # fmt: skip
                        h = hashlib.sha256()
                        for _ in range(2):
                            action, info = planner.plan(np.array([level]))
                            tree = info.tree
                            for f in _FIELDS:
                                arr = np.ascontiguousarray(getattr(tree, f)[: tree.size])
                                h.update(arr.tobytes())
                            h.update(np.asarray(action).tobytes())
                            counts = (info.model_calls, info.model_rows, info.iterations)
                            h.update(repr(counts).encode())
                        out[f"{size}/{name}/seed {seed}/{x_ref}/{level}/{mde}"] = h.hexdigest()
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--numpy", action="store_true", help="without the compiled kernels")
    p.add_argument("--compare", nargs=2, metavar=("A", "B"), help="compare two outputs")
    args = p.parse_args(argv)
    if args.compare:
        a, b = (json.loads(Path(f).read_text()) for f in args.compare)
        keys = a.keys() | b.keys()
        differ = sorted(k for k in keys if a.get(k) != b.get(k))
        print(f"{len(keys) - len(differ)} of {len(keys)} configurations identical")
        for k in differ:
            print("differs:", k)
        return 1 if differ else 0
    print(json.dumps(fingerprints(not args.numpy), indent=1, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
