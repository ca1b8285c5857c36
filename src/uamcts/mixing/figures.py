"""The mixing reproduction's figures (``docs/mixing.md``): the analogue of the paper's
Fig. 3 (the true level and concentration after each pour of MCTS and UA-MCTS-1) and of
Fig. 4, one picture per state dimension (the executed pours of each bottle over the
model's standard deviation of that dimension) and the concentration's final error
(:data:`CONCENTRATION_ERROR`)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from uamcts.mixing.plant import BOTTLES
from uamcts.pouring.error_figures import FinalError
from uamcts.pouring.figures import (
    FIG3_BASELINE,
    FIG3_PLANNER,
    FIG3_XLABEL,
    dodge_note,
    fig3_trials,
    path_styles,
    plot_path,
)
from uamcts.pouring.plant import default_alpha_grid, default_d_grid

__all__ = [
    "CONCENTRATION_ERROR",
    "DIMENSIONS",
    "dimension_unit",
    "fig_actions_dimension",
    "fig_states",
]

#: The state dimensions: (record key suffix, axis label, unit).
DIMENSIONS = (("level", "level", "%"), ("concentration", "concentration", "g/l"))


def dimension_unit(dimension: int) -> str:
    """The unit of a state dimension (0 level, 1 concentration) as the report writes it
    beside a quantity: ``% level``, ``g/l``."""
    _, label, unit = DIMENSIONS[dimension]
    return f"{unit} {label}" if unit == "%" else unit


#: The concentration's final error, beside the level's, in the final-error figure.
CONCENTRATION_ERROR = FinalError(
    "concentration",
    "final_true_concentration",
    "y_ref",
    "tolerance_y",
    dimension_unit(1),
    "y_ref",
    "c_y",
)

#: The pair Fig. 3 compares, as the paper's does.
_PAIR = (FIG3_BASELINE, FIG3_PLANNER)


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def fig_states(records: Sequence[dict[str, Any]], size: int, path: Path) -> tuple[str, str] | None:
    """Fig. 3's analogue: for up to two trials where UA-MCTS-1 succeeds and MCTS fails,
    and one drawn at random, the true level (top) and concentration (bottom) after each
    pour, with the goal box. Returns the file name and a caption, or ``None`` when the
    run has no trial of both planners."""
    pick = fig3_trials(records, size)
    if pick is None:
        return None
    by, chosen = pick.by, pick.chosen
    plt = _plt()
    fig, axes = plt.subplots(
        2, len(chosen), figsize=(4.2 * len(chosen), 5.6), squeeze=False, sharex="col"
    )
    panels = []
    for col, t in enumerate(chosen):
        ref = by[(FIG3_BASELINE, t)]
        boxes = ((ref["x_ref"], ref["tolerance"]), (ref["y_ref"], ref["tolerance_y"]))
        paths = {
            p: [(0.0, 0.0)]
            + [tuple(s[f"true_{key}"] for key, _, _ in DIMENSIONS) for s in by[(p, t)]["steps"]]
            for p in _PAIR
        }
        styles = path_styles(paths)
        panels.append(styles)
        for row, ((_, label, unit), (centre, half)) in enumerate(
            zip(DIMENSIONS, boxes, strict=True)
        ):
            ax = axes[row][col]
            ax.axhspan(centre - half, centre + half, color="tab:green", alpha=0.2, label="goal")
            for planner in _PAIR:
                values = [point[row] for point in paths[planner]]
                plot_path(ax, values, styles[planner], planner, by[(planner, t)]["success"])
            ax.set_ylabel(f"true {label} [{unit}]")
            ax.xaxis.get_major_locator().set_params(integer=True)
            if row == 0:
                targets = f"x_ref = {centre:.1f} %, y_ref = {ref['y_ref']:.2f} g/l"
                ax.set_title(f"trial {t} ({pick.how(t)})\n{targets}", fontsize=9)
                ax.legend(fontsize=7, loc="lower right")
            else:
                ax.set_xlabel(FIG3_XLABEL)
    fig.suptitle(f"State after each action, {size}-point model (cf. the paper's Fig. 3)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path.name, pick.caption() + dodge_note(panels)


def fig_actions_dimension(
    records: Sequence[dict[str, Any]],
    model: Any,
    size: int,
    planners: Sequence[str],
    dimension: int,
    path: Path,
) -> str:
    """Fig. 4's analogue for one state dimension (0 level, 1 concentration): one row per
    bottle, one column per planner; the background is the model's standard deviation of
    that dimension over ``(alpha, d)`` at the mean state the planners poured that bottle
    from, the markers are the executed pours of that bottle (o the first pour of an
    episode, x later ones)."""
    label = DIMENSIONS[dimension][1]
    alphas, ds = default_alpha_grid(), default_d_grid()
    a_fine = np.linspace(alphas[0] - 0.1, alphas[-1] + 0.1, 80)
    d_fine = np.linspace(ds[0] - 0.05, ds[-1] + 0.05, 80)
    aa, dd = np.meshgrid(a_fine, d_fine, indexing="ij")
    steps = [
        (r["planner"], s)
        for r in records
        if int(r["dataset_size"]) == size and r["planner"] in planners
        for s in r["steps"]
    ]
    plt = _plt()
    fig, axes = plt.subplots(
        len(BOTTLES),
        len(planners),
        figsize=(3.6 * len(planners), 3.2 * len(BOTTLES)),
        squeeze=False,
        sharex=True,
        sharey=True,
    )
    rng = np.random.default_rng(0)  # jitter only spreads overlapping markers
    for b, bottle in enumerate(BOTTLES):
        mine = [(p, s) for p, s in steps if int(s["bottle"]) == b]
        if mine:
            x0 = float(np.mean([s["level_before"] for _, s in mine]))
            y0 = float(np.mean([s["concentration_before"] for _, s in mine]))
        else:
            x0 = y0 = 0.0
        Z = np.column_stack(
            [
                np.full(aa.size, x0),
                np.full(aa.size, y0),
                np.full(aa.size, float(b)),
                aa.ravel(),
                dd.ravel(),
            ]
        )
        _, var = model.predict_mean_var(Z)
        std = np.sqrt(np.maximum(np.asarray(var)[:, dimension], 0.0)).reshape(aa.shape)
        mesh = None
        for ax, planner in zip(axes[b], planners, strict=True):
            mesh = ax.pcolormesh(aa, dd, std, shading="auto", cmap="viridis")
            for first, style in ((True, "o"), (False, "x")):
                pts = np.array(
                    [
                        [s["alpha"], s["d"]]
                        for p, s in mine
                        if p == planner and (s["step"] == 0) == first
                    ]
                ).reshape(-1, 2)
                if len(pts):
                    jit = rng.normal(0.0, [0.02, 0.012], size=pts.shape)
                    ax.plot(*(pts + jit).T, style, color="white", ms=4, mew=1.0, alpha=0.85)
            if b == 0:
                ax.set_title(planner, fontsize=9)
            if b == len(BOTTLES) - 1:
                ax.set_xlabel("alpha [rad]")
        axes[b][0].set_ylabel(
            f"{bottle} bottle\nfrom {x0:.0f} %, {y0:.1f} g/l on average\nd [s]", fontsize=8
        )
        if mesh is not None:
            fig.colorbar(
                mesh,
                ax=axes[b].tolist(),
                label=f"std of the next {label} [{dimension_unit(dimension)}]",
            )
    fig.suptitle(
        f"Executed actions over the {size}-point model's standard deviation of the {label} "
        "(cf. the paper's Fig. 4; o first action, x later actions)",
        fontsize=9,
    )
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path.name
