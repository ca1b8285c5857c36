"""Statistics of episode records: success rates with Wilson intervals, Table II and
the summary files of an output folder.

A summary of a folder (its report, ``summary.json``, ``uamcts analyze``) counts the
records of the trials its ``settings.json`` holds, each (planner, dataset size, trial)
once (:func:`counted_episodes`); episodes of further trials, recorded by an earlier run
with more trials, stay in the file and count again once a run asks for those trials.
How the numbers are read: ``docs/results.md``; the rule: ``docs/folders.md``.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from uamcts.experiments.outcome import ReproductionOutcome

__all__ = [
    "counted_episodes",
    "format_table2",
    "group_episodes",
    "success_and_actions",
    "summarize",
    "unique_episodes",
    "wilson_interval",
    "write_summary",
]

#: The columns of ``summary.csv``.
SUMMARY_COLUMNS = (
    "planner",
    "dataset_size",
    "trials",
    "success_rate",
    "success_ci95_lo",
    "success_ci95_hi",
    "actions_mean",
    "actions_std",
    "hit_action_limit",
    "paper_success_rate",
    "paper_actions_mean",
    "paper_actions_std",
)


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (95 % by default)."""
    if n <= 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return (lo, hi)


def unique_episodes(records: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """The records with each (planner, dataset size, trial) once: the first one in
    file order. Records without a ``trial`` are all kept."""
    seen: set[tuple[str, int, int]] = set()
    out = []
    for r in records:
        if "trial" in r:
            key = (r["planner"], int(r["dataset_size"]), int(r["trial"]))
            if key in seen:
                continue
            seen.add(key)
        out.append(r)
    return out


def counted_episodes(
    records: Iterable[dict[str, Any]], trials: int | None
) -> tuple[list[dict[str, Any]], int]:
    """The records a summary counts, each episode once: those of trials ``0 ..
    trials - 1``, the trials of the folder's settings (all of them for ``None``); and
    how many recorded episodes of later trials it leaves out."""
    unique = unique_episodes(records)
    if trials is None:
        return unique, 0
    counted = [r for r in unique if int(r["trial"]) < trials]
    return counted, len(unique) - len(counted)


def group_episodes(
    records: Iterable[dict[str, Any]],
) -> dict[tuple[str, int], list[dict[str, Any]]]:
    """The records of each (planner, dataset size), each episode once."""
    by: dict[tuple[str, int], list[dict[str, Any]]] = {}
    for r in unique_episodes(records):
        by.setdefault((r["planner"], int(r["dataset_size"])), []).append(r)
    return by


def success_and_actions(recs: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """``trials``, ``success_rate`` with its 95 % Wilson interval ``success_ci95``, and
    the number of actions (``actions_mean``, ``actions_std``) of a group of episodes."""
    n = len(recs)
    k = sum(bool(r["success"]) for r in recs)
    actions = np.array([r["n_actions"] for r in recs], dtype=float)
    return {
        "trials": n,
        "success_rate": k / n if n else float("nan"),
        "success_ci95": list(wilson_interval(k, n)),
        "actions_mean": float(actions.mean()) if n else float("nan"),
        "actions_std": float(actions.std()) if n else float("nan"),
    }


def summarize(
    records: Iterable[dict[str, Any]],
    planners: Sequence[str],
    sizes: Sequence[int],
    paper_table: Mapping[str, Mapping[int, tuple[float, float, float]]] | None = None,
) -> list[dict[str, Any]]:
    """Table II rows: success rate with its Wilson interval and the number of actions,
    beside the numbers of ``paper_table`` (the task's ``paper_table2``; none by
    default)."""
    paper_table = paper_table or {}
    by = group_episodes(records)
    rows = []
    for size in sizes:
        for planner in planners:
            recs = by.get((planner, size), [])
            n = len(recs)
            paper = paper_table.get(planner, {}).get(size)
            rows.append(
                {
                    "planner": planner,
                    "dataset_size": size,
                    **success_and_actions(recs),
                    "success_rate_measured": (
                        sum(bool(r["success_measured"]) for r in recs) / n if n else float("nan")
                    ),
                    "hit_action_limit": sum(bool(r["hit_action_limit"]) for r in recs),
                    "paper_success_rate": paper[0] if paper else None,
                    "paper_actions_mean": paper[1] if paper else None,
                    "paper_actions_std": paper[2] if paper else None,
                }
            )
    return rows


def write_summary(outcome: ReproductionOutcome) -> None:
    """``summary.json`` (with the environment that wrote it) and ``summary.csv`` in the
    output folder."""
    from uamcts.environment import environment

    summary = {
        "settings": outcome.settings.to_dict(),
        "table1": [r.to_dict() for r in outcome.table1],
        "table2": outcome.table2,
        "environment": environment(),
    }
    (outcome.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    with (outcome.out / "summary.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(SUMMARY_COLUMNS)
        for r in outcome.table2:
            lo, hi = r["success_ci95"]
            row = {**r, "success_ci95_lo": lo, "success_ci95_hi": hi}
            w.writerow([row[c] for c in SUMMARY_COLUMNS])


def format_table2(rows: Sequence[dict[str, Any]]) -> str:
    """Plain-text Table II beside the paper's."""
    head = (
        f"{'size':>4}  {'planner':<14} {'n':>3}  {'success [95% CI]':<22} "
        f"{'actions':<13} {'paper: success, actions':<16}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        lo, hi = r["success_ci95"]
        ps = r["paper_success_rate"]
        paper = (
            f"{100 * ps:.0f}%, {r['paper_actions_mean']:.2f}({r['paper_actions_std']:.2f})"
            if ps is not None
            else "-"
        )
        sr = r["success_rate"]
        succ = f"{100 * sr:5.1f}% [{100 * lo:.0f}, {100 * hi:.0f}]" if r["trials"] else "-"
        acts = f"{r['actions_mean']:.2f}({r['actions_std']:.2f})" if r["trials"] else "-"
        lines.append(
            f"{r['dataset_size']:>4}  {r['planner']:<14} {r['trials']:>3}  {succ:<22} "
            f"{acts:<13} {paper:<16}"
        )
    return "\n".join(lines)
