"""The results store of an output folder: ``settings.json`` and ``results.jsonl``.

Rules (the folder kinds and the record checks: ``docs/folders.md``):

* a command that reads never writes: :func:`load_results` skips a half-written last
  line with a warning and leaves the file as it is;
* one writer per folder: :class:`ResultsWriter` holds an OS lock on ``writer.lock``
  (with its pid and command in it) for the whole run; the lock goes with the process;
* everything is checked before anything is written: an ``--out`` that is a file or a
  folder of something else (:mod:`uamcts.experiments.folders`), a ``settings.json``
  that is not a JSON object or holds other settings, records of other settings, a
  malformed line or record (:mod:`uamcts.experiments.records`) and a second record of
  an episode are refused before any file is touched;
* only the writer repairs: at the start of a run it moves a half-written last line
  (an interrupted append) to ``results.jsonl.torn`` and says so in one line.
"""

from __future__ import annotations

import json
import os
import shlex
import sys
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import IO, Any

from uamcts.experiments.folders import claim_folder, make_folder
from uamcts.experiments.records import episode_key, record_problem
from uamcts.experiments.settings import (
    ReproduceSettings,
    SettingsMismatchError,
)
from uamcts.study.migrate import migrate

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: no lock
    fcntl = None  # type: ignore[assignment]

__all__ = [
    "LOCK",
    "RESULTS",
    "SETTINGS",
    "TORN",
    "FolderLockedError",
    "OutputFolderError",
    "ResultsWriter",
    "check_folder",
    "check_results",
    "check_study_folder",
    "folder_lock",
    "load_results",
]

RESULTS = "results.jsonl"
SETTINGS = "settings.json"
TORN = "results.jsonl.torn"
LOCK = "writer.lock"


class OutputFolderError(ValueError):
    """The output folder cannot be used for writing."""


class FolderLockedError(OutputFolderError):
    """Another process is writing into the output folder."""


@dataclass
class _Scan:
    """What ``results.jsonl`` holds: its records, the length of its intact part and the
    bytes of a half-written last line after it."""

    records: list[dict[str, Any]]
    good_end: int
    torn: bytes
    missing_newline: bool


def _scan(
    path: Path,
    settings_id: str | None,
    task: str | None = None,
    problems: list[str] | None = None,
) -> _Scan:
    """Read ``results.jsonl`` without changing it. A malformed line before the last one,
    a record that is not what the writer of ``task`` writes
    (:func:`~uamcts.experiments.records.record_problem`), a record of other settings
    and a second record of an episode are errors; with ``problems``, each is appended
    to it (its record left out) instead of raised."""
    if not path.exists():
        return _Scan([], 0, b"", False)
    raw = path.read_bytes()
    lines = raw.split(b"\n")
    records: list[dict[str, Any]] = []
    seen: dict[tuple[str, int, int], int] = {}
    offset = 0

    def refuse(exc: ValueError) -> None:
        if problems is None:
            raise exc
        problems.append(str(exc))

    for i, line in enumerate(lines):
        offset += len(line) + 1
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
            if not isinstance(rec, dict):
                raise ValueError("not an object")
        except ValueError as exc:
            if all(not x.strip() for x in lines[i + 1 :]):
                good = offset - len(line) - 1
                return _Scan(records, good, raw[good:], False)
            refuse(ValueError(f"{path}, line {i + 1}: not a JSON record ({exc})"))
            continue
        rec = migrate(rec, "record")
        if settings_id is not None and rec.get("settings_id", settings_id) != settings_id:
            refuse(
                SettingsMismatchError(
                    f"{path}, line {i + 1}: this episode was run with other settings "
                    f"(settings_id {rec.get('settings_id')!r}, now {settings_id!r}); "
                    "use another --out folder"
                )
            )
            continue
        problem = record_problem(rec, task)
        if problem:
            refuse(ValueError(f"{path}, line {i + 1}: {problem}"))
            continue
        key = episode_key(rec)
        if key in seen:
            refuse(
                ValueError(
                    f"{path}, line {i + 1}: a second record of the episode of line "
                    f"{seen[key]} ({key[0]}, {key[1]} points, trial {key[2]})"
                )
            )
            continue
        seen[key] = i + 1
        records.append(rec)
    return _Scan(records, len(raw), b"", bool(raw) and not raw.endswith(b"\n"))


def load_results(
    path: Path, settings_id: str | None = None, task: str | None = None
) -> list[dict[str, Any]]:
    """The records of ``results.jsonl`` (old field names upgraded), read only, each
    checked against what the writer of ``task`` writes (every task's fields if
    ``None``) and against ``settings_id`` if given. A half-written last line (an
    interrupted write) is skipped with a warning and left in the file for the next
    writer; a malformed line elsewhere, a malformed record and a second record of an
    episode are errors naming the line."""
    scan = _scan(Path(path), settings_id, task)
    if scan.torn:
        warnings.warn(
            f"{path}: ignoring a half-written last line ({len(scan.torn.rstrip())} bytes); "
            f"the next run into this folder moves it to {TORN} and runs its episode again",
            RuntimeWarning,
            stacklevel=2,
        )
    return scan.records


def check_results(
    path: Path, settings_id: str | None = None, task: str | None = None
) -> tuple[list[dict[str, Any]], list[str], int]:
    """Every problem of ``results.jsonl``, read only: the good records, one line per
    problem (each naming the file and line), and the length of a half-written last
    line (0 if none), which is an interrupted write, not a problem."""
    problems: list[str] = []
    scan = _scan(Path(path), settings_id, task, problems)
    return scan.records, problems, len(scan.torn.rstrip())


def _refuse_file(out: Path) -> None:
    """Refuse an ``out`` that is a file or lies below one."""
    for p in (out, *out.parents):
        if p.exists():
            if not p.is_dir():
                where = "" if p == out else f": {p}"
                raise OutputFolderError(f"--out {out}{where} is a file, not a folder")
            return


def _folder_settings(out: Path) -> dict[str, Any] | None:
    path = out / SETTINGS
    if not path.exists():
        return None
    try:
        doc = json.loads(path.read_text())
    except ValueError as exc:
        raise SettingsMismatchError(f"{path} is not valid JSON: {exc}") from exc
    if not isinstance(doc, dict):
        raise SettingsMismatchError(
            f"{path} is not a JSON object of settings (it holds a {type(doc).__name__}); "
            "choose another --out folder"
        )
    return migrate(doc, "reproduce")


def check_folder(out: Path, settings: ReproduceSettings) -> _Scan:
    """Refuse a folder that ``settings`` cannot write into (see the module docstring);
    return what its ``results.jsonl`` holds. Reads only."""
    out = Path(out)
    _refuse_file(out)
    claim_folder(out, "reproduction")
    old = _folder_settings(out)
    if old is not None:
        new = migrate(settings.to_dict(), "reproduce")  # both at today's version
        new.pop("trials")
        old_id = {k: v for k, v in old.items() if k != "trials"}
        if old_id != new:
            diffs = [
                f"{k}: was {old_id.get(k)!r}, now {new.get(k)!r}"
                for k in sorted(set(old_id) | set(new))
                if old_id.get(k) != new.get(k)
            ]
            raise SettingsMismatchError(
                f"{out} holds results made with other settings ({'; '.join(diffs)}); "
                "run with the same settings to resume, or choose another --out folder"
            )
    return _scan(out / RESULTS, settings.identity_hash(), settings.task)


def check_study_folder(
    out: Path,
    name: str,
    current: Mapping[str, Any],
    *,
    ignore: Sequence[str] = (),
    kind: str | None = None,
) -> None:
    """Refuse a study folder ``out`` (of ``uamcts tune``, ``uamcts knob``) that is a
    file, or whose settings file ``name`` is not valid JSON or holds other settings than
    ``current``. Keys of ``ignore`` (for example ``trials``, which a study may extend)
    are not compared; the file of a document ``kind`` is read at today's version first
    (:func:`~uamcts.study.migrate.migrate`: a folder from before a field existed)."""
    if out.exists() and not out.is_dir():
        raise ValueError(f"out {str(out)!r} is a file, not a folder")
    path = out / name
    if not path.exists():
        return
    try:
        old = json.loads(path.read_text())
    except ValueError as exc:
        raise ValueError(f"{path} is not valid JSON ({exc})") from exc
    if kind is not None:
        old = migrate(old, kind)
    new = {k: v for k, v in current.items() if k not in ignore}
    old = {k: v for k, v in old.items() if k not in ignore}
    if old != new:
        diffs = [f"{k}: was {old.get(k)!r}, now {v!r}" for k, v in new.items() if old.get(k) != v]
        raise ValueError(
            f"{out} holds a study with other settings ({'; '.join(diffs)}); run with the "
            "same settings to resume, or choose another --out folder"
        )


@contextmanager
def folder_lock(folder: Path) -> Iterator[None]:
    """Hold the writer's lock of ``folder`` (which must exist); raise
    :class:`FolderLockedError`, naming the holder, when another process holds it."""
    path = Path(folder) / LOCK
    with path.open("a+") as fh:
        if fcntl is not None:
            try:
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                fh.seek(0)
                holder = fh.read().strip() or "holder unknown"
                raise FolderLockedError(
                    f"{folder} is being written by another run ({holder}; lock file {path}); "
                    "wait for it to end or choose another --out folder"
                ) from None
        fh.seek(0)
        fh.truncate()
        fh.write(f"pid {os.getpid()}: {shlex.join(sys.argv)}\n")
        fh.flush()
        try:
            yield
        finally:
            fh.truncate(0)


class ResultsWriter:
    """The one writer of an output folder, for the length of a ``with`` block.

    On entry it creates the folder, takes the lock, checks the folder
    (:func:`check_folder`), repairs a half-written last line, and writes
    ``settings.json``; ``records`` are then the episodes already recorded.
    """

    def __init__(self, out: Path, settings: ReproduceSettings, say: Callable[[str], None]) -> None:
        self.out = Path(out)
        self.path = self.out / RESULTS
        self.settings = settings
        self.say = say
        self.records: list[dict[str, Any]] = []
        self._fh: IO[str] | None = None
        self._stack = ExitStack()

    def __enter__(self) -> ResultsWriter:
        _refuse_file(self.out)
        claim_folder(self.out, "reproduction")
        self.out.mkdir(parents=True, exist_ok=True)
        with ExitStack() as stack:
            stack.enter_context(folder_lock(self.out))
            scan = check_folder(self.out, self.settings)
            make_folder(self.out, "reproduction")
            self._repair(scan)
            (self.out / SETTINGS).write_text(
                json.dumps(self.settings.to_dict(), indent=2, sort_keys=True) + "\n"
            )
            self.records = scan.records
            self._fh = stack.enter_context(self.path.open("a"))
            self._stack = stack.pop_all()
        return self

    def _repair(self, scan: _Scan) -> None:
        if scan.torn:
            with (self.out / TORN).open("ab") as fh:
                fh.write(scan.torn if scan.torn.endswith(b"\n") else scan.torn + b"\n")
            with self.path.open("r+b") as fh:
                fh.truncate(scan.good_end)
            self.say(
                f"{self.path}: moved a half-written last line ({len(scan.torn.rstrip())} "
                f"bytes) to {TORN}; its episode runs again"
            )
        elif scan.missing_newline:
            with self.path.open("ab") as fh:
                fh.write(b"\n")

    def append(self, record: dict[str, Any]) -> None:
        """Append one episode record and make it durable."""
        assert self._fh is not None, "append inside the with block"
        self._fh.write(json.dumps(record) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self._fh = None
        self._stack.close()
