"""Many data draws as the unit of evidence: one reproduction per data seed, pooled.

A user collects their own training pours, so a planner's gain over MCTS on one draw of
the data (one ``--data-seed``) says little about the gain a user can expect. This study
runs the same reproduction once per data seed, each with its own data sets, fitted
models and paired trials, in ``OUT/data-seed-S/`` (an ordinary reproduction folder: it
resumes, and the Ray backend runs it, as any other), and pools every planner's
difference to MCTS over the data seeds (:func:`~uamcts.experiments.paired.pooled_difference`:
two-stage paired bootstrap, McNemar over all discordant pairs, the spread over data
seeds) into ``OUT/pooled.json`` and ``OUT/pooled.md``.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from uamcts.experiments.backend import Backend
from uamcts.experiments.folders import claim_folder, make_folder
from uamcts.experiments.paired import paired_successes, pooled_difference
from uamcts.experiments.reproduce import ReproduceSettings
from uamcts.experiments.stats import counted_episodes
from uamcts.experiments.store import RESULTS, check_study_folder, folder_lock, load_results
from uamcts.studies.cells import run_cells

__all__ = [
    "BASELINE",
    "POOLED",
    "REPORT",
    "data_seed_list",
    "pooled_summary",
    "read_pooled",
    "run_data_seeds",
    "seed_folder",
]

BASELINE = "mcts"
SETTINGS = "settings.json"
POOLED = "pooled.json"
REPORT = "pooled.md"
#: The most data seeds one study runs (each a whole reproduction).
MAX_DATA_SEEDS = 1000


def data_seed_list(values: Sequence[int], first: int = 0) -> list[int]:
    """``--data-seeds``: one value ``N`` is a count, the data seeds ``first .. first + N -
    1``; several values are the data seeds themselves (distinct, each ``>= 0``)."""
    vals = [int(v) for v in values]
    if not vals:
        raise ValueError("--data-seeds needs a count or a list of data seeds")
    if len(vals) == 1:
        n = vals[0]
        if not 1 <= n <= MAX_DATA_SEEDS:
            raise ValueError(
                f"--data-seeds N is a count, from 1 to {MAX_DATA_SEEDS}; got {n} (several "
                "values are a list of data seeds)"
            )
        return list(range(first, first + n))
    if min(vals) < 0 or len(set(vals)) != len(vals) or len(vals) > MAX_DATA_SEEDS:
        raise ValueError(
            f"--data-seeds S1 S2 ... must be distinct data seeds >= 0, at most "
            f"{MAX_DATA_SEEDS}; got {' '.join(map(str, vals))}"
        )
    return vals


def seed_folder(out: str | Path, data_seed: int) -> Path:
    """The reproduction folder of one data seed."""
    return Path(out) / f"data-seed-{data_seed}"


def _document(settings: ReproduceSettings, seeds: Sequence[int]) -> dict[str, Any]:
    doc = settings.to_dict()
    doc.pop("data_seed", None)
    return {**doc, "data_seeds": list(seeds)}


def run_data_seeds(
    settings: ReproduceSettings,
    seeds: Sequence[int],
    out: str | Path,
    *,
    jobs: int = 1,
    backend: Backend | None = None,
    plugins: Sequence[str] = (),
    progress: bool = True,
    say: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run (or resume) the reproduction of ``settings`` once per data seed of ``seeds``
    into ``out``; return :func:`pooled_summary`'s result (also written to
    ``out/pooled.json`` and ``out/pooled.md``). An interruption raises
    :class:`KeyboardInterrupt` after the data seed that was running has kept what it
    finished."""
    tell = say or (lambda m: print(m, file=sys.stderr))
    out = Path(out)
    claim_folder(out, "data-seeds")
    check_study_folder(out, SETTINGS, _document(settings, seeds), ignore=("trials",))
    make_folder(out, "data-seeds")
    with folder_lock(out):
        (out / SETTINGS).write_text(json.dumps(_document(settings, seeds), indent=2) + "\n")
        cells = [
            (f"data seed {s}", settings.replace(data_seed=s), seed_folder(out, s)) for s in seeds
        ]
        run_cells(cells, say=tell, jobs=jobs, backend=backend, plugins=plugins, progress=progress)
        summary = pooled_summary(settings, seeds, out)
        (out / POOLED).write_text(json.dumps(summary, indent=2) + "\n")
        (out / REPORT).write_text(format_pooled(summary) + "\n")
    return summary


def pooled_summary(
    settings: ReproduceSettings, seeds: Sequence[int], out: str | Path
) -> dict[str, Any]:
    """Per size and planner: its success on each data seed, the mean over data seeds, and
    (but for MCTS) its pooled paired difference to MCTS. Reads only."""
    records = {}
    for s in seeds:
        one = settings.replace(data_seed=s)
        recs = load_results(seed_folder(out, s) / RESULTS, one.identity_hash(), one.task)
        records[s] = counted_episodes(recs, settings.trials)[0]
    rows = []
    for size in settings.sizes:
        for planner in settings.planners:
            rates = {}
            for s, recs in records.items():
                mine = [
                    bool(r["success"])
                    for r in recs
                    if r["planner"] == planner and int(r["dataset_size"]) == size
                ]
                if mine:
                    rates[s] = float(np.mean(mine))
            row: dict[str, Any] = {
                "dataset_size": size,
                "planner": planner,
                "success_per_seed": {str(s): v for s, v in rates.items()},
                "success": float(np.mean(list(rates.values()))) if rates else None,
            }
            if planner != BASELINE and BASELINE in settings.planners:
                pairs = {
                    s: paired_successes(recs, planner, BASELINE, size)
                    for s, recs in records.items()
                }
                pairs = {s: p for s, p in pairs.items() if p[0]}
                row["vs_mcts"] = pooled_difference(pairs).to_dict() if pairs else None
            rows.append(row)
    return {
        "data_seeds": list(seeds),
        "trials": settings.trials,
        "iterations": settings.iterations,
        "seconds": settings.seconds,
        "task": settings.task,
        "model": settings.model,
        "rows": rows,
    }


def read_pooled(out: str | Path) -> str:
    """The pooled table of a finished or unfinished study folder, recomputed from its
    records (``uamcts analyze``). Reads only."""
    doc = json.loads((Path(out) / SETTINGS).read_text())
    seeds = [int(s) for s in doc.pop("data_seeds")]
    settings = ReproduceSettings.from_dict(doc)
    done = [s for s in seeds if (seed_folder(out, s) / RESULTS).exists()]
    if not done:
        return f"{out}: no data seed has results yet"
    return format_pooled(pooled_summary(settings, done, out))


def format_pooled(summary: dict[str, Any]) -> str:
    """The pooled table in Markdown: success per planner and size (mean over data seeds,
    with the range over them), and the pooled difference to MCTS."""
    seeds = summary["data_seeds"]
    lines = [
        f"# Pooled over {len(seeds)} data seeds ({', '.join(map(str, seeds))})",
        "",
        f"{summary['trials']} paired trials per data seed, planner and size; model "
        f"{summary['model']}. Success: the mean over data seeds [lowest, highest]. Minus "
        "MCTS: points, 95 % two-stage paired bootstrap interval (data seeds, then trials), "
        "exact McNemar p over every discordant pair, and on how many data seeds the "
        "planner fell below MCTS.",
        "",
        "| size | planner | success | minus MCTS |",
        "|---|---|---|---|",
    ]
    for r in summary["rows"]:
        per = list(r["success_per_seed"].values())
        ok = (
            f"{100 * r['success']:.0f} % [{100 * min(per):.0f}, {100 * max(per):.0f}]"
            if per
            else "-"
        )
        vs = r.get("vs_mcts")
        diff = "-" if not vs else _diff_text(vs)
        lines.append(f"| {r['dataset_size']} | {r['planner']} | {ok} | {diff} |")
    return "\n".join(lines)


def _diff_text(vs: dict[str, Any]) -> str:
    lo, hi = vs["ci95"]
    below = round(vs["below_zero"] * vs["seeds"])
    return (
        f"{100 * vs['difference']:+.0f} [{100 * lo:+.0f}, {100 * hi:+.0f}] "
        f"(p {vs['mcnemar_p']:.2g}; below on {below}/{vs['seeds']})"
    )
