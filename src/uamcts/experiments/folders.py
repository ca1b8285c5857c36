"""What kind of output folder a path is, and whether a command may write into it.

Every command that writes a folder (``uamcts reproduce``, ``sweep``, ``tune``, ``knob``,
``table1 --out``, ``camera --examples``) writes only into a folder that is empty (or
does not exist yet) or is already a folder of its own kind, and refuses any other in
one line before it writes anything: nothing of the user's is overwritten, and one
command's folder is never mixed with another's. A folder says what it is in
:data:`MARKER` (``{"kind": ..., "written_by": ...}``), written when a command first
writes into it; a folder from before the marker is recognised by the files its command
writes (:data:`KINDS`). ``docs/folders.md`` lists the kinds and their files.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "KINDS",
    "MARKER",
    "FolderKind",
    "FolderKindError",
    "claim_folder",
    "folder_kind",
    "make_folder",
]

#: The file in which a folder says what kind it is.
MARKER = "uamcts-folder.json"
#: Entries that do not make a folder anyone's: the writer's lock (empty between runs)
#: and what file browsers leave behind.
_IGNORED = frozenset({"writer.lock", ".DS_Store", "Thumbs.db"})


class FolderKindError(ValueError):
    """The output folder is not empty and not of the kind the command writes."""


def _json_object(path: Path) -> dict[str, Any] | None:
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) else None


# What the commands' folders held before the marker (the files the code writes first).
def _reproduction(folder: Path) -> bool:
    settings = folder / "settings.json"
    if settings.is_file():  # a knob study's settings.json has its plants and rhos
        doc = _json_object(settings)
        return doc is None or not {"plants", "rhos"} <= set(doc)
    return (folder / "results.jsonl").is_file()


def _knob(folder: Path) -> bool:
    doc = _json_object(folder / "settings.json")
    return (doc is not None and {"plants", "rhos"} <= set(doc)) or (
        folder / "knob_summary.json"
    ).is_file()


def _sweep(folder: Path) -> bool:
    return (folder / "sweep.json").is_file() or any(
        (p / "settings.json").is_file() for p in folder.glob("seconds_*")
    )


def _tune(folder: Path) -> bool:
    return (folder / "tune.json").is_file()


_TABLE1 = re.compile(r"(train_\d+\.csv|test\.csv|gp_\d+\.json)")


def _table1(folder: Path) -> bool:
    """Only the data sets and models of ``table1 --out``, its ``test.csv`` and models
    among them: CSV files alone may be the user's own pours, models alone a
    reproduction's ``models/``."""
    names = [p.name for p in folder.iterdir() if p.name not in _IGNORED]
    return (
        all(_TABLE1.fullmatch(n) and (folder / n).is_file() for n in names)
        and "test.csv" in names
        and any(n.startswith("gp_") for n in names)
    )


def _camera_examples(folder: Path) -> bool:
    try:
        with (folder / "params.txt").open(encoding="utf-8") as fh:
            return fh.readline().startswith("# rendered by uamcts")
    except (OSError, ValueError):
        return False


@dataclass(frozen=True)
class FolderKind:
    """A kind of output folder: its name (in :data:`MARKER` and in messages), the
    command that writes it and how a folder without the marker is recognised."""

    name: str
    command: str
    recognise: Callable[[Path], bool]


#: The kinds, in the order a folder without a marker is tried.
KINDS: dict[str, FolderKind] = {
    k.name: k
    for k in (
        FolderKind("knob", "uamcts knob", _knob),
        FolderKind("reproduction", "uamcts reproduce", _reproduction),
        FolderKind("data-seeds", "uamcts reproduce --data-seeds", lambda folder: False),
        FolderKind("sweep", "uamcts sweep", _sweep),
        FolderKind("tune", "uamcts tune", _tune),
        FolderKind("table1", "uamcts table1 --out", _table1),
        FolderKind("camera-examples", "uamcts camera --examples", _camera_examples),
    )
}


def _entries(folder: Path) -> list[str]:
    return sorted(p.name + ("/" if p.is_dir() else "") for p in folder.iterdir())


def folder_kind(folder: str | Path) -> str | None:
    """The kind of an existing folder: its marker's, else the first of :data:`KINDS`
    that recognises its files; ``""`` for an empty folder (or none); ``None`` for a
    folder of files no command of uamcts wrote, or a file. Reads only."""
    folder = Path(folder)
    if not folder.exists():
        return ""
    if not folder.is_dir():
        return None
    if not [e for e in _entries(folder) if e not in _IGNORED]:
        return ""
    marker = _json_object(folder / MARKER)
    if marker is not None and marker.get("kind") in KINDS:
        return str(marker["kind"])
    for kind in KINDS.values():
        if kind.recognise(folder):
            return kind.name
    return None


def claim_folder(folder: str | Path, kind: str, flag: str = "--out") -> None:
    """Refuse, with a :class:`FolderKindError` naming ``flag`` and the folder, a
    ``folder`` that a command writing folders of ``kind`` must not write into: one that
    is not empty and holds another kind's folder or files of no kind. Reads only."""
    want = KINDS[kind]
    folder = Path(folder)
    have = folder_kind(folder)
    if have in ("", kind):
        return
    if not folder.is_dir():
        raise FolderKindError(f"{flag} {str(folder)!r} is a file, not a folder")
    if have is not None:
        other = KINDS[have]
        raise FolderKindError(
            f"{flag} {str(folder)!r} is a {other.name} folder (of {other.command}), not a "
            f"{want.name} folder: {want.command} writes only into an empty folder or its "
            f"own; choose another {flag} folder"
        )
    names = [e for e in _entries(folder) if e not in _IGNORED]
    shown = ", ".join(names[:4]) + (", ..." if len(names) > 4 else "")
    raise FolderKindError(
        f"{flag} {str(folder)!r} is not empty ({shown}) and not a {want.name} folder: "
        f"{want.command} writes only into an empty folder or its own; choose another "
        f"{flag} folder"
    )


def make_folder(folder: str | Path, kind: str) -> Path:
    """Create ``folder`` (with its parents) and its :data:`MARKER` naming ``kind``, if
    it has none; call it after :func:`claim_folder` and every other check."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    marker = folder / MARKER
    if not marker.exists():
        doc = {"kind": kind, "written_by": KINDS[kind].command}
        marker.write_text(json.dumps(doc, indent=2) + "\n")
    return folder
