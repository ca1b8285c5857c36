"""Grid against continuous actions for the four planners (docs/results.md, "Continuous
actions (the paper's Remark 2)"): every number and the figure of that section.

    .venv/bin/python scripts/continuous_experiment.py [--out runs/continuous] [--jobs 2]

The settings were fixed before any outcome was looked at:

- equal iterations: the quick reproduction (30 trials, 1000 iterations per decision, the
  four planners and the four GPs), once on the grid and once on the continuous box with
  the default widening (k_action 2, alpha_action 0.5: the root of a 1000-iteration search
  then holds about as many actions as the grid). Trials are paired by seed (the same
  target and plant noise in trial t), so each planner's continuous run is compared with
  its grid run trial by trial;
- equal time: the same at 0.1 s per decision with one worker (equal cores per decision);
  0.1 s rather than the paper's 0.5 s to stay within the compute budget;
- sensitivity: k_action in {0.5, 2, 8} x alpha_action in {0.25, 0.5, 0.75} on the
  10-point GP (model error large enough for the MDE to matter, unlike the 40-point one;
  the 5-point GP misfits every level), the four planners, 30 trials, 1000 iterations.

Every run is a resumable reproduction folder under ``--out``; a second call reuses what
is there. It prints the markdown of the section's tables and writes the figure.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

TRIALS = 30
ITERATIONS = 1000
SECONDS = 0.1
SENS_SIZE = 10
SENS_K = (0.5, 2.0, 8.0)
SENS_ALPHA = (0.25, 0.5, 0.75)


def _run(settings: Any, out: Path, jobs: int) -> tuple[list[dict[str, Any]], float]:
    from uamcts.experiments.reproduce import run_reproduction

    t0 = time.perf_counter()
    outcome = run_reproduction(settings, out, jobs=jobs, progress=False, report=False)
    wall = time.perf_counter() - t0
    print(f"{out.name}: {outcome.ran} episodes run, {outcome.skipped} resumed, {wall:.0f} s",
          file=sys.stderr)  # fmt: skip
    return list(outcome.records), wall


def _minus(text: str) -> str:
    """The typographic minus of docs/results.md."""
    return text.replace("-", "−")


def _by(records: list[dict[str, Any]], planner: str, size: int) -> dict[int, dict[str, Any]]:
    return {
        int(r["trial"]): r
        for r in records
        if r["planner"] == planner and int(r["dataset_size"]) == size
    }


def _error(r: dict[str, Any]) -> float:
    return abs(float(r["final_true_level"]) - float(r["x_ref"]))


def compare(
    grid: list[dict[str, Any]], cont: list[dict[str, Any]], planners: tuple[str, ...],
    sizes: tuple[int, ...],
) -> list[dict[str, Any]]:  # fmt: skip
    """Per planner and GP: success on each action space, the paired difference, the
    mean number of actions and the mean final-level error."""
    from uamcts.experiments.paired import paired_difference

    rows = []
    for size in sizes:
        for p in planners:
            g, c = _by(grid, p, size), _by(cont, p, size)
            trials = sorted(set(g) & set(c))
            diff = paired_difference(
                [bool(c[t]["success"]) for t in trials], [bool(g[t]["success"]) for t in trials]
            )
            rows.append(
                {
                    "planner": p,
                    "size": size,
                    "trials": len(trials),
                    "grid": diff.rate_b,
                    "continuous": diff.rate_a,
                    "difference": diff.to_dict(),
                    "difference_text": _minus(diff.text()),
                    "actions_grid": float(np.mean([g[t]["n_actions"] for t in trials])),
                    "actions_continuous": float(np.mean([c[t]["n_actions"] for t in trials])),
                    "error_grid": float(np.mean([_error(g[t]) for t in trials])),
                    "error_continuous": float(np.mean([_error(c[t]) for t in trials])),
                }
            )
    return rows


def executed_mde(
    grid: list[dict[str, Any]], cont: list[dict[str, Any]], planners: tuple[str, ...],
    sizes: tuple[int, ...],
) -> str:  # fmt: skip
    """The mean MDE of the executed actions (the model's, at the level planned from), per
    planner and GP, grid / continuous, as a markdown table."""

    def mean(records: list[dict[str, Any]], p: str, size: int) -> float:
        return float(np.mean([
            s["mde"] for r in records
            if r["planner"] == p and int(r["dataset_size"]) == size for s in r["steps"]
        ]))  # fmt: skip

    lines = [
        "| GP | " + " | ".join(_label(p) for p in planners) + " |",
        "|---:|" + "---:|" * len(planners),
    ]
    for size in sizes:
        cells = [f"{mean(grid, p, size):.2f} / {mean(cont, p, size):.2f}" for p in planners]
        lines.append(f"| {size} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _keyed(records: list[dict[str, Any]], planner: str) -> dict[tuple[int, int], bool]:
    return {
        (int(r["dataset_size"]), int(r["trial"])): bool(r["success"])
        for r in records
        if r["planner"] == planner
    }


def _pair(a: dict[tuple[int, int], bool], b: dict[tuple[int, int], bool]) -> Any:
    from uamcts.experiments.paired import paired_difference

    keys = sorted(set(a) & set(b))
    return paired_difference([a[k] for k in keys], [b[k] for k in keys])


def _iterations(records: list[dict[str, Any]], planner: str) -> float:
    """Mean iterations per decision of a planner."""
    its = [s["iterations"] for r in records if r["planner"] == planner for s in r["steps"]]
    return float(np.mean(its))


def pooled(
    grid: list[dict[str, Any]], cont: list[dict[str, Any]], planners: tuple[str, ...]
) -> str:
    """Per planner, over every GP's trials together (paired by GP and trial): continuous
    minus grid, and minus MCTS on each action space, as a markdown table."""
    lines = [
        "| planner | trials | grid | continuous | continuous − grid [95 %] (McNemar p) "
        "| − MCTS, grid | − MCTS, continuous | iterations per decision, grid / cont. |",
        "|---|---:|---:|---:|---|---|---|---:|",
    ]
    base_g, base_c = _keyed(grid, planners[0]), _keyed(cont, planners[0])
    for p in planners:
        g, c = _keyed(grid, p), _keyed(cont, p)
        d = _pair(c, g)
        vs = ("—", "—")
        if p != planners[0]:
            vs = (_minus(_pair(g, base_g).text()), _minus(_pair(c, base_c).text()))
        lines.append(
            f"| {_label(p)} | {d.n} | {100 * d.rate_b:.0f} % | {100 * d.rate_a:.0f} % "
            f"| {_minus(d.text())} | {vs[0]} | {vs[1]} "
            f"| {_iterations(grid, p):,.0f} / {_iterations(cont, p):,.0f} |"
        )
    return "\n".join(lines)


def versus_mcts(
    records: list[dict[str, Any]], planners: tuple[str, ...], sizes: tuple[int, ...]
) -> dict[tuple[str, int], str]:
    """Each planner minus MCTS on the same trials, as text."""
    from uamcts.experiments.paired import paired_difference, paired_successes

    base = planners[0]
    out = {}
    for size in sizes:
        for p in planners[1:]:
            a, b = paired_successes(records, p, base, size)
            out[(p, size)] = _minus(paired_difference(a, b).text())
    return out


def _label(name: str) -> str:
    from uamcts.engine.registry import get_planner_spec

    return get_planner_spec(name).label


def table(rows: list[dict[str, Any]], vs: dict[str, dict[tuple[str, int], str]]) -> str:
    head = (
        "| planner | GP | grid | continuous | continuous − grid [95 %] (McNemar p) "
        "| actions grid / cont. | final error grid / cont. (% level) "
        "| − MCTS, grid | − MCTS, continuous |\n"
        "|---|---:|---:|---:|---|---:|---:|---|---|"
    )
    lines = [head]
    for r in rows:
        key = (r["planner"], r["size"])
        lines.append(
            f"| {_label(r['planner'])} | {r['size']} | {100 * r['grid']:.0f} % "
            f"| {100 * r['continuous']:.0f} % | {r['difference_text']} "
            f"| {r['actions_grid']:.2f} / {r['actions_continuous']:.2f} "
            f"| {r['error_grid']:.2f} / {r['error_continuous']:.2f} "
            f"| {vs['grid'].get(key, '—')} | {vs['continuous'].get(key, '—')} |"
        )
    return "\n".join(lines)


def sensitivity_figure(
    sens: dict[tuple[float, float], list[dict[str, Any]]],
    grid: list[dict[str, Any]],
    planners: tuple[str, ...],
    path: Path,
) -> list[dict[str, Any]]:
    """Success against k for each alpha, one panel per planner, the grid's success as a
    dashed line; returns the plotted numbers."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    from uamcts.experiments.stats import wilson_interval

    points = []
    fig, axes = plt.subplots(1, len(planners), figsize=(3.2 * len(planners), 3.2), sharey=True)
    for ax, p in zip(np.atleast_1d(axes), planners, strict=True):
        for j, alpha in enumerate(SENS_ALPHA):
            ys, lo, hi = [], [], []
            for k in SENS_K:
                recs = list(_by(sens[(k, alpha)], p, SENS_SIZE).values())
                wins = sum(bool(r["success"]) for r in recs)
                a, b = wilson_interval(wins, len(recs))
                rate = wins / len(recs)
                ys.append(rate)
                lo.append(rate - a)
                hi.append(b - rate)
                points.append({"planner": p, "k": k, "alpha": alpha, "success": rate,
                               "trials": len(recs), "ci95": [a, b]})  # fmt: skip
            x = np.asarray(SENS_K) * (1.0 + 0.06 * (j - 1))  # side by side
            ax.errorbar(x, ys, yerr=[lo, hi], marker="o", capsize=2, label=f"α = {alpha:g}")
        g = list(_by(grid, p, SENS_SIZE).values())
        ax.axhline(np.mean([bool(r["success"]) for r in g]), ls="--", color="grey", label="grid")
        ax.set_xscale("log")
        ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())
        ax.set_xticks(SENS_K, [f"{k:g}" for k in SENS_K])
        ax.set_title(_label(p))
        ax.set_xlabel("k_action")
        ax.set_ylim(0.0, 1.0)
    np.atleast_1d(axes)[0].set_ylabel(f"success ({SENS_SIZE}-point GP, {TRIALS} trials)")
    np.atleast_1d(axes)[-1].legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return points


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="runs/continuous", help="folder of the runs")
    ap.add_argument("--jobs", type=int, default=2, help="workers of the iteration-budget runs")
    ap.add_argument("--figure", default="docs/continuous-sensitivity.png", help="figure file")
    ap.add_argument("--no-time", action="store_true", help="skip the equal-time runs")
    args = ap.parse_args(argv)
    logging.getLogger("uamcts").setLevel(logging.ERROR)

    from uamcts.engine.registry import planner_names
    from uamcts.experiments.reproduce import ReproduceSettings
    from uamcts.pouring.paper import DATASET_SIZES

    planners = planner_names(paper=True)
    sizes = tuple(DATASET_SIZES)
    out = Path(args.out)
    walls: dict[str, float] = {}
    it = dict(trials=TRIALS, iterations=ITERATIONS, seconds=None)
    runs = {}
    for actions in ("grid", "continuous"):
        s = ReproduceSettings(actions=actions, **it)
        runs[f"{actions}-it{ITERATIONS}"], walls[f"{actions}-it{ITERATIONS}"] = _run(
            s, out / f"{actions}-it{ITERATIONS}", args.jobs
        )
    if not args.no_time:
        for actions in ("grid", "continuous"):
            s = ReproduceSettings(trials=TRIALS, seconds=SECONDS, actions=actions)
            name = f"{actions}-{SECONDS:g}s"
            runs[name], walls[name] = _run(s, out / name, 1)
    sens = {}
    for k in SENS_K:
        for alpha in SENS_ALPHA:
            s = ReproduceSettings(
                actions="continuous", sizes=(SENS_SIZE,), k_action=k, alpha_action=alpha, **it
            )
            name = f"sens-k{k:g}-a{alpha:g}"
            sens[(k, alpha)], walls[name] = _run(s, out / name, args.jobs)

    budgets = [f"it{ITERATIONS}"] + ([] if args.no_time else [f"{SECONDS:g}s"])
    doc: dict[str, Any] = {"walls_s": walls}
    for b in budgets:
        grid, cont = runs[f"grid-{b}"], runs[f"continuous-{b}"]
        rows = compare(grid, cont, planners, sizes)
        vs = {
            "grid": versus_mcts(grid, planners, sizes),
            "continuous": versus_mcts(cont, planners, sizes),
        }
        doc[b] = rows
        print(f"\n### {b}\n\n{table(rows, vs)}\n\n{pooled(grid, cont, planners)}")
        print("\nmean MDE of the executed actions, grid / continuous\n")
        print(executed_mde(grid, cont, planners, sizes))
    doc["sensitivity"] = sensitivity_figure(sens, runs[f"grid-it{ITERATIONS}"], planners,
                                            Path(args.figure))  # fmt: skip
    print("\n### sensitivity (success, %)\n")
    cols = [f"k {k:g}, α {a:g}" for k in SENS_K for a in SENS_ALPHA]
    print("| planner | " + " | ".join(cols) + " |")
    print("|---|" + "---:|" * (len(SENS_K) * len(SENS_ALPHA)))
    for p in planners:
        cells = [
            f"{100 * x['success']:.0f}"
            for k in SENS_K
            for a in SENS_ALPHA
            for x in doc["sensitivity"]
            if x["planner"] == p and x["k"] == k and x["alpha"] == a
        ]
        print(f"| {_label(p)} | " + " | ".join(cells) + " |")
    (out / "summary.json").write_text(json.dumps(doc, indent=1, default=str) + "\n")
    print(f"\nwall times (s): {json.dumps({k: round(v) for k, v in walls.items()})}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
