"""The JSON file format of saved models, for the GP and for any other model.

A model file is one JSON object ``{"format", "format_version", "content", "sha256"}``:
``format`` names the model's document layout, ``content`` is the model's own data and
``sha256`` the SHA-256 of the canonical serialisation of the other three keys. This
module writes such files atomically, reads them strictly and checks their header;
what ``content`` holds is the model's business (``docs/model.md``, "File format").
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from uamcts._validation import check_array

__all__ = [
    "ModelFileError",
    "canonical_bytes",
    "checksum",
    "document_text",
    "expect_keys",
    "json_array",
    "json_real",
    "make_document",
    "read_document",
    "read_header",
    "write_document",
]

HEADER_KEYS: tuple[str, ...] = ("format", "format_version", "content", "sha256")


class ModelFileError(ValueError):
    """A model file (or document) cannot be read or written: malformed, of an unknown
    format or version, failing its checksum, or in a folder that does not exist."""

    def __init__(
        self, path: str | os.PathLike[str], problem: str, *, action: str = "load a model from"
    ) -> None:
        self.path = os.fspath(path)
        self.problem = problem
        super().__init__(f"cannot {action} {self.path!r}: {problem}")


Fail = Callable[[str], ModelFileError]
"""Turns a problem into the :class:`ModelFileError` that names the source."""


# ------------------------------------------------------------------ write


def canonical_bytes(obj: Any) -> bytes:
    """Canonical serialisation: sorted keys, no whitespace, ASCII, no NaN/Infinity."""
    return json.dumps(
        obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False
    ).encode("ascii")


def checksum(format_name: str, format_version: int, content: Any) -> str:
    """SHA-256 (hex) of the canonical serialisation of the three signed keys."""
    header = {"format": format_name, "format_version": format_version, "content": content}
    return hashlib.sha256(canonical_bytes(header)).hexdigest()


def make_document(format_name: str, format_version: int, content: Any) -> dict[str, Any]:
    """The document of ``content``: the header keys and the checksum."""
    return {
        "format": format_name,
        "format_version": format_version,
        "content": content,
        "sha256": checksum(format_name, format_version, content),
    }


def document_text(doc: Any) -> str:
    """The text of a model file: sorted keys, one-space indent, a final newline."""
    return json.dumps(doc, indent=1, sort_keys=True, allow_nan=False) + "\n"


def write_document(path: str | os.PathLike[str], doc: Any) -> Path:
    """Write ``doc`` to ``path`` atomically and return the path.

    The text goes to a temporary file in the same folder, which then replaces
    ``path`` (:func:`os.replace`), so a crash never leaves a half-written file.
    Raises :class:`ModelFileError` naming ``path`` if the folder does not exist,
    ``path`` is a folder, or the file cannot be written.
    """
    target = Path(path)
    data = document_text(doc).encode("utf-8")

    def fail(problem: str) -> ModelFileError:
        return ModelFileError(target, problem, action="save a model to")

    folder = target.parent
    if not folder.is_dir():
        there = "is not a folder" if folder.exists() else "does not exist"
        raise fail(f"the folder {os.fspath(folder)!r} {there}")
    if target.is_dir():
        raise fail("it is a folder")
    tmp = folder / f".{target.name}.{os.getpid()}.tmp"
    try:
        with open(tmp, "xb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise fail(exc.strerror or str(exc)) from exc
    return target


# ------------------------------------------------------------------- read


class _JSONContentError(ValueError):
    pass


def _reject_constant(token: str) -> Any:
    raise _JSONContentError(f"non-finite number {token!r} (NaN/Infinity are not allowed)")


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _JSONContentError(f"duplicate key {key!r}")
        out[key] = value
    return out


def read_document(path: str | os.PathLike[str]) -> Any:
    """Read the JSON of a model file strictly: UTF-8, no ``NaN``/``Infinity``, no
    duplicate keys; the header is not checked (see :func:`read_header`).

    Raises :class:`ModelFileError` naming the file for text that is not UTF-8 or
    not such JSON; :class:`OSError` (e.g. a missing file) propagates unchanged.
    """
    raw = Path(path).read_bytes()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ModelFileError(path, f"not UTF-8 text ({exc})") from exc
    try:
        return json.loads(text, parse_constant=_reject_constant, object_pairs_hook=_no_duplicates)
    except (json.JSONDecodeError, _JSONContentError) as exc:
        raise ModelFileError(path, f"not valid JSON: {exc}") from exc


def read_header(
    doc: Any, source: str | os.PathLike[str], format_name: str, format_version: int
) -> Any:
    """Check the header of ``doc`` and return its ``content``.

    Checks, in this order: the top-level keys, the format name, the version (an
    integer equal to ``format_version``) and the checksum. Raises
    :class:`ModelFileError` naming ``source``.
    """

    def fail(problem: str) -> ModelFileError:
        return ModelFileError(source, problem)

    top = expect_keys(doc, HEADER_KEYS, "top level", fail)
    if top["format"] != format_name:
        raise fail(f"format must be {format_name!r}, got {top['format']!r}")
    version = top["format_version"]
    if isinstance(version, bool) or not isinstance(version, int):
        raise fail(f"format_version must be an integer, got {version!r}")
    if version != format_version:
        raise fail(
            f"unsupported format_version {version}; this version of uamcts reads "
            f"format_version {format_version}"
        )
    if not isinstance(top["sha256"], str):
        raise fail(f"sha256 must be a hex string, got {top['sha256']!r}")
    expected = checksum(format_name, version, top["content"])
    if top["sha256"] != expected:
        raise fail(
            "checksum mismatch: the file was modified or corrupted after it was saved "
            f"(stored sha256 {top['sha256']!r}, content hashes to {expected!r})"
        )
    return top["content"]


# --------------------------------------------------------- typed getters


def _quoted(names: Sequence[str]) -> str:
    return ", ".join(repr(n) for n in names)


def expect_keys(value: Any, keys: Sequence[str], where: str, fail: Fail) -> dict[str, Any]:
    """Return ``value`` if it is a JSON object with exactly the keys ``keys``."""
    if not isinstance(value, dict):
        raise fail(f"{where} must be a JSON object, got {type(value).__name__}")
    missing = [k for k in keys if k not in value]
    if missing:
        raise fail(f"{where} is missing key(s) {_quoted(missing)}")
    extra = sorted(k for k in value if k not in keys)
    if extra:
        raise fail(f"{where} has unexpected key(s) {_quoted(extra)}")
    return value


def _is_json_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def json_real(value: Any, where: str, fail: Fail, *, positive: bool) -> float:
    """Return ``value`` as a finite float (``> 0`` if ``positive``)."""
    if not _is_json_number(value):
        raise fail(f"{where} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise fail(f"{where} must be finite, got {v!r}")
    if positive and v <= 0.0:
        raise fail(f"{where} must be > 0, got {v!r}")
    return v


def json_array(value: Any, where: str, ndim: int, fail: Fail) -> np.ndarray:
    """Return a list of numbers (``ndim=1``) or of equally long lists of numbers
    (``ndim=2``) as a finite float64 array."""
    if ndim == 1:
        if not isinstance(value, list) or not all(_is_json_number(v) for v in value):
            raise fail(f"{where} must be a list of numbers")
    else:
        if not isinstance(value, list) or not all(
            isinstance(r, list) and all(_is_json_number(v) for v in r) for r in value
        ):
            raise fail(f"{where} must be a list of lists of numbers")
        widths = {len(r) for r in value}
        if len(widths) > 1:
            raise fail(f"{where} has rows of different lengths {sorted(widths)}")
    try:
        return check_array(where, value, ndim=ndim)
    except (TypeError, ValueError) as exc:
        raise fail(str(exc)) from exc
