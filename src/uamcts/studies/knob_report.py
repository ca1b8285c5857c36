"""The report of the MDE-quality study: ``knob.md`` (success and the paired difference to
MCTS per plant, size and ``rho``) and ``knob.png`` (each planner minus MCTS against
``rho``, one line per plant, one panel per planner and model size)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from uamcts.engine.registry import get_planner_spec
from uamcts.studies.knob import BASELINE

__all__ = ["format_knob", "write_knob_report"]


def _label(name: str) -> str:
    return get_planner_spec(name).label


def _diff(q: Mapping[str, Any] | None) -> str:
    if not q:
        return "-"
    lo, hi = q["ci95"]
    return (
        f"{100 * q['difference']:+.0f} [{100 * lo:+.0f}, {100 * hi:+.0f}] (p {q['mcnemar_p']:.2g})"
    )


def _rate(s: Mapping[str, Any]) -> str:
    return "-" if s["rate"] is None else f"{100 * s['rate']:.0f} %"


def format_knob(summary: Mapping[str, Any]) -> str:
    """The study as Markdown: one table per plant."""
    s = summary["settings"]
    planners = s["planners"]
    others = [p for p in planners if p != BASELINE]
    lines = [
        "# uamcts knob: how good must the MDE be?",
        "",
        f"The {s['model']} means with an MDE of Spearman rho with the true error (the "
        f"knob), {s['trials']} paired trials per cell (seed {s['seed']}), "
        f"{s['iterations']} iterations per decision, data seed {s['data_seed']}. "
        "Measured rho: on the reference set / on 500 held-out pours. Differences: the "
        "planner minus MCTS in points, 95 % paired bootstrap interval, exact McNemar p.",
        "",
        "MCTS reads no MDE; its episodes at every rho are "
        + (
            "identical (checked trial by trial)."
            if summary["all_mcts_identical"]
            else "NOT identical or not checked: "
            + ", ".join(
                f"{c['plant']} {c['dataset_size']} pt "
                + ("differ" if c["identical"] is False else "no trial common to every rho")
                for c in summary["mcts_identical"]
                if c["identical"] is not True
            )
        ),
    ]
    for plant in s["plants"]:
        lines += ["", f"## Plant {plant}", ""]
        head = ["size", "rho", "measured rho"] + [_label(p) for p in planners]
        head += [f"{_label(p)} - MCTS" for p in others]
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for r in summary["rows"]:
            if r["plant"] != plant:
                continue
            m = r["measured_rho"]
            cells = [str(r["dataset_size"]), f"{r['rho']:g}"]
            cells.append(f"{m['reference']:.2f} / {m['held_out']:.2f}")
            cells += [_rate(r["success"][p]) for p in planners]
            cells += [_diff(r["vs_mcts"].get(p)) for p in others]
            lines.append("| " + " | ".join(cells) + " |")
    places = summary.get("placements") or []
    if places:
        lines += [
            "",
            "## Where the practical models sit",
            "",
            "The Spearman correlation of each model's own MDE with its mean's true error "
            "on the held-out pours (the knob's rho, measured the same way):",
            "",
        ]
        models = list(dict.fromkeys(p["model"] for p in places))
        lines += ["| plant | size | " + " | ".join(models) + " |"]
        lines += ["|---|---|" + "---|" * len(models)]
        for plant in s["plants"]:
            for size in s["sizes"]:
                got = {
                    p["model"]: p["rho"]
                    for p in places
                    if p["plant"] == plant and p["dataset_size"] == size
                }
                cells = ["-" if got.get(m) is None else f"{got[m]:.2f}" for m in models]
                lines.append(f"| {plant} | {size} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _figure(summary: Mapping[str, Any], out: Path) -> Path | None:
    try:
        import matplotlib
    except ImportError:
        return None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = summary["settings"]
    others = [p for p in s["planners"] if p != BASELINE]
    sizes = sorted(s["sizes"], reverse=True)
    fig, axes = plt.subplots(
        len(others),
        len(sizes),
        figsize=(3.2 * len(sizes), 2.6 * len(others)),
        squeeze=False,
        sharex=True,
        sharey=True,
    )
    for i, planner in enumerate(others):
        for j, size in enumerate(sizes):
            ax = axes[i][j]
            for k, plant in enumerate(s["plants"]):
                rows = [
                    r
                    for r in summary["rows"]
                    if r["plant"] == plant and r["dataset_size"] == size and planner in r["vs_mcts"]
                ]
                x = [r["rho"] + 0.012 * (k - 1) for r in rows]
                y = [100 * r["vs_mcts"][planner]["difference"] for r in rows]
                lo = [100 * r["vs_mcts"][planner]["ci95"][0] for r in rows]
                hi = [100 * r["vs_mcts"][planner]["ci95"][1] for r in rows]
                err = [[b - a for a, b in zip(lo, y, strict=True)]]
                err.append([b - a for a, b in zip(y, hi, strict=True)])
                bars = ax.errorbar(x, y, yerr=err, marker="o", ms=3, capsize=2, label=plant)
                # the practical models' own rho on this plant, as ticks along the bottom
                rhos = [
                    p["rho"]
                    for p in summary.get("placements") or []
                    if p["plant"] == plant and p["dataset_size"] == size and p["rho"] is not None
                ]
                ax.plot(
                    rhos,
                    [-50.0 + 3.0 * k] * len(rhos),
                    "|",
                    ms=8,
                    color=bars.lines[0].get_color(),
                )
            ax.axhline(0.0, color="0.5", lw=0.8)

            if i == 0:
                ax.set_title(f"{size} points")
            if j == 0:
                ax.set_ylabel(f"{_label(planner)} - MCTS\n(points)")
            if i == len(others) - 1:
                ax.set_xlabel("rho (MDE vs true error)")
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    path = out / "knob.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_knob_report(summary: Mapping[str, Any], out: Path) -> Path:
    """Write ``knob.md`` and ``knob.png`` into ``out``; return the report's path."""
    path = out / "knob.md"
    text = format_knob(summary)
    fig = _figure(summary, out)
    if fig is not None:
        text += (
            f"\n![each planner minus MCTS against rho]({fig.name})\n\n"
            "Each planner minus MCTS (points, 95 % paired bootstrap interval) against rho, "
            "one line per plant; the ticks along the bottom are the practical models' own "
            "rho on that plant (the table above).\n"
        )
    from uamcts.environment import report_lines

    path.write_text(text + "\n" + "\n".join(report_lines()))
    return path
