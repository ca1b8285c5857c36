"""The level diagnostics of ``uamcts analyze`` (the pouring and the mixing task's).

For the records of one (planner, dataset size): how episodes fail (overshoot,
undershoot of the level's goal), the search effort per decision, and how well the
model's uncertainty predicted its actual error on the executed actions (the correlation
between the predicted standard deviation and the absolute error). A task adds columns
of its own with ``extra`` (the mixing task: the concentration's error).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["COLUMNS_LEGEND", "format_level_diagnosis", "level_diagnosis"]


def level_diagnosis(recs: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The level columns of one group of episode records."""
    steps = [s for r in recs for s in r["steps"]]
    err = np.array([s["true_level"] - s["predicted_level"] for s in steps])
    var = np.array([s["mde"] for s in steps])
    final = [r["steps"][-1] for r in recs if r["steps"]]
    std = np.sqrt(np.maximum(var, 0.0))
    corr = (
        float(np.corrcoef(std, np.abs(err))[0, 1])
        if len(steps) > 2 and std.std() > 0 and np.abs(err).std() > 0
        else float("nan")
    )
    return {
        "overshoot": sum(r["final_true_level"] > r["x_ref"] + r["tolerance"] for r in recs),
        "undershoot": sum(r["final_true_level"] < r["x_ref"] - r["tolerance"] for r in recs),
        "iterations_per_decision": float(np.mean([s["iterations"] for s in steps])),
        "abs_error_mean": float(np.abs(err).mean()),
        "abs_error_final": float(
            np.mean([abs(s["true_level"] - s["predicted_level"]) for s in final])
        ),
        "mde_mean": float(var.mean()),
        "corr_mde_error": corr,
    }


#: What the failure columns of :func:`format_level_diagnosis` count.
COLUMNS_LEGEND = (
    "over / under: episodes whose true final level ended above x_ref + c / below x_ref - c\n"
    "limit: episodes that used all max_actions actions with the measured level still below "
    "x_ref - c (most also count as under); iter/dec: search iterations per decision"
)


def format_level_diagnosis(
    rows: Sequence[dict[str, Any]],
    mde_name: str = "variance",
    extra: tuple[str, str, str] | None = None,
) -> str:
    """Plain-text table of diagnosis rows with the level columns; ``extra``: one more
    column, ``(key, title, what it is)``."""
    head = (
        f"{'size':>4} {'planner':<14} {'success':>7} {'over':>5} {'under':>5} {'limit':>5} "
        f"{'iter/dec':>9} {'|err|':>6} {'|err| last':>10} {'mean MDE':>9} "
        f"{'corr(sqrt MDE, |err|)':>21}"
    )
    if extra:
        head += f" {extra[1]:>10}"
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(
            f"{r['dataset_size']:>4} {r['planner']:<14} {100 * r['success_rate']:>6.0f}% "
            f"{r['overshoot']:>5} {r['undershoot']:>5} {r['action_limit']:>5} "
            f"{r['iterations_per_decision']:>9.0f} {r['abs_error_mean']:>6.2f} "
            f"{r['abs_error_final']:>10.2f} {r['mde_mean']:>9.3g} {r['corr_mde_error']:>21.2f}"
            + (f" {r[extra[0]]:>10.2f}" if extra else "")
        )
    lines.append(COLUMNS_LEGEND)
    lines.append(
        f"|err|: |true level - predicted level| of the executed actions, % level; MDE: {mde_name}"
        + (f"; {extra[1]}: {extra[2]}" if extra else "")
    )
    return "\n".join(lines)
