"""The four planners on the mixing task (docs/results.md, "Two dimensions: the mixing
task"): every number of that section.

    .venv/bin/python scripts/mixing_experiment.py [--out runs/mixing] [--jobs 2]

The design was fixed before any outcome was looked at:

- main: ``uamcts reproduce --task mixing`` with the four planners and the four mixing GPs
  (40/20/10/5 pours), 200 paired trials, 1000 iterations per decision (the budget of the
  quick reproduction and of the MDE-quality study), the default MDE rule
  (``normalized-variance``), the default goal box (2.5 % level, 0.25 g/l: 2.5 % of each
  scale), the default plant ``table1``, and MCTS-inflated pushing the level up and
  leaving the concentration alone (``--inflation-signs 1 0``: the paper's choice for the
  level, no choice for a component that has no safe side);
- MCTS-inflated's other signs: ``(1, 1)``, ``(1, -1)``, ``(-1, 0)`` and ``(0, 0)`` (no
  inflation at all: MCTS with MCTS-inflated's random stream, the control that shows how
  much two equal planners differ by chance), each on the same 200 trials, compared with
  MCTS of the main run trial by trial (the seeds of an episode depend only on the seed,
  the trial, the size and the planner);
- the other MDE rule (``exceed-tolerance``) for the three planners that read the MDE, on
  the same trials, compared with the main run;
- the main design on the plant without pour-to-pour variability (``table1-steady``),
  where the pouring study saw UA-MCTS-1 gain with few data points.

Added after the main run had been seen (so it is a second experiment, not part of the
first design): with ``w = 2`` and the normalised MDE (tens to hundreds at the executed pours)
MCTS-inflated inflates the level by hundreds of percent and succeeded in 1 % of the
episodes, which says more about the MDE's scale than about its dimension. So ``w`` is
chosen per sign on other trials, then tested on the main trials:

- tuning: seed 1, 50 trials, the four model sizes, MCTS-inflated only, ``w`` in
  :data:`W_GRID`; the ``w`` with the most successes over all sizes wins (ties: the
  smaller ``w``);
- held out: that ``w`` on the main run's 200 trials (seed 0), compared with MCTS of the
  main run trial by trial.

A third part, added after the first two had been seen: in the main run every planner
failed in at least 90 % of the episodes, mostly on the concentration, so the comparison
sat on the floor. The goal box's concentration half width (0.25 g/l) is 2.6 times
narrower, in units of the 40-point model's test error, than the level's (the level's 2.5
% is 0.7 of that model's RMSE, the concentration's 0.25 g/l 0.27 of its RMSE). The
third part gives both dimensions the same difficulty by that rule, fixed before it ran:
``tolerance_y = tolerance * RMSE_concentration / RMSE_level`` of the main run's 40-point
model (Table I, data seed 0), rounded to 0.05 g/l; then the main design, the other MDE
rule and the tuned ``w`` per sign, as above.

A fourth part, added last: the ceiling, MCTS planning on the noise-free plant
(``--model mixing-oracle``) on the same 200 trials, at both goal widths; the model's
size plays no part there, so it runs once (as the 40-point column).

Every run is a resumable reproduction folder under ``--out``; a second call reuses what
is there. It prints the markdown tables of the section.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

TRIALS = 200
ITERATIONS = 1000
MAIN_SIGNS = (1, 0)
OTHER_SIGNS = ((1, 1), (1, -1), (-1, 0), (0, 0))
OTHER_MDE = "exceed-tolerance"
STEADY = "table1-steady"
W_GRID = (0.01, 0.03, 0.1, 0.3, 1.0)
TUNE_SEED, TUNE_TRIALS = 1, 50


def _run(settings: Any, out: Path, jobs: int) -> list[dict[str, Any]]:
    from uamcts.experiments.reproduce import run_reproduction

    t0 = time.perf_counter()
    outcome = run_reproduction(settings, out, jobs=jobs, progress=False, report=True)
    wall = time.perf_counter() - t0
    print(f"{out.name}: {outcome.ran} episodes run, {outcome.skipped} resumed, {wall:.0f} s",
          file=sys.stderr)  # fmt: skip
    return list(outcome.records)


def _minus(text: str) -> str:
    return text.replace("-", "−")


def _label(name: str) -> str:
    from uamcts.engine.registry import get_planner_spec

    return get_planner_spec(name).label


def _success(records: list[dict[str, Any]], planner: str) -> dict[tuple[int, int], bool]:
    return {
        (int(r["dataset_size"]), int(r["trial"])): bool(r["success"])
        for r in records
        if r["planner"] == planner
    }


def _pair(a: dict[tuple[int, int], bool], b: dict[tuple[int, int], bool], size: int | None) -> Any:
    """``a`` minus ``b`` on their common trials of ``size`` (all sizes: ``None``)."""
    from uamcts.experiments.paired import paired_difference

    keys = sorted(k for k in set(a) & set(b) if size is None or k[0] == size)
    return paired_difference([a[k] for k in keys], [b[k] for k in keys])


def main_table(
    records: list[dict[str, Any]], planners: tuple[str, ...], sizes: tuple[int, ...]
) -> str:
    """Success per planner and model size, and each planner minus MCTS (paired)."""
    base = _success(records, planners[0])
    lines = [
        "| planner | " + " | ".join(f"{s} pours" for s in sizes) + " | all sizes |",
        "|---|" + "---|" * (len(sizes) + 1),
    ]
    for p in planners:
        mine = _success(records, p)
        cells = []
        for size in (*sizes, None):
            d = _pair(mine, base, size)
            cell = f"{100 * d.rate_a:.0f} %"
            if p != planners[0]:
                cell += f", {_minus(d.text())}"
            cells.append(cell)
        lines.append(f"| {_label(p)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def variant_table(
    rows: list[tuple[str, dict[tuple[int, int], bool], dict[tuple[int, int], bool]]],
    sizes: tuple[int, ...],
    against: str,
) -> str:
    """One row per variant: its success and its paired difference with ``against``."""
    lines = [
        "| variant | " + " | ".join(f"{s} pours" for s in sizes) + f" | all sizes (− {against}) |",
        "|---|" + "---|" * (len(sizes) + 1),
    ]
    for name, mine, base in rows:
        cells = []
        for size in (*sizes, None):
            d = _pair(mine, base, size)
            cells.append(f"{100 * d.rate_a:.0f} %, {_minus(d.text())}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def failures(records: list[dict[str, Any]], planners: tuple[str, ...]) -> str:
    """Why episodes fail, over every size: the level outside its goal only, the
    concentration only, both, a bottle the plant found empty or none left; and the mean
    number of pours and MDE of the executed pours."""
    lines = [
        "| planner | episodes | success | level only | concentration only | both | "
        "empty bottle / none left | pours | mean MDE of the pours |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for p in planners:
        mine = [r for r in records if r["planner"] == p]
        lv = [abs(r["final_true_level"] - r["x_ref"]) > r["tolerance"] for r in mine]
        cv = [abs(r["final_true_concentration"] - r["y_ref"]) > r["tolerance_y"] for r in mine]
        stuck = sum(bool(r["empty_bottle"]) or bool(r["no_legal_action"]) for r in mine)
        mde = [s["mde"] for r in mine for s in r["steps"]]
        n = len(mine)
        lines.append(
            f"| {_label(p)} | {n} | {100 * np.mean([r['success'] for r in mine]):.0f} % "
            f"| {sum(a and not b for a, b in zip(lv, cv, strict=True))} "
            f"| {sum(b and not a for a, b in zip(lv, cv, strict=True))} "
            f"| {sum(a and b for a, b in zip(lv, cv, strict=True))} | {stuck} "
            f"| {np.mean([r['n_actions'] for r in mine]):.2f} | {np.mean(mde):.2f} |"
        )
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("runs/mixing"))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--trials", type=int, default=TRIALS, help="fewer for a trial run only")
    args = ap.parse_args()
    logging.getLogger("uamcts").setLevel(logging.ERROR)
    from uamcts.engine.registry import planner_names
    from uamcts.experiments.reproduce import ReproduceSettings

    base = ReproduceSettings(
        task="mixing",
        trials=args.trials,
        iterations=ITERATIONS,
        seconds=None,
        inflation_signs=MAIN_SIGNS,
    )
    planners, sizes = base.planners, base.sizes
    mcts, inflated = planner_names(paper=True)[0], "mcts-inflated"
    readers = tuple(p for p in planners if p != mcts)
    main_records = _run(base, args.out / "main", args.jobs)
    signs = {
        s: _run(
            replace(base, **{"planners": (inflated,), "inflation_signs": s}),
            args.out / f"signs_{s[0]}_{s[1]}",
            args.jobs,
        )
        for s in OTHER_SIGNS
    }
    other_mde = _run(
        replace(base, **{"planners": readers, "mde": OTHER_MDE}),
        args.out / "exceed_tolerance",
        args.jobs,
    )
    steady = _run(replace(base, **{"plant": STEADY}), args.out / "steady", args.jobs)

    base_mcts = _success(main_records, mcts)
    print(f"## Main: {args.trials} paired trials, {ITERATIONS} iterations, plant table1\n")
    print(main_table(main_records, planners, sizes))
    print("\n## Why episodes fail (main, all sizes)\n")
    print(failures(main_records, planners))
    rows = [(f"signs {MAIN_SIGNS} (main)", _success(main_records, inflated), base_mcts)]
    rows += [(f"signs {s}", _success(rec, inflated), base_mcts) for s, rec in signs.items()]
    print("\n## MCTS-inflated's signs, each minus MCTS on the same trials\n")
    print(variant_table(rows, sizes, "MCTS"))
    rows = [
        (f"{_label(p)}, {OTHER_MDE}", _success(other_mde, p), _success(main_records, p))
        for p in readers
    ]
    print(f"\n## MDE rule {OTHER_MDE} minus normalized-variance, per planner\n")
    print(variant_table(rows, sizes, "normalized-variance"))
    print("\n## MCTS-inflated with w chosen per sign on other trials (added after the main run)\n")
    print(tuned_inflated(base, args.out, args.jobs, sizes, base_mcts))
    print(f"\n## Main design on {STEADY}\n")
    print(main_table(steady, planners, sizes))
    print(f"\n## Why episodes fail ({STEADY}, all sizes)\n")
    print(failures(steady, planners))

    tol_y = matched_tolerance_y(args.out / "main", base.tolerance)
    wide = replace(base, tolerance_y=tol_y)
    wide_out = args.out / f"matched_{tol_y:g}"
    wide_records = _run(wide, wide_out / "main", args.jobs)
    wide_mde = _run(
        replace(wide, planners=readers, mde=OTHER_MDE), wide_out / "exceed_tolerance", args.jobs
    )
    wide_mcts = _success(wide_records, mcts)
    print(f"\n## Matched difficulty: tolerance_y = {tol_y:g} g/l (added after the main run)\n")
    print(main_table(wide_records, planners, sizes))
    print(f"\n## Why episodes fail (tolerance_y {tol_y:g}, all sizes)\n")
    print(failures(wide_records, planners))
    rows = [
        (f"{_label(p)}, {OTHER_MDE}", _success(wide_mde, p), _success(wide_records, p))
        for p in readers
    ]
    print(f"\n## MDE rule {OTHER_MDE} minus normalized-variance (tolerance_y {tol_y:g})\n")
    print(variant_table(rows, sizes, "normalized-variance"))
    print(f"\n## Tuned w per sign (tolerance_y {tol_y:g})\n")
    print(tuned_inflated(wide, wide_out, args.jobs, sizes, wide_mcts))
    print("\n## The ceiling: MCTS on the noise-free plant (added last)\n")
    print("| goal | MCTS, mixing-oracle | MCTS, 40-point GP | difference (paired) |")
    print("|---|---:|---:|---|")
    for label, settings, records, folder in (
        (f"c_y {base.tolerance_y:g} g/l", base, main_records, args.out / "oracle"),
        (f"c_y {tol_y:g} g/l", wide, wide_records, wide_out / "oracle"),
    ):
        oracle = _run(
            replace(settings, planners=(mcts,), model="mixing-oracle", sizes=(40,)),
            folder,
            args.jobs,
        )
        d = _pair(_success(oracle, mcts), _success(records, mcts), 40)
        print(f"| {label} | {100 * d.rate_a:.0f} % | {100 * d.rate_b:.0f} % | {_minus(d.text())} |")
    return 0


def matched_tolerance_y(main: Path, tolerance: float) -> float:
    """``tolerance * RMSE_concentration / RMSE_level`` of the 40-point model of the run in
    ``main`` (its ``summary.json``), rounded to 0.05 g/l."""
    import json

    rows = {r["dataset_size"]: r for r in json.loads((main / "summary.json").read_text())["table1"]}
    ratio = (rows[40]["mse_concentration"] / rows[40]["mse_level"]) ** 0.5
    return round(round(tolerance * ratio / 0.05) * 0.05, 2)


def tuned_inflated(
    base: Any, out: Path, jobs: int, sizes: tuple[int, ...], base_mcts: dict[tuple[int, int], bool]
) -> str:
    """MCTS-inflated with ``w`` chosen per sign on the tuning trials, tested on the base
    run's trials against its MCTS (see the module docstring)."""
    inflated = "mcts-inflated"
    tuned = {}
    for s in (MAIN_SIGNS, *OTHER_SIGNS[:-1]):
        wins = {}
        for w in W_GRID:
            rec = _run(
                replace(
                    base,
                    planners=(inflated,),
                    inflation_signs=s,
                    w=w,
                    seed=TUNE_SEED,
                    trials=min(TUNE_TRIALS, base.trials),
                ),
                out / f"tune_signs_{s[0]}_{s[1]}_w{w:g}",
                jobs,
            )
            wins[w] = sum(bool(r["success"]) for r in rec)
        best = max(W_GRID, key=lambda w: (wins[w], -w))
        held = _run(
            replace(base, planners=(inflated,), inflation_signs=s, w=best),
            out / f"held_signs_{s[0]}_{s[1]}_w{best:g}",
            jobs,
        )
        tuned[s] = (best, wins, _success(held, inflated))
    lines = [
        "| signs | successes on the tuning trials by w ("
        + ", ".join(f"{w:g}" for w in W_GRID)
        + ") | chosen w |",
        "|---|---|---:|",
    ]
    for s, (best, wins, _) in tuned.items():
        lines.append(f"| {s} | " + ", ".join(str(wins[w]) for w in W_GRID) + f" | {best:g} |")
    rows = [(f"signs {s}, w {best:g}", held, base_mcts) for s, (best, _, held) in tuned.items()]
    return "\n".join(lines) + "\n\n" + variant_table(rows, sizes, "MCTS")


if __name__ == "__main__":
    raise SystemExit(main())
