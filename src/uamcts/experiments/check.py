"""``uamcts check FOLDER``: verify an output folder without writing anything.

:func:`check_folder_tree` finds the folder's kind (:mod:`uamcts.experiments.folders`)
and checks what that kind holds: a reproduction folder's ``settings.json`` (settings
this version can run), every record of ``results.jsonl`` (fields and types, the
settings' id, no episode twice: :mod:`uamcts.experiments.store`), its model files
(their checksums and contents) and data sets; a sweep, tune or knob folder's own
settings and every reproduction folder inside it; a ``table1 --out`` folder's data sets
and models. It returns one line per problem and notes on what is merely incomplete (an
interrupted run). ``docs/folders.md``.
"""

from __future__ import annotations

import importlib
import json
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

from uamcts.experiments.folders import MARKER, folder_kind
from uamcts.study.tasks import DEFAULT_TASK, get_task

__all__ = ["FolderCheck", "check_folder_tree"]


@dataclass
class FolderCheck:
    """What :func:`check_folder_tree` found: the folder's ``kind``, its ``problems``
    (one line each; none for a good folder), ``notes`` (what is incomplete but not
    wrong) and the number of ``episodes`` and ``files`` it checked."""

    folder: Path
    kind: str | None
    problems: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    episodes: int = 0
    files: int = 0

    @property
    def ok(self) -> bool:
        return not self.problems


def _json(path: Path, check: FolderCheck) -> Any:
    """The JSON of ``path``, or ``None`` with a problem."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        check.problems.append(f"{path}: missing")
        return None
    except (OSError, ValueError) as exc:
        check.problems.append(f"{path}: not valid JSON ({exc})")
        return None
    check.files += 1
    return doc


def _object(path: Path, check: FolderCheck) -> dict[str, Any] | None:
    doc = _json(path, check)
    if doc is not None and not isinstance(doc, dict):
        check.problems.append(f"{path}: not a JSON object (it holds a {type(doc).__name__})")
        return None
    return doc


def _settings_problem(build: Callable[[], Any]) -> str | None:
    try:
        build()
    except (ValueError, TypeError) as exc:
        text = str(exc)
        if "planner" in text and "must be one of" in text:
            text += " (a plugin's planner? give uamcts --plugin MODULE check ...)"
        return text
    return None


def _check_model(path: Path, check: FolderCheck) -> None:
    from uamcts.models import load_model

    try:
        load_model(path)
    except (ValueError, TypeError, OSError) as exc:
        check.problems.append(str(exc))
        return
    check.files += 1


def _check_data(task: str, path: Path, check: FolderCheck) -> None:
    """A data-set file of the task ``task``, read by its study object's
    ``check_data_file`` (a task without one has its data sets unchecked)."""
    read = getattr(get_task(task).study(), "check_data_file", None)
    if read is None:
        return
    try:
        read(path)
    except (ValueError, OSError) as exc:
        check.problems.append(str(exc))
        return
    check.files += 1


def _check_reproduction(folder: Path, check: FolderCheck) -> None:
    from uamcts.experiments.settings import ReproduceSettings
    from uamcts.experiments.stats import counted_episodes
    from uamcts.experiments.store import RESULTS, SETTINGS, check_results
    from uamcts.study.migrate import migrate

    doc = _object(folder / SETTINGS, check)
    if doc is None:
        return
    doc = migrate(doc, "reproduce")
    settings: ReproduceSettings | None = None
    problem = _settings_problem(lambda: ReproduceSettings.from_dict(doc))
    if problem:
        check.problems.append(f"{folder / SETTINGS}: {problem}")
    else:
        settings = ReproduceSettings.from_dict(doc)
    task = settings.task if settings else str(doc.get("task", DEFAULT_TASK))
    sid = settings.identity_hash() if settings else None
    records, found, torn = check_results(folder / RESULTS, sid, task)
    check.problems += found
    if (folder / RESULTS).exists():
        check.files += 1
    if torn:
        check.notes.append(
            f"{folder / RESULTS}: a half-written last line ({torn} bytes, an interrupted "
            "run); the next run into this folder moves it aside and runs its episode again"
        )
    if settings is None:
        check.episodes += len(records)
        return
    counted, beyond = counted_episodes(records, settings.trials)
    check.episodes += len(counted)
    want = settings.trials * len(settings.planners) * len(settings.sizes)
    if len(counted) < want and not found:
        check.notes.append(
            f"{folder}: {len(counted)} of {want} episodes recorded (an interrupted run: the "
            "same command resumes it)"
        )
    if beyond:
        check.notes.append(
            f"{folder}: {beyond} more episodes of trials {settings.trials} and later are "
            "recorded and not counted (settings.json holds fewer trials)"
        )
    models = folder / "models"
    for size in settings.sizes:
        path = models / f"{settings.fitted_model}_{size}.json"
        if path.exists():
            _check_model(path, check)
        elif any(int(r["dataset_size"]) == size for r in records):
            check.problems.append(f"{path}: missing, although episodes of its model are recorded")
    data = folder / "data"
    if data.is_dir():
        for path in sorted(data.glob("*.csv")):
            _check_data(settings.task, path, check)


def _check_inner(folder: Path, check: FolderCheck) -> None:
    """Every reproduction folder below ``folder`` (a study's runs)."""
    for root, dirs, _files in os.walk(folder):
        dirs.sort()
        here = Path(root)
        if here != folder and folder_kind(here) == "reproduction":
            _check_reproduction(here, check)
            dirs[:] = []


def _check_sweep(folder: Path, check: FolderCheck) -> None:
    if (folder / "sweep.json").exists():
        _object(folder / "sweep.json", check)
    else:
        check.notes.append(f"{folder}: no sweep.json yet (the sweep has not finished)")
    _check_inner(folder, check)


def _check_data_seeds(folder: Path, check: FolderCheck) -> None:
    _object(folder / "settings.json", check)
    if (folder / "pooled.json").exists():
        _object(folder / "pooled.json", check)
    else:
        check.notes.append(f"{folder}: no pooled.json yet (the study has not finished)")
    _check_inner(folder, check)


def _check_study(folder: Path, check: FolderCheck, settings_file: str, cls: Any) -> None:
    """A study folder: its settings file builds a ``cls``, and its runs check out."""
    doc = _object(folder / settings_file, check)
    if doc is not None:
        kw: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in doc.items()}
        problem = _settings_problem(lambda: cls(**kw))
        if problem:
            check.problems.append(f"{folder / settings_file}: {problem}")
    _check_inner(folder, check)


#: The study folders' kinds: the module that writes them (imported when a folder of the
#: kind is checked) and its settings class, which the folder's ``SETTINGS`` file builds.
_STUDIES = {
    "tune": ("uamcts.studies.tune", "TuneSettings"),
    "knob": ("uamcts.studies.knob", "KnobSettings"),
}


def _check_study_kind(folder: Path, check: FolderCheck, kind: str) -> None:
    module, cls = _STUDIES[kind]
    study = importlib.import_module(module)
    _check_study(folder, check, study.SETTINGS, getattr(study, cls))


def _check_table1(folder: Path, check: FolderCheck) -> None:
    for path in sorted(folder.glob("gp_*.json")):
        _check_model(path, check)
    for path in sorted(folder.glob("*.csv")):
        _check_data(DEFAULT_TASK, path, check)  # uamcts table1: the default task's


def _check_camera_examples(folder: Path, check: FolderCheck) -> None:
    params = folder / "params.txt"
    try:
        lines = params.read_text(encoding="utf-8").splitlines()
    except (OSError, ValueError) as exc:
        check.problems.append(f"{params}: cannot be read ({exc})")
        return
    check.files += 1
    for line in lines:
        name = line.split("=", 1)[0].strip()
        if name.endswith(".png"):
            if (folder / name).is_file():
                check.files += 1
            else:
                check.problems.append(f"{folder / name}: missing (params.txt lists it)")


_CHECKS: dict[str, Callable[[Path, FolderCheck], None]] = {
    "reproduction": _check_reproduction,
    "sweep": _check_sweep,
    "data-seeds": _check_data_seeds,
    **{kind: partial(_check_study_kind, kind=kind) for kind in _STUDIES},
    "table1": _check_table1,
    "camera-examples": _check_camera_examples,
}


def check_folder_tree(folder: str | Path) -> FolderCheck:
    """Verify ``folder`` (see the module docstring); reads only. A path that does not
    exist or is a file raises :class:`ValueError`."""
    folder = Path(folder)
    if not folder.exists():
        raise ValueError(f"folder {str(folder)!r} does not exist")
    if not folder.is_dir():
        raise ValueError(f"folder {str(folder)!r} is a file, not a folder")
    kind = folder_kind(folder)
    check = FolderCheck(folder, kind)
    if kind == "":
        check.problems.append(f"{folder}: empty, no output of uamcts")
    elif kind is None:
        check.problems.append(
            f"{folder}: not a folder of uamcts (no {MARKER}, and not the files any of its "
            "commands writes)"
        )
    else:
        _CHECKS[kind](folder, check)
    return check
