"""The report of a tuning study: ``tune.md`` with the tuned values, the held-out
comparison with the paper's values and the ranking, and Optuna's parameter importances
and slice plots as pictures (``docs/results.md``)."""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from uamcts.engine.registry import get_planner_spec

__all__ = ["write_tune_report"]


def _values(d: Mapping[str, float]) -> str:
    return ", ".join(f"{k} {v:.3g}" for k, v in d.items())


def write_tune_report(
    summary: Mapping[str, Any], studies: Mapping[tuple[str, int], Any], out: Path
) -> Path:
    """Write ``tune.md`` and its figures into ``out``; return the report's path."""
    s = summary["settings"]
    lines = [
        "# uamcts tuning study",
        "",
        f"Per planner and model size, {s['candidates']} TPE candidates (sampler seed "
        f"{s['sampler_seed']}), each scored on {s['tuning_trials']} tuning trials (seed "
        f"{s['seed']}); the best one and the paper's values then on {s['held_out_trials']} "
        f"held-out trials (seed {s['held_out_seed']}, which the study never saw), paired. "
        f"Budget per decision: "
        + (f"{s['iterations']} iterations" if s["iterations"] else f"{s['seconds']} s")
        + f"; data seed {s['data_seed']}.",
        "",
        "## Tuned values against the paper's, on held-out trials",
        "",
        "Difference: tuned minus the paper's values, in points, with its 95 % paired "
        "bootstrap interval and the exact McNemar p.",
        "",
        "| planner | size | paper's values | tuned values | tuning success | held out: paper's "
        "| held out: tuned | difference [95 % CI] (p) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in summary["rows"]:
        d = r["tuned_minus_paper"]
        lo, hi = d["ci95"]
        lines.append(
            f"| {get_planner_spec(r['planner']).label} | {r['dataset_size']} | "
            f"{_values(r['paper'])} | {_values(r['tuned'])} | {100 * r['tuning_success']:.0f} % "
            f"| {100 * r['held_out_paper']:.0f} % | {100 * r['held_out_tuned']:.0f} % | "
            f"{100 * d['difference']:+.0f} [{100 * lo:+.0f}, {100 * hi:+.0f}] "
            f"({d['mcnemar_p']:.2g}) |"
        )
    lines += ["", "## Ranking on held-out trials", ""]
    lines += ["| size | with the paper's values | tuned |", "|---|---|---|"]
    for e in summary["ranking"]:
        cells = []
        for variant in ("paper", "tuned"):
            rates = e[f"{variant}_success"]
            cells.append(
                " > ".join(
                    f"{get_planner_spec(p).label} {100 * rates[p]:.0f} %" for p in e[variant]
                )
            )
        lines.append(f"| {e['dataset_size']} | {cells[0]} | {cells[1]} |")
    lines += [
        "",
        "Paired differences between planners on the held-out trials (first minus second, "
        "points [95 % CI], McNemar's p), with the paper's values and tuned:",
        "",
        "| size | pair | the paper's values | tuned |",
        "|---|---|---|---|",
    ]
    for e in summary["ranking"]:
        tuned = {(q["a"], q["b"]): q for q in e["tuned_pairs"]}
        for q in e["paper_pairs"]:
            cells = [_pair_text(q), _pair_text(tuned[(q["a"], q["b"])])]
            lines.append(f"| {e['dataset_size']} | {q['a']} - {q['b']} | {cells[0]} | {cells[1]} |")
    figures = _figures(studies, out)
    for title, name in figures:
        lines += ["", f"## {title}", "", f"![{title}]({name})"]
    from uamcts.environment import report_lines

    lines += ["", *report_lines()]
    path = out / "tune.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def _pair_text(q: Mapping[str, Any]) -> str:
    lo, hi = q["ci95"]
    return (
        f"{100 * q['difference']:+.0f} [{100 * lo:+.0f}, {100 * hi:+.0f}] (p {q['mcnemar_p']:.2g})"
    )


def _figures(studies: Mapping[tuple[str, int], Any], out: Path) -> list[tuple[str, str]]:
    try:
        import matplotlib
    except ImportError:
        return []
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import optuna

    planners = list(dict.fromkeys(p for p, _ in studies))
    sizes = sorted({s for _, s in studies}, reverse=True)
    figures = []
    # Slice plots: success on the tuning trials against each parameter, per size.
    for planner in planners:
        params = list(get_planner_spec(planner).search_space)
        fig, axes = plt.subplots(
            1, len(params), figsize=(4.0 * len(params), 3.2), squeeze=False, sharey=True
        )
        for ax, name in zip(axes[0], params, strict=True):
            for size in sizes:
                trials = [
                    t
                    for t in studies[(planner, size)].get_trials(deepcopy=False)
                    if t.state == optuna.trial.TrialState.COMPLETE
                ]
                ax.plot(
                    [t.params[name] for t in trials],
                    [100 * t.value for t in trials],
                    "o",
                    ms=4,
                    alpha=0.7,
                    label=f"{size} points",
                )
            ax.set_xscale("log")
            ax.set_xlabel(name)
        axes[0][0].set_ylabel("success on the tuning trials [%]")
        axes[0][-1].legend(fontsize=7)
        fig.suptitle(f"{get_planner_spec(planner).label}: slice plot of the study", fontsize=9)
        fig.tight_layout()
        name = f"tune_slice_{planner}.png"
        fig.savefig(out / name, dpi=100)
        plt.close(fig)
        figures.append((f"Slice plot: {get_planner_spec(planner).label}", name))
    # Parameter importances (Optuna's default evaluator) where there is more than one.
    multi = [p for p in planners if len(get_planner_spec(p).search_space) > 1]
    for planner in multi:
        params = list(get_planner_spec(planner).search_space)
        fig, ax = plt.subplots(figsize=(5.0, 3.0))
        width = 0.8 / len(sizes)
        for i, size in enumerate(sizes):
            study = studies[(planner, size)]
            try:
                with warnings.catch_warnings():  # a small study: "importances will be equal"
                    warnings.simplefilter("ignore")
                    imp = optuna.importance.get_param_importances(study)
            except (RuntimeError, ValueError):  # too few completed trials
                continue
            ax.bar(
                [j + i * width for j in range(len(params))],
                [imp.get(p, 0.0) for p in params],
                width=width,
                label=f"{size} points",
            )
        ax.set_xticks([j + 0.4 - width / 2 for j in range(len(params))], params)
        ax.set_ylabel("importance")
        ax.legend(fontsize=7)
        ax.set_title(f"{get_planner_spec(planner).label}: parameter importances", fontsize=9)
        fig.tight_layout()
        name = f"tune_importance_{planner}.png"
        fig.savefig(out / name, dpi=100)
        plt.close(fig)
        figures.append((f"Parameter importances: {get_planner_spec(planner).label}", name))
    return figures
