"""The report's final-error figure, for every task: per planner and data size, a
histogram of the true final state minus its target, with the tolerance band. How to
read it: ``docs/results.md``."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "FINAL_ERRORS_FILE",
    "LEVEL_ERROR",
    "FinalError",
    "error_bins",
    "fig_final_errors",
    "final_errors",
    "final_errors_caption",
]

#: The figure's file in a reproduction folder.
FINAL_ERRORS_FILE = "final_errors.png"
#: Most bins of one histogram (a wider spread doubles the bins' width).
MAX_BINS = 40


@dataclass(frozen=True)
class FinalError:
    """One component of an episode's final error: the record keys of the true final
    value (``final``), its target (``target``) and tolerance (``tolerance``), the
    component's name, its unit, and the symbols of the target and tolerance."""

    name: str
    final: str
    target: str
    tolerance: str
    unit: str
    target_symbol: str
    tolerance_symbol: str


#: The level's final error, the one every task's records have.
LEVEL_ERROR = FinalError("level", "final_true_level", "x_ref", "tolerance", "% level", "x_ref", "c")


def final_errors(
    records: Sequence[dict[str, Any]], planner: str, size: int, component: FinalError
) -> tuple[np.ndarray, np.ndarray]:
    """The final errors (true final value minus target) of ``planner``'s episodes with
    the ``size``-point model, and each episode's tolerance."""
    mine = [r for r in records if r["planner"] == planner and int(r["dataset_size"]) == size]
    err = np.array([float(r[component.final]) - float(r[component.target]) for r in mine])
    tol = np.array([float(r[component.tolerance]) for r in mine])
    return err, tol


def error_bins(errors: np.ndarray, tolerance: float, max_bins: int = MAX_BINS) -> np.ndarray:
    """Bin edges for a histogram of ``errors``, covering the band ``+- tolerance`` and
    every error: half the ``tolerance`` wide, doubled until there are at most
    ``max_bins`` bins; the band's edges are bin edges up to twice the tolerance."""
    lo = min(-tolerance, float(np.min(errors))) if errors.size else -tolerance
    hi = max(tolerance, float(np.max(errors))) if errors.size else tolerance
    width = tolerance / 2.0
    while True:
        below = np.ceil((tolerance - lo) / width - 1e-9)
        above = max(np.ceil((hi - tolerance) / width - 1e-9), 0.0)
        if below + above <= max_bins:
            return tolerance + width * np.arange(-below, above + 1)
        width *= 2.0


def fig_final_errors(
    records: Sequence[dict[str, Any]],
    planners: Sequence[str],
    sizes: Sequence[int],
    components: Sequence[FinalError],
    path: Path,
) -> str | None:
    """The final-error histograms: one row per data size and component, one column per
    planner, the tolerance band shaded and the count of episodes inside it written in
    each panel. Returns the file name, or ``None`` without records."""
    if not records:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [(size, comp) for size in sizes for comp in components]
    bins = {}
    for comp in components:
        err = np.concatenate(
            [final_errors(records, p, s, comp)[0] for p in planners for s in sizes]
        )
        tol = max((float(r[comp.tolerance]) for r in records), default=1.0)
        bins[comp.name] = (error_bins(err, tol), tol)
    fig, axes = plt.subplots(
        len(rows),
        len(planners),
        figsize=(2.7 * len(planners) + 0.6, 1.9 * len(rows) + 0.8),
        squeeze=False,
        sharey="row",
    )
    for i, (size, comp) in enumerate(rows):
        edges, band = bins[comp.name]
        row = [final_errors(records, p, size, comp) for p in planners]
        top = max((int(np.histogram(err, edges)[0].max()) for err, _ in row if err.size), default=1)
        for j, (planner, (err, tols)) in enumerate(zip(planners, row, strict=True)):
            ax = axes[i][j]
            ax.axvspan(-band, band, color="tab:green", alpha=0.2, lw=0)
            ax.axvline(0.0, color="0.4", lw=0.6)
            if err.size:
                ax.hist(err, bins=edges, color="tab:blue", edgecolor="white", lw=0.4)
                inside = int(np.sum(np.abs(err) <= tols))
                note = f"{inside} of {err.size} within ±{comp.tolerance_symbol}"
            else:
                note = "no episodes"
            ax.text(0.03, 0.95, note, transform=ax.transAxes, va="top", fontsize=7)
            ax.set_xlim(edges[0], edges[-1])
            ax.set_ylim(0, 1.35 * top)  # room for the note
            ax.tick_params(labelsize=7)
            ax.yaxis.get_major_locator().set_params(integer=True)
            if i == 0:
                ax.set_title(planner, fontsize=9)
            ax.set_xlabel(f"{comp.name} - {comp.target_symbol} [{comp.unit}]", fontsize=7)
        axes[i][0].set_ylabel(f"{size}-point model\nepisodes", fontsize=8)
    names = " and ".join(c.name for c in components)
    fig.suptitle(
        f"True final {names} minus the target\nper planner and data size "
        "(green: the tolerance band)",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path.name


def final_errors_caption(
    records: Sequence[dict[str, Any]], components: Sequence[FinalError]
) -> str:
    """The figure's caption: what is counted, the bands with their widths."""
    parts = []
    for comp in components:
        tol = max((float(r[comp.tolerance]) for r in records), default=float("nan"))
        parts.append(
            f"the true final {comp.name} minus {comp.target_symbol} "
            f"(band ±{comp.tolerance_symbol} = ±{tol:g} {comp.unit})"
        )
    return (
        "Each panel counts one planner's episodes with one data size by "
        + " and by ".join(parts)
        + ". Right of a band the final value lies above its target (for the level: an "
        "overshoot), left of it below; the bins are half the tolerance wide (or that "
        "doubled, as often as a wide spread needs)."
    )
