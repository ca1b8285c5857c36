"""What the speed buys: the reproduction at several planning budgets.

:func:`run_sweep` runs :func:`~uamcts.experiments.reproduce.run_reproduction` once per
budget (seconds per decision) into ``<out>/seconds_<budget>/``, with the same trials for
every budget, and writes ``sweep.json`` and ``sweep.png``: per planner, dataset size and
budget the success rate with its 95 % Wilson interval, the actions and the iterations
per decision, and the smallest budget that *matches* the reference (0.5 s, the paper's).
What "matches" means, and what it does not: ``docs/performance.md`` ("What the speed
buys: the budget sweep").
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from uamcts._validation import check_real
from uamcts.engine.config import MAX_SECONDS
from uamcts.engine.registry import planner_names
from uamcts.experiments.backend import DEFAULT_JOBS, Backend, backend_capacity
from uamcts.experiments.folders import claim_folder, make_folder
from uamcts.experiments.settings import ReproduceSettings
from uamcts.experiments.stats import group_episodes, success_and_actions
from uamcts.experiments.store import check_folder, folder_lock

__all__ = [
    "DEFAULT_BUDGETS",
    "budget_ticks",
    "format_sweep",
    "matching_budget",
    "run_sweep",
    "summarize_sweep",
]

DEFAULT_BUDGETS: tuple[float, ...] = (0.01, 0.05, 0.1, 0.5, 2.0)
REFERENCE_BUDGET = 0.5

#: Plot colours, one per planner in registration order (the paper's four first).
_COLOURS = ("tab:red", "tab:orange", "tab:green", "tab:blue", "tab:purple", "tab:brown")


def _folder(budget: float) -> str:
    return f"seconds_{budget:g}"


def summarize_sweep(
    records_by_budget: dict[float, list[dict[str, Any]]],
    planners: Sequence[str],
    sizes: Sequence[int],
) -> list[dict[str, Any]]:
    """One row per (planner, size, budget): success with its Wilson interval, actions
    and iterations per decision."""
    rows = []
    for budget in sorted(records_by_budget):
        by = group_episodes(records_by_budget[budget])
        for size in sizes:
            for planner in planners:
                recs = by.get((planner, size), [])
                n = len(recs)
                base = success_and_actions(recs)
                acts = np.array([r["n_actions"] for r in recs], dtype=float)
                its = [s["iterations"] for r in recs for s in r["steps"]]
                half = 1.96 * acts.std(ddof=1) / math.sqrt(n) if n > 1 else float("nan")
                rows.append(
                    {
                        "planner": planner,
                        "dataset_size": size,
                        "seconds": budget,
                        **base,
                        "successes": sum(bool(r["success"]) for r in recs),
                        "actions_ci95": (
                            [base["actions_mean"] - half, base["actions_mean"] + half]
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
    reference: its success rate lies inside the reference's 95 % Wilson interval and
    the reference's inside its own. ``None`` without the reference budget."""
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
    jobs: int = DEFAULT_JOBS,
    progress: bool = True,
    reference: float = REFERENCE_BUDGET,
    on_message: Any = None,
    plugins: Sequence[str] = (),
    backend: Backend | None = None,
) -> dict[str, Any]:
    """Run (or resume) the reproduction at each budget and write the sweep summary.

    ``base`` gives every setting but the budget (its ``seconds`` is replaced, its
    ``iterations`` must be ``None``). Each budget's folder resumes like a reproduction
    folder; all of them are checked before the first run, and ``out`` is locked
    against a second sweep. ``plugins`` and ``backend`` go to every budget's run, as in
    :func:`~uamcts.experiments.reproduce.run_reproduction`. A budget whose run was
    interrupted (or lost episodes with a worker) ends the sweep there: the document of
    the budgets so far comes back with ``"interrupted": true`` and is not written; the
    same call resumes. Returns the ``sweep.json`` document.
    """
    # imported on first use, so that building the command line stays quick
    from uamcts.experiments.reproduce import run_reproduction

    if base.iterations is not None:
        raise ValueError("a budget sweep varies seconds: base.iterations must be None")
    if not list(budgets):
        raise ValueError("budgets must name at least one budget (seconds per decision)")
    budgets = sorted(
        {check_real("budgets", b, low=0.0, high=MAX_SECONDS, low_open=True) for b in budgets}
    )
    say = on_message or (lambda m: print(m, file=sys.stderr))
    out = Path(out)
    claim_folder(out, "sweep")
    runs = {b: (base.replace(seconds=b), out / _folder(b)) for b in budgets}
    for settings, folder in runs.values():
        check_folder(folder, settings)
    backend_capacity(backend)  # a cluster that cannot be joined: refused before writing
    make_folder(out, "sweep")
    records: dict[float, list[dict[str, Any]]] = {}
    interrupted = False
    with folder_lock(out):
        for b, (settings, folder) in runs.items():
            say(f"budget {b:g} s per decision -> {folder}")
            outcome = run_reproduction(
                settings,
                folder,
                jobs=jobs,
                progress=progress,
                report=False,
                on_message=on_message,
                plugins=plugins,
                backend=backend,
            )
            records[b] = outcome.records
            if outcome.interrupted:
                interrupted = True
                break
        rows = summarize_sweep(records, base.planners, base.sizes)
        matching = {
            f"{p}/{s}": matching_budget(rows, p, s, reference)
            for s in base.sizes
            for p in base.planners
        }
        doc: dict[str, Any] = {
            "settings": {
                **{k: v for k, v in base.to_dict().items() if k != "seconds"},
                "budgets": budgets,
                "reference_seconds": reference,
                "matches": "success rate inside the reference's 95 % Wilson interval and the "
                "reference's rate inside this budget's, for this and every larger budget up "
                "to the reference",
            },
            "rows": rows,
            "smallest_matching_budget": matching,
        }
        if interrupted:  # sweep.json and sweep.png stay as they were
            doc["interrupted"] = True
            return doc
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
    reference = doc["settings"].get("reference_seconds", REFERENCE_BUDGET)
    known = planner_names()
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
            colour = _COLOURS[known.index(planner) % len(_COLOURS)] if planner in known else None
            axes[0, col].errorbar(
                x,
                100 * sr,
                yerr=100 * np.abs(ci.T - sr),
                marker="o",
                capsize=3,
                color=colour,
                label=planner,
            )
            axes[1, col].errorbar(
                x, am, yerr=np.abs(aci.T - am), marker="o", capsize=3, color=colour
            )
        m = doc["smallest_matching_budget"].get(f"ua-mcts-1/{size}")
        title = f"{size}-point GP"
        if m is not None:
            title += f"\nUA-MCTS-1 matches {reference:g} s from {m:g} s"
        axes[0, col].set_title(title, fontsize=9)
        axes[0, col].set_ylim(-5, 105)
        axes[1, col].set_xscale("log")
        axes[1, col].set_xlabel("planning budget per decision [s]")
        set_budget_ticks(axes[1, col], sorted({float(r["seconds"]) for r in rows}))
    axes[0, 0].set_ylabel("success rate [%] (95 % Wilson)")
    axes[1, 0].set_ylabel("actions per episode (95 % CI)")
    axes[0, 0].legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


#: The sideways margin of a budget axis, as a share of its decades on each side.
_BUDGET_PAD = 0.08
#: Width (inches) of a budget axis and of one character of its tick labels (8 pt).
_AXIS_INCHES, _CHAR_INCHES = 2.8, 0.07


def budget_ticks(budgets: Sequence[float]) -> tuple[list[float], list[str], bool]:
    """The x ticks of :func:`plot_sweep`'s log axis: the swept budgets only, labelled as
    plain numbers (``0.05``, ``2``), and whether to slant the labels (when two
    neighbouring labels would otherwise touch)."""
    ticks = sorted({float(b) for b in budgets if b > 0})
    labels = [f"{b:g}" for b in ticks]
    if len(ticks) < 2:
        return ticks, labels, False
    logs = np.log10(ticks)
    inches = _AXIS_INCHES / ((logs[-1] - logs[0]) * (1 + 2 * _BUDGET_PAD))
    slant = any(
        (logs[i + 1] - logs[i]) * inches
        < _CHAR_INCHES * (len(labels[i]) + len(labels[i + 1])) / 2 + 0.06
        for i in range(len(ticks) - 1)
    )
    return ticks, labels, slant


def set_budget_ticks(ax: Any, budgets: Sequence[float]) -> None:
    """Label a log budget axis at the swept budgets only, with no minor labels."""
    from matplotlib.ticker import FixedLocator, NullLocator

    ticks, labels, slant = budget_ticks(budgets)
    if not ticks:
        return
    ax.xaxis.set_major_locator(FixedLocator(ticks))
    ax.xaxis.set_minor_locator(NullLocator())
    ax.set_xticks(ticks, labels, fontsize=8)
    if slant:
        for label in ax.get_xticklabels():
            label.set(rotation=45, ha="right", rotation_mode="anchor")
    lo, hi = ticks[0], ticks[-1]
    pad = (hi / lo) ** _BUDGET_PAD if hi > lo else 1.5
    ax.set_xlim(lo / pad, hi * pad)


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
    reference = doc["settings"].get("reference_seconds", REFERENCE_BUDGET)
    for key, b in doc["smallest_matching_budget"].items():
        planner, size = key.split("/")
        text = "no reference budget" if b is None else f"{b:g} s"
        lines.append(
            f"smallest budget matching {reference:g} s: {planner:<14} {size:>2}-point GP: {text}"
        )
    return "\n".join(lines)
