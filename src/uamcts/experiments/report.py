"""The reproduction report: ``report.md`` with Table I and Table II beside the paper's,
and the figures (the paper's Figs. 3 and 4). How to read them: ``docs/results.md``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from uamcts.experiments.paper import TABLE1_MSE
from uamcts.experiments.settings import ReproduceSettings
from uamcts.pouring.plant import default_alpha_grid, default_d_grid

if TYPE_CHECKING:
    from uamcts.experiments.outcome import ReproductionOutcome
    from uamcts.models.gp import GPModel

__all__ = ["command_line", "write_report"]


#: Settings with a command-line option of their own, given when not the default.
_OPTIONS = ("h", "tau", "w", "mde", "reward", "measure", "model")


def command_line(settings: ReproduceSettings) -> str:
    """The ``uamcts reproduce`` command that produces these settings."""
    s = settings
    default = ReproduceSettings()
    parts = ["uamcts reproduce", f"--trials {s.trials}"]
    if s.seconds is not None:
        parts.append(f"--seconds {s.seconds:g}")
    if s.iterations is not None:
        parts.append(f"--iterations {s.iterations}")
    parts += [f"--seed {s.seed}", f"--data-seed {s.data_seed}"]
    parts.append("--planners " + " ".join(s.planners))
    parts.append("--sizes " + " ".join(str(x) for x in s.sizes))
    for name in _OPTIONS:
        value = getattr(s, name)
        if value != getattr(default, name):
            parts.append(f"--{name} {value}")
    return " ".join(parts)


def _fig_levels(records: Sequence[dict[str, Any]], size: int, path: Path) -> str | None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    by = {(r["planner"], r["trial"]): r for r in records if int(r["dataset_size"]) == size}
    trials = sorted({t for (p, t) in by if p == "mcts"} & {t for (p, t) in by if p == "ua-mcts-1"})
    if not trials:
        return None
    # Prefer trials where the two planners disagree (MCTS fails, UA-MCTS-1 succeeds).
    trials.sort(
        key=lambda t: (
            not (not by[("mcts", t)]["success"] and by[("ua-mcts-1", t)]["success"]),
            t,
        )
    )
    chosen = trials[:3]
    fig, axes = plt.subplots(1, len(chosen), figsize=(4.2 * len(chosen), 3.4), squeeze=False)
    for ax, t in zip(axes[0], chosen, strict=True):
        rec = by[("mcts", t)]
        x_ref, c = rec["x_ref"], rec["tolerance"]
        ax.axhspan(x_ref - c, x_ref + c, color="tab:green", alpha=0.2, label="goal")
        for planner, colour in (("mcts", "tab:red"), ("ua-mcts-1", "tab:blue")):
            r = by[(planner, t)]
            levels = [0.0] + [s["true_level"] for s in r["steps"]]
            ok = "success" if r["success"] else "failure"
            ax.plot(range(len(levels)), levels, "o-", color=colour, label=f"{planner} ({ok})")
        ax.set_xlabel("action")
        ax.xaxis.get_major_locator().set_params(integer=True)
        ax.set_ylabel("true level [%]")
        ax.set_title(f"trial {t}, x_ref = {x_ref:.1f} %")
        ax.legend(fontsize=7, loc="lower right")
    fig.suptitle(f"Level after each action, {size}-point GP (cf. the paper's Fig. 3)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path.name


def _fig_actions(
    records: Sequence[dict[str, Any]],
    model: GPModel,
    size: int,
    planners: Sequence[str],
    path: Path,
) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    alphas = default_alpha_grid()
    ds = default_d_grid()
    a_fine = np.linspace(alphas[0] - 0.1, alphas[-1] + 0.1, 80)
    d_fine = np.linspace(ds[0] - 0.05, ds[-1] + 0.05, 80)
    aa, dd = np.meshgrid(a_fine, d_fine, indexing="ij")
    Z = np.column_stack([np.zeros(aa.size), aa.ravel(), dd.ravel()])
    _, var = model.predict_mean_var(Z)
    std = np.sqrt(var).reshape(aa.shape)
    fig, axes = plt.subplots(
        1, len(planners), figsize=(3.6 * len(planners), 3.4), squeeze=False, sharey=True
    )
    mesh = None
    for ax, planner in zip(axes[0], planners, strict=True):
        mesh = ax.pcolormesh(aa, dd, std, shading="auto", cmap="viridis")
        steps = [
            (s, i)
            for r in records
            if r["planner"] == planner and int(r["dataset_size"]) == size
            for i, s in enumerate(r["steps"])
        ]
        first = np.array([[s["alpha"], s["d"]] for s, i in steps if i == 0]).reshape(-1, 2)
        later = np.array([[s["alpha"], s["d"]] for s, i in steps if i > 0]).reshape(-1, 2)
        rng = np.random.default_rng(0)  # jitter only spreads overlapping markers
        for pts, style in ((first, "o"), (later, "x")):
            if len(pts):
                jit = rng.normal(0.0, [0.02, 0.012], size=pts.shape)
                ax.plot(*(pts + jit).T, style, color="white", ms=4, mew=1.0, alpha=0.85)
        ax.set_title(planner)
        ax.set_xlabel("alpha [rad]")
    axes[0][0].set_ylabel("d [s]")
    if mesh is not None:
        fig.colorbar(mesh, ax=axes[0].tolist(), label="GP std at level 0 [% level]")
    fig.suptitle(
        f"Executed actions on the {size}-point GP's standard deviation "
        "(o: first action, x: later ones; cf. the paper's Fig. 4)",
        fontsize=9,
    )
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path.name


def write_report(outcome: ReproductionOutcome, models: Mapping[int, GPModel]) -> Path:
    """Write ``report.md`` (and its PNG figures) into the outcome's folder."""
    s = outcome.settings
    records = outcome.records
    out = outcome.out
    lines = ["# uamcts reproduction report", ""]
    lines += [
        "Produced by:",
        "",
        "```",
        command_line(s),
        "```",
        "",
        f"Episodes recorded: {len(records)} of "
        f"{s.trials * len(s.planners) * len(s.sizes)}"
        + (" (interrupted: run the same command to resume)" if outcome.interrupted else ""),
        "",
        "Settings (`settings.json`): " + ", ".join(f"{k}={v}" for k, v in s.to_dict().items()),
        "",
        "## Table I: GP test MSE, (% level)^2",
        "",
        "| dataset size | " + " | ".join(str(r.dataset_size) for r in outcome.table1) + " |",
        "|---|" + "---|" * len(outcome.table1),
        "| paper | "
        + " | ".join(f"{TABLE1_MSE.get(r.dataset_size, float('nan')):.1f}" for r in outcome.table1)
        + " |",
        "| this run | " + " | ".join(f"{r.mse:.1f}" for r in outcome.table1) + " |",
        "",
    ]
    warned = [(r.dataset_size, w) for r in outcome.table1 for w in r.fit_warnings]
    if warned:
        lines.append("GP fit warnings (recorded, not hidden):")
        lines.append("")
        lines += [f"- {n}-point GP: {w}" for n, w in warned]
        lines.append("")
    lines += [
        "## Table II: closed-loop results",
        "",
        "Success: the true final level lies within x_ref ± c. 95 % Wilson intervals. "
        "The paper's numbers come from a real robot; what should carry over is the shape.",
        "",
        "| size | planner | trials | success | 95 % CI | paper | actions mean (std) | paper |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in outcome.table2:
        lo, hi = r["success_ci95"]
        ps = r["paper_success_rate"]
        n = r["trials"]
        lines.append(
            f"| {r['dataset_size']} | {r['planner']} | {n} | "
            + (f"{100 * r['success_rate']:.0f} %" if n else "-")
            + f" | [{100 * lo:.0f}, {100 * hi:.0f}] | "
            + (f"{100 * ps:.0f} %" if ps is not None else "-")
            + " | "
            + (f"{r['actions_mean']:.2f} ({r['actions_std']:.2f})" if n else "-")
            + " | "
            + (f"{r['paper_actions_mean']:.2f} ({r['paper_actions_std']:.2f})" if ps else "-")
            + " |"
        )
    lines.append("")
    figures = []
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        lines.append("Figures skipped: matplotlib is not installed (`pip install uamcts[plots]`).")
    else:
        small = min(s.sizes)
        f3 = _fig_levels(records, small, out / "fig3_levels.png")
        if f3:
            figures.append(("Level after each action: MCTS and UA-MCTS-1 (Fig. 3)", f3))
        if small in models:
            f4 = _fig_actions(records, models[small], small, s.planners, out / "fig4_actions.png")
            figures.append(("Executed actions over the GP's standard deviation (Fig. 4)", f4))
    for title, name in figures:
        lines += [f"## {title}", "", f"![{title}]({name})", ""]
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path
