"""What the speed buys: the reproduction at several planning budgets.

:func:`run_sweep` runs the closed-loop experiment (:func:`run_reproduction`) once
per budget (seconds per decision) into ``<out>/seconds_<budget>/``, with the same
trials (targets and plant noise) for every budget, then summarises per planner,
dataset size and budget the success rate with its 95 % Wilson interval, the number
of actions (mean, standard deviation and a 95 % normal interval of the mean) and
the iterations per decision; it writes ``sweep.json`` and ``sweep.png``.

**Matching the reference budget.** For each planner and size, a budget *matches*
the reference (0.5 s, the paper's) when the success rates agree within the
intervals both ways: the rate at that budget lies inside the reference's 95 %
Wilson interval *and* the reference's rate lies inside that budget's interval. The
*smallest matching budget* is the smallest budget from which on every budget up to
the reference matches, so that one lucky small budget does not count. This is a
statement of "no visible difference at this number of trials", not a test of
equivalence: with 30 trials a Wilson interval is about +-15 points wide, and the
matching budget says nothing finer than that.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from uamcts.experiments.paper import DATASET_SIZES

if TYPE_CHECKING:
    from uamcts.experiments.reproduce import ReproduceSettings

__all__ = [
    "DEFAULT_BUDGETS",
    "add_sweep_parser",
    "format_sweep",
    "matching_budget",
    "run_sweep",
    "summarize_sweep",
    "sweep_main",
]

DEFAULT_BUDGETS: tuple[float, ...] = (0.01, 0.05, 0.1, 0.5, 2.0)
REFERENCE_BUDGET = 0.5


def _folder(budget: float) -> str:
    return f"seconds_{budget:g}"


def summarize_sweep(
    records_by_budget: dict[float, list[dict[str, Any]]],
    planners: Sequence[str],
    sizes: Sequence[int],
) -> list[dict[str, Any]]:
    """One row per (planner, size, budget): success with its Wilson interval, actions
    and iterations per decision."""
    from uamcts.experiments.reproduce import wilson_interval

    rows = []
    for budget in sorted(records_by_budget):
        for size in sizes:
            for planner in planners:
                recs = [
                    r
                    for r in records_by_budget[budget]
                    if r["planner"] == planner and int(r["dataset_size"]) == size
                ]
                n = len(recs)
                k = sum(bool(r["success"]) for r in recs)
                acts = np.array([r["n_actions"] for r in recs], dtype=float)
                its = [s["iterations"] for r in recs for s in r["steps"]]
                half = 1.96 * acts.std(ddof=1) / math.sqrt(n) if n > 1 else float("nan")
                rows.append(
                    {
                        "planner": planner,
                        "dataset_size": size,
                        "seconds": budget,
                        "trials": n,
                        "successes": k,
                        "success_rate": k / n if n else float("nan"),
                        "success_ci95": list(wilson_interval(k, n)),
                        "actions_mean": float(acts.mean()) if n else float("nan"),
                        "actions_std": float(acts.std()) if n else float("nan"),
                        "actions_ci95": (
                            [float(acts.mean() - half), float(acts.mean() + half)]
                            if n > 1
                            else [float("nan"), float("nan")]
                        ),
                        "iterations_per_decision": float(np.mean(its)) if its else float("nan"),
                    }
                )
    return rows


def _matches(row: dict[str, Any], ref: dict[str, Any]) -> bool:
    lo, hi = ref["success_ci95"]
    rlo, rhi = row["success_ci95"]
    return bool(lo <= row["success_rate"] <= hi and rlo <= ref["success_rate"] <= rhi)


def matching_budget(
    rows: Sequence[dict[str, Any]],
    planner: str,
    size: int,
    reference: float = REFERENCE_BUDGET,
) -> float | None:
    """The smallest budget from which on every budget up to ``reference`` matches the
    reference's success rate (see the module docstring); ``None`` without the
    reference budget."""
    mine = sorted(
        (r for r in rows if r["planner"] == planner and r["dataset_size"] == size),
        key=lambda r: r["seconds"],
    )
    ref = next((r for r in mine if r["seconds"] == reference), None)
    if ref is None or not ref["trials"]:
        return None
    best = reference
    for r in reversed([r for r in mine if r["seconds"] < reference]):
        if not _matches(r, ref):
            break
        best = r["seconds"]
    return best


def run_sweep(
    base: ReproduceSettings,
    out: str | Path,
    budgets: Sequence[float] = DEFAULT_BUDGETS,
    *,
    jobs: int = 1,
    progress: bool = True,
    reference: float = REFERENCE_BUDGET,
    on_message: Any = None,
) -> dict[str, Any]:
    """Run (or resume) the reproduction at each budget and write the sweep summary.

    ``base`` gives every setting but the budget (its ``seconds`` is replaced, its
    ``iterations`` must be ``None``). Each budget's folder resumes like a
    reproduction folder. Returns the ``sweep.json`` document.
    """
    from uamcts.experiments.reproduce import load_results, run_reproduction

    if base.iterations is not None:
        raise ValueError("a budget sweep varies seconds: base.iterations must be None")
    budgets = sorted({float(b) for b in budgets})
    if not budgets or any(b <= 0 for b in budgets):
        raise ValueError(f"budgets must be positive seconds, got {list(budgets)}")
    say = on_message or (lambda m: print(m, file=sys.stderr))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    records: dict[float, list[dict[str, Any]]] = {}
    for b in budgets:
        settings = replace(base, seconds=b)
        say(f"budget {b:g} s per decision -> {out / _folder(b)}")
        run_reproduction(settings, out / _folder(b), jobs=jobs, progress=progress, report=False)
        recs = load_results(out / _folder(b) / "results.jsonl", settings.identity_hash())
        records[b] = [r for r in recs if int(r["trial"]) < base.trials]
    rows = summarize_sweep(records, base.planners, base.sizes)
    matching = {
        f"{p}/{s}": matching_budget(rows, p, s, reference)
        for s in base.sizes
        for p in base.planners
    }
    doc = {
        "settings": {
            **{k: v for k, v in base.to_dict().items() if k not in ("seconds",)},
            "budgets": budgets,
            "reference_seconds": reference,
            "matches": "success rate inside the reference's 95 % Wilson interval and the "
            "reference's rate inside this budget's, for this and every larger budget up to "
            "the reference",
        },
        "rows": rows,
        "smallest_matching_budget": matching,
    }
    (out / "sweep.json").write_text(json.dumps(doc, indent=2) + "\n")
    try:
        plot_sweep(doc, out / "sweep.png")
    except ImportError:  # pragma: no cover - matplotlib is an optional extra
        say("matplotlib is not installed: no sweep.png (pip install uamcts[plots])")
    return doc


def plot_sweep(doc: dict[str, Any], path: Path) -> Path:
    """Success rate (with Wilson intervals) and actions against the budget, one column
    per dataset size."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = doc["rows"]
    sizes = doc["settings"]["sizes"]
    planners = doc["settings"]["planners"]
    colours = {
        "mcts": "tab:red",
        "ua-mcts-0": "tab:orange",
        "mcts-inflated": "tab:green",
        "ua-mcts-1": "tab:blue",
    }
    fig, axes = plt.subplots(
        2, len(sizes), figsize=(3.6 * len(sizes), 6.2), squeeze=False, sharex=True
    )
    for col, size in enumerate(sizes):
        for i, planner in enumerate(planners):
            mine = sorted(
                (r for r in rows if r["planner"] == planner and r["dataset_size"] == size),
                key=lambda r: r["seconds"],
            )
            if not mine:
                continue
            # a small horizontal offset per planner keeps the error bars apart
            x = np.array([r["seconds"] for r in mine]) * (1.0 + 0.06 * (i - 1.5))
            sr = np.array([r["success_rate"] for r in mine])
            ci = np.array([r["success_ci95"] for r in mine])
            am = np.array([r["actions_mean"] for r in mine])
            aci = np.array([r["actions_ci95"] for r in mine])
            colour = colours.get(planner)
            axes[0, col].errorbar(
                x, 100 * sr, yerr=100 * np.abs(ci.T - sr), marker="o", capsize=3,
                color=colour, label=planner,
            )  # fmt: skip
            axes[1, col].errorbar(
                x, am, yerr=np.abs(aci.T - am), marker="o", capsize=3, color=colour
            )
        m = doc["smallest_matching_budget"].get(f"ua-mcts-1/{size}")
        title = f"{size}-point GP"
        if m is not None:
            title += f"\nUA-MCTS-1 matches 0.5 s from {m:g} s"
        axes[0, col].set_title(title, fontsize=9)
        axes[0, col].set_ylim(-5, 105)
        axes[1, col].set_xscale("log")
        axes[1, col].set_xlabel("planning budget per decision [s]")
    axes[0, 0].set_ylabel("success rate [%] (95 % Wilson)")
    axes[1, 0].set_ylabel("actions per episode (95 % CI)")
    axes[0, 0].legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def format_sweep(doc: dict[str, Any]) -> str:
    """The sweep as plain text: one line per planner, size and budget."""
    head = (
        f"{'size':>4}  {'planner':<14} {'budget':>7} {'n':>3}  {'success [95% CI]':<20} "
        f"{'actions':<12} {'iter/decision':>13}"
    )
    lines = [head, "-" * len(head)]
    rows = sorted(doc["rows"], key=lambda r: (-r["dataset_size"], r["planner"], r["seconds"]))
    for r in rows:
        lo, hi = r["success_ci95"]
        lines.append(
            f"{r['dataset_size']:>4}  {r['planner']:<14} {r['seconds']:>6g}s {r['trials']:>3}  "
            f"{100 * r['success_rate']:5.1f}% [{100 * lo:.0f}, {100 * hi:.0f}]".ljust(55)
            + f" {r['actions_mean']:.2f}({r['actions_std']:.2f})".ljust(13)
            + f" {r['iterations_per_decision']:>13.0f}"
        )
    lines.append("")
    for key, b in doc["smallest_matching_budget"].items():
        planner, size = key.split("/")
        text = "no reference budget" if b is None else f"{b:g} s"
        lines.append(f"smallest budget matching 0.5 s: {planner:<14} {size:>2}-point GP: {text}")
    return "\n".join(lines)


def add_sweep_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``sweep`` subcommand to an ``argparse`` subparsers object."""
    p = subparsers.add_parser(
        "sweep", help="the reproduction at several planning budgets (success and actions)"
    )
    _sweep_arguments(p)
    p.set_defaults(func=_cmd_sweep)
    return p


def _sweep_arguments(p: argparse.ArgumentParser) -> None:
    from uamcts.engine.registry import planner_names

    p.add_argument(
        "--budgets", nargs="+", type=float, default=list(DEFAULT_BUDGETS),
        help="seconds per decision (default 0.01 0.05 0.1 0.5 2)",
    )  # fmt: skip
    p.add_argument("--trials", type=int, default=30, help="trials per planner, size, budget")
    p.add_argument("--sizes", nargs="+", type=int, default=list(DATASET_SIZES))
    p.add_argument(
        "--planners", nargs="+", choices=planner_names(), default=list(planner_names(paper=True))
    )
    p.add_argument("--seed", type=int, default=0, help="seed of targets, plant and planners")
    p.add_argument("--data-seed", type=int, default=0, help="seed of the GP training data")
    p.add_argument("--jobs", type=int, default=1, help="worker processes (-1: all cores)")
    p.add_argument("--out", default="runs/sweep", help="output folder (resumable)")
    p.add_argument("--quiet", action="store_true", help="no progress line")


def _cmd_sweep(args: argparse.Namespace) -> int:
    import logging

    from uamcts.experiments.reproduce import ReproduceSettings

    logging.getLogger("uamcts").setLevel(logging.ERROR)
    base = ReproduceSettings(
        trials=args.trials,
        seconds=REFERENCE_BUDGET,
        seed=args.seed,
        data_seed=args.data_seed,
        planners=tuple(args.planners),
        sizes=tuple(args.sizes),
    )
    doc = run_sweep(base, args.out, args.budgets, jobs=args.jobs, progress=not args.quiet)
    print(format_sweep(doc))
    print(f"\nwrote {Path(args.out) / 'sweep.json'} and {Path(args.out) / 'sweep.png'}")
    return 0


def sweep_main(argv: Sequence[str] | None = None) -> int:
    """``uamcts sweep`` as a function: parse ``argv`` and run."""
    parser = argparse.ArgumentParser(prog="uamcts sweep", description=__doc__.splitlines()[0])
    _sweep_arguments(parser)
    return _cmd_sweep(parser.parse_args(argv))
