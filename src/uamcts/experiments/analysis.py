"""Diagnostics of a reproduction: why planners succeed or fail.

For each (planner, dataset size) of a ``results.jsonl``: the success rate, the episodes
that hit the action limit and the task's own diagnostics (its study's ``diagnose``;
the pouring and mixing tasks': :mod:`uamcts.pouring.diagnosis`: how episodes fail, the
search effort per decision, how well the model's uncertainty predicted its error).
It reads the folders and writes nothing. What the diagnostics showed:
``docs/results.md``.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uamcts.engine.registry import planner_names
from uamcts.experiments.folders import folder_kind
from uamcts.experiments.settings import ReproduceSettings
from uamcts.experiments.stats import counted_episodes, group_episodes, summarize, unique_episodes
from uamcts.experiments.store import RESULTS, SETTINGS, load_results
from uamcts.study.migrate import migrate
from uamcts.study.tasks import DEFAULT_TASK, get_task

__all__ = [
    "Run",
    "compare_runs",
    "diagnose",
    "format_diagnosis",
    "format_paired",
    "load_run",
    "read_run",
    "settings_differences",
]


def read_run(folder: str | Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """Settings and the counted episode records of a reproduction folder: those of the
    trials its settings hold (:func:`~uamcts.experiments.stats.counted_episodes`, the
    rule of the report). A path that is not such a folder raises :class:`ValueError`
    saying what it is instead; so does a record that is not what the writer writes."""
    run = load_run(folder)
    return run.settings, run.records


@dataclass(frozen=True)
class Run:
    """A reproduction folder as its summaries count it: ``settings`` (its
    ``settings.json``), ``records`` (those of its trials, each episode once) and
    ``beyond`` (recorded episodes of later trials, not counted)."""

    settings: dict[str, Any]
    records: list[dict[str, Any]]
    beyond: int


def load_run(folder: str | Path) -> Run:
    """The :class:`Run` of a reproduction folder (see :func:`read_run`). Reads only."""
    folder = Path(folder)
    if not folder.exists():
        raise ValueError(f"{folder} does not exist")
    if not folder.is_dir():
        raise ValueError(f"{folder} is a file, not a reproduction folder")
    kind = folder_kind(folder)
    if not (folder / SETTINGS).is_file():
        subs = sorted(p.name for p in folder.iterdir() if (p / SETTINGS).is_file())
        what = f"a {kind} folder" if kind else "a folder of reproduction folders"
        if subs:
            raise ValueError(
                f"{folder} holds reproduction folders, not one ({what}): "
                f"analyze {', '.join(str(folder / s) for s in subs[:3])}"
                + (" ..." if len(subs) > 3 else "")
            )
        if kind:
            raise ValueError(f"{folder} is a {kind} folder, not a reproduction folder")
        raise ValueError(f"{folder} is not a reproduction folder: it has no {SETTINGS}")
    try:
        settings = json.loads((folder / SETTINGS).read_text())
    except ValueError as exc:
        raise ValueError(f"{folder / SETTINGS} is not valid JSON ({exc})") from exc
    if not isinstance(settings, dict):
        raise ValueError(
            f"{folder / SETTINGS} must hold a JSON object, not {type(settings).__name__}"
        )
    if kind != "reproduction":
        raise ValueError(f"{folder} is a {kind} folder, not a reproduction folder")
    settings = migrate(settings, "reproduce")
    task = settings.get("task", DEFAULT_TASK)
    records = load_results(folder / RESULTS, _settings_id(settings), task)
    trials = settings.get("trials")
    counted, beyond = counted_episodes(records, trials if isinstance(trials, int) else None)
    return Run(settings, counted, beyond)


def _settings_id(settings: dict[str, Any]) -> str | None:
    """The ``settings_id`` of a folder's settings, which its records must carry; ``None``
    when this process cannot read them as settings (a planner of a plugin not loaded):
    the records' fields are checked, not their id."""
    try:
        return ReproduceSettings.from_dict(settings).identity_hash()
    except (ValueError, TypeError):
        return None


def _planner_rank(name: str) -> tuple[int, str]:
    """Registration order, then planners this process does not know, by name."""
    names = planner_names()
    return (names.index(name) if name in names else len(names), name)


def diagnose(records: Iterable[dict[str, Any]], task: str = DEFAULT_TASK) -> list[dict[str, Any]]:
    """One row of diagnostics per (planner, dataset size), each episode once: the success
    rate, the episodes that hit the action limit and, of a task whose study has a
    ``diagnose`` (``StudyTask``), its own columns of the group's records."""
    own = getattr(get_task(task).study(), "diagnose", None)
    groups = group_episodes(records)
    rows = []
    for (planner, size), recs in sorted(
        groups.items(), key=lambda kv: (-kv[0][1], _planner_rank(kv[0][0]))
    ):
        rows.append(
            {
                "planner": planner,
                "dataset_size": size,
                "episodes": len(recs),
                "success_rate": float(np.mean([r["success"] for r in recs])),
                "action_limit": sum(bool(r["hit_action_limit"]) for r in recs),
                **(own(recs) if own is not None else {}),
            }
        )
    return rows


def format_diagnosis(
    rows: Sequence[dict[str, Any]], mde_name: str = "variance", task: str = DEFAULT_TASK
) -> str:
    """Plain-text table of :func:`diagnose` rows: the task study's ``format_diagnosis``
    if it has one, else the success rate and the action limit."""
    own = getattr(get_task(task).study(), "format_diagnosis", None)
    if own is not None:
        return str(own(rows, mde_name))
    head = f"{'size':>4} {'planner':<14} {'success':>7} {'limit':>5}"
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(
            f"{r['dataset_size']:>4} {r['planner']:<14} {100 * r['success_rate']:>6.0f}% "
            f"{r['action_limit']:>5}"
        )
    lines.append("limit: episodes that used all max_actions actions without ending")
    return "\n".join(lines)


def format_paired(records: Iterable[dict[str, Any]], baseline: str = "mcts") -> str:
    """Every planner minus ``baseline`` per dataset size on the trials both ran: the
    difference of success rates in points with its 95 % paired bootstrap interval, the
    discordant trials and the exact McNemar p (:mod:`uamcts.experiments.paired`). Empty
    if the baseline did not run."""
    from uamcts.experiments.paired import paired_difference, paired_successes

    recs = unique_episodes(records)
    planners = sorted({r["planner"] for r in recs}, key=_planner_rank)
    if baseline not in planners:
        return ""
    sizes = sorted({int(r["dataset_size"]) for r in recs}, reverse=True)
    diff = f"minus {baseline} [95% CI] (McNemar p)"
    head = f"{'size':>4} {'planner':<14} {'n':>4}  {diff:<36}{'only it':>8}{'only ' + baseline:>11}"
    lines = [f"paired against {baseline} (same targets and plant noise per trial):", head]
    lines.append("-" * len(head))
    for size in sizes:
        for p in planners:
            if p == baseline:
                continue
            a, b = paired_successes(recs, p, baseline, size)
            if not a:
                continue
            d = paired_difference(a, b)
            lines.append(f"{size:>4} {p:<14} {d.n:>4}  {d.text():<36}{d.only_a:>8}{d.only_b:>11}")
    return "\n".join(lines)


def settings_differences(settings: Sequence[Mapping[str, Any]]) -> dict[str, list[Any]]:
    """The settings that differ between runs, each with its value per run (a field a
    folder predates at the value it had then, so an old folder differs from a new one
    only in what it ran)."""
    full = [migrate(s, "reproduce") for s in settings]
    keys = sorted({k for s in full for k in s}, key=lambda k: (k != "task", k))
    return {
        k: [s.get(k) for s in full]
        for k in keys
        if any(s.get(k) != full[0].get(k) for s in full[1:])
    }


def _differences_line(settings: Sequence[Mapping[str, Any]]) -> str:
    diffs = settings_differences(settings)
    if not diffs:
        return "these runs have the same settings"

    def show(v: Any) -> str:
        text = " ".join(map(str, v)) if isinstance(v, list) else str(v)
        return text if len(text) <= 24 else text[:21] + "..."

    return "these runs differ in: " + "; ".join(
        f"{k} ({', '.join(show(v) for v in values)})" for k, values in diffs.items()
    )


def compare_runs(folders: Sequence[str | Path]) -> str:
    """Success rate (and mean actions) per planner and size, one column per run folder,
    after a line naming the settings in which the runs differ."""
    cols = []
    keys: list[tuple[int, str]] = []
    settings = []
    for f in folders:
        s, records = read_run(f)
        settings.append(s)
        planners = sorted({r["planner"] for r in records}, key=_planner_rank)
        sizes = sorted({int(r["dataset_size"]) for r in records}, reverse=True)
        rows = summarize(records, planners, sizes)
        cols.append({(r["dataset_size"], r["planner"]): r for r in rows})
        for r in rows:
            k = (r["dataset_size"], r["planner"])
            if k not in keys:
                keys.append(k)
    keys.sort(key=lambda k: (-k[0], _planner_rank(k[1])))
    names = [Path(f).name for f in folders]
    width = max(18, *(len(n) + 2 for n in names))
    head = f"{'size':>4} {'planner':<14}" + "".join(f"{n:>{width}}" for n in names)
    lines = [_differences_line(settings), head, "-" * len(head)]
    for k in keys:
        cells = []
        for c in cols:
            cell = c.get(k)
            if cell is None or not cell["trials"]:
                cells.append(f"{'-':>{width}}")
            else:
                cells.append(
                    f"{100 * cell['success_rate']:.0f}% ({cell['actions_mean']:.2f})".rjust(width)
                )
        lines.append(f"{k[0]:>4} {k[1]:<14}" + "".join(cells))
    lines.append("cells: success rate (mean number of actions)")
    return "\n".join(lines)
