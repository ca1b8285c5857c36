"""The pouring reproduction's figures: the paper's Fig. 3 (the level after each action of
MCTS and UA-MCTS-1) and Fig. 4 (the executed actions over the GP's standard deviation).
How to read them: ``docs/results.md``."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from uamcts.pouring.plant import default_alpha_grid, default_d_grid

if TYPE_CHECKING:
    from uamcts.models.gp import GPModel

__all__ = [
    "FIG3_BASELINE",
    "FIG3_DODGE",
    "FIG3_PLANNER",
    "FIG3_XLABEL",
    "Fig3Trials",
    "PathStyle",
    "dodge_note",
    "fig3_trials",
    "fig4_caption",
    "fig_actions",
    "fig_levels",
    "mde_relation",
    "path_styles",
    "plot_path",
]

#: The pair of planners the paper's Fig. 3 compares.
FIG3_BASELINE, FIG3_PLANNER = "mcts", "ua-mcts-1"
#: The x axis of every Fig. 3 (pouring and mixing alike).
FIG3_XLABEL = "actions executed"
#: How Fig. 3 draws the planners, in order: colour, marker, marker size, line style (a
#: large marker under a small one, a solid line under a dashed one, so both show).
_FIG3_LOOKS = (("tab:red", "o", 7.0, "-"), ("tab:blue", "s", 4.0, "--"))
#: The sideways distance (in actions) between planners whose paths share a point.
FIG3_DODGE = 0.08


@dataclass(frozen=True)
class PathStyle:
    """How Fig. 3 draws one planner's path: ``colour``, ``marker``, ``markersize``,
    ``linestyle``, ``offset`` (its shift along the action axis, nonzero when its path
    shares a point after the start with another planner's) and ``same_as`` (the first
    planner whose path it repeats point for point, or ``None``)."""

    colour: str
    marker: str
    markersize: float
    linestyle: str
    offset: float
    same_as: str | None


def path_styles(paths: Mapping[str, Sequence[Any]], rel_tol: float = 0.02) -> dict[str, PathStyle]:
    """The style of each planner's path in one Fig. 3 panel. ``paths[planner]`` holds the
    state after each action, the start first (a number or a vector per point, one
    component per plotted row). Two values coincide when they differ by at most
    ``rel_tol`` of that component's range over all paths (what looks like one marker);
    when two paths share a value after the start (in any component), all paths are
    spread sideways by :data:`FIG3_DODGE`, and a path that coincides with an earlier one
    at every point names it in ``same_as``."""
    names = list(paths)
    arrays = [np.asarray(paths[n], dtype=np.float64).reshape(len(paths[n]), -1) for n in names]
    stacked = [a for a in arrays if a.size]
    if stacked:
        every = np.concatenate(stacked)
        tol = rel_tol * np.maximum(every.max(axis=0) - every.min(axis=0), 1e-9)
    else:
        tol = np.zeros(1)

    def close(a: np.ndarray, b: np.ndarray, k: int) -> bool:
        return bool(np.all(np.abs(a[k] - b[k]) <= tol))

    shared = any(
        bool(np.any(np.abs(a[k] - b[k]) <= tol))
        for i, a in enumerate(arrays)
        for b in arrays[i + 1 :]
        for k in range(1, min(len(a), len(b)))
    )
    styles = {}
    for i, (name, a) in enumerate(zip(names, arrays, strict=True)):
        same = next(
            (
                names[j]
                for j in range(i)
                if len(arrays[j]) == len(a) and all(close(arrays[j], a, k) for k in range(len(a)))
            ),
            None,
        )
        colour, marker, size, line = _FIG3_LOOKS[i % len(_FIG3_LOOKS)]
        offset = (i - (len(names) - 1) / 2) * FIG3_DODGE if shared else 0.0
        styles[name] = PathStyle(colour, marker, size, line, offset, same)
    return styles


def dodge_note(panels: Sequence[Mapping[str, PathStyle]]) -> str:
    """The caption's sentence on coinciding paths, empty when no panel has any."""
    if not any(st.offset for styles in panels for st in styles.values()):
        return ""
    note = (
        " Where the planners' paths share a point, their lines are drawn side by side "
        f"({FIG3_DODGE:g} action apart) so that each stays visible"
    )
    if any(st.same_as for styles in panels for st in styles.values()):
        note += "; the legend says where one planner took the same path as another"
    return note + "."


def fig4_caption(
    mde: str, dimension: str = "level", unit: str = "% level", other: str | None = None
) -> str:
    """Fig. 4's caption: what the colour is, with its unit, and how the run's MDE ``mde``
    relates to it, or ``other``: whose MDE the planners used instead (the knob's, a
    data-free model's)."""
    text = (
        f"The colour is the model's predictive standard deviation of the {dimension} after "
        f"the action, in {unit}, from the state the actions were taken from (as in the "
        "paper's Fig. 4); o marks an episode's first action, x a later one (jittered a "
        "little so that repeated actions stay apart)."
    )
    relation = other or mde_relation(mde, unit)
    return text + (f" The planners' MDE here ({mde}) is {relation}." if relation else "")


def mde_relation(mde: str, unit: str) -> str:
    """How the MDE ``mde`` relates to the model's standard deviation in ``unit``, with
    the MDE's unit (for Fig. 4's caption); empty for an MDE this does not know."""
    return {
        "variance": f"its square, in ({unit})²",
        "std": f"the standard deviation itself, in {unit}",
        "normalized": "its square over the prior variance, unitless",
        "normalized-variance": (
            "the sum over both dimensions of each variance over its tolerance squared, unitless"
        ),
        "exceed-tolerance": (
            "the probability that some dimension misses its tolerance, unitless, from both "
            "dimensions' standard deviations"
        ),
    }.get(mde, "")


@dataclass(frozen=True)
class Fig3Trials:
    """The trials a Fig. 3 shows: ``by[(planner, trial)]`` the records of the size, the
    ``trials`` both planners ran, the ``chosen`` ones, the trials UA-MCTS-1 won
    (``wins``) and lost (``losses``) against MCTS."""

    by: dict[tuple[str, int], dict[str, Any]]
    trials: list[int]
    chosen: list[int]
    wins: list[int]
    losses: list[int]

    def how(self, trial: int) -> str:
        """Why ``trial`` is shown, for its panel's title."""
        return "chosen: UA-MCTS-1 wins" if trial in self.wins[:2] else "drawn at random"

    def caption(self) -> str:
        return (
            "The panels show up to two trials in which UA-MCTS-1 succeeds and MCTS fails, "
            "chosen for that, and one trial drawn at random. In this run UA-MCTS-1 "
            f"succeeded where MCTS failed in {len(self.wins)} of {len(self.trials)} trials, "
            f"and MCTS succeeded where UA-MCTS-1 failed in {len(self.losses)}."
        )


def fig3_trials(records: Sequence[dict[str, Any]], size: int) -> Fig3Trials | None:
    """Up to two trials of the ``size``-point model where UA-MCTS-1 succeeds and MCTS
    fails (what the paper's Fig. 3 shows) and one drawn at random, so that the picture is
    not only the best case; ``None`` when no trial has both planners."""
    base, ours = FIG3_BASELINE, FIG3_PLANNER
    by = {(r["planner"], r["trial"]): r for r in records if int(r["dataset_size"]) == size}
    trials = sorted({t for (p, t) in by if p == base} & {t for (p, t) in by if p == ours})
    if not trials:
        return None
    wins = [t for t in trials if not by[(base, t)]["success"] and by[(ours, t)]["success"]]
    losses = [t for t in trials if by[(base, t)]["success"] and not by[(ours, t)]["success"]]
    chosen = wins[:2]
    rest = [t for t in trials if t not in chosen]
    rng = np.random.default_rng(0)
    chosen += [int(rng.choice(rest))] if rest else []
    chosen += [t for t in rest if t not in chosen][: max(0, 3 - len(chosen))]
    return Fig3Trials(by, trials, chosen[:3], wins, losses)


def fig_levels(records: Sequence[dict[str, Any]], size: int, path: Path) -> tuple[str, str] | None:
    """Fig. 3: the level after each action of MCTS and UA-MCTS-1 in a few trials. Returns
    the file name and a caption that says how the trials were chosen."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pick = fig3_trials(records, size)
    if pick is None:
        return None
    pair = (FIG3_BASELINE, FIG3_PLANNER)
    by, chosen = pick.by, pick.chosen
    fig, axes = plt.subplots(1, len(chosen), figsize=(4.2 * len(chosen), 3.4), squeeze=False)
    panels = []
    for ax, t in zip(axes[0], chosen, strict=True):
        rec = by[(FIG3_BASELINE, t)]
        x_ref, c = rec["x_ref"], rec["tolerance"]
        ax.axhspan(x_ref - c, x_ref + c, color="tab:green", alpha=0.2, label="goal")
        paths = {p: [0.0] + [s["true_level"] for s in by[(p, t)]["steps"]] for p in pair}
        styles = path_styles(paths)
        panels.append(styles)
        for planner in pair:
            plot_path(ax, paths[planner], styles[planner], planner, by[(planner, t)]["success"])
        ax.set_xlabel(FIG3_XLABEL)
        ax.xaxis.get_major_locator().set_params(integer=True)
        ax.set_ylabel("true level [%]")
        ax.set_title(f"trial {t} ({pick.how(t)})\nx_ref = {x_ref:.1f} %", fontsize=9)
        ax.legend(fontsize=7, loc="lower right")
    fig.suptitle(f"Level after each action, {size}-point GP (cf. the paper's Fig. 3)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path.name, pick.caption() + dodge_note(panels)


def plot_path(
    ax: Any, values: Sequence[float], style: PathStyle, planner: str, success: bool
) -> None:
    """Draw one planner's path of a Fig. 3 panel, its legend entry saying the outcome
    and the planner whose path it repeats, if any."""
    label = f"{planner} ({'success' if success else 'failure'}"
    label += f"; same path as {style.same_as})" if style.same_as else ")"
    ax.plot(
        np.arange(len(values)) + style.offset,
        values,
        color=style.colour,
        marker=style.marker,
        markersize=style.markersize,
        linestyle=style.linestyle,
        label=label,
    )


def fig_actions(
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
    steps = {
        p: [
            (s, i)
            for r in records
            if r["planner"] == p and int(r["dataset_size"]) == size
            for i, s in enumerate(r["steps"])
        ]
        for p in planners
    }
    later_levels = [s["level_before"] for v in steps.values() for s, i in v if i > 0]
    # Row 1: first actions, all taken from the empty container, over the std at level 0.
    # Row 2: later actions over the std at the mean level they were taken from.
    bands = [(0.0, "first actions (o)\nfrom level 0", 0)]
    if later_levels:
        lv = float(np.mean(later_levels))
        bands.append((lv, f"later actions (x)\nfrom {lv:.0f} % on average", 1))
    fig, axes = plt.subplots(
        len(bands),
        len(planners),
        figsize=(3.6 * len(planners), 3.2 * len(bands)),
        squeeze=False,
        sharex=True,
        sharey=True,
    )
    rng = np.random.default_rng(0)  # jitter only spreads overlapping markers
    for row, (level, label, which) in enumerate(bands):
        Z = np.column_stack([np.full(aa.size, level), aa.ravel(), dd.ravel()])
        _, var = model.predict_mean_var(Z)
        std = np.sqrt(var).reshape(aa.shape)
        mesh = None
        for ax, planner in zip(axes[row], planners, strict=True):
            mesh = ax.pcolormesh(aa, dd, std, shading="auto", cmap="viridis")
            pick = [s for s, i in steps[planner] if (i > 0) == bool(which)]
            pts = np.array([[s["alpha"], s["d"]] for s in pick]).reshape(-1, 2)
            if len(pts):
                jit = rng.normal(0.0, [0.02, 0.012], size=pts.shape)
                style = "x" if which else "o"
                ax.plot(*(pts + jit).T, style, color="white", ms=4, mew=1.0, alpha=0.85)
            if row == 0:
                ax.set_title(planner, fontsize=9)
            if row == len(bands) - 1:
                ax.set_xlabel("alpha [rad]")
        axes[row][0].set_ylabel(f"{label}\nd [s]", fontsize=8)
        if mesh is not None:
            fig.colorbar(mesh, ax=axes[row].tolist(), label="GP std of the next level [% level]")
    fig.suptitle(
        f"Executed actions on the {size}-point GP's standard deviation at the level they "
        "were taken from (cf. the paper's Fig. 4)",
        fontsize=9,
    )
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path.name
