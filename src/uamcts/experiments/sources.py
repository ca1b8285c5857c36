"""A reproduction's model read from a saved model file (``uamcts reproduce --model FILE``).

The file is one that :meth:`~uamcts.models.GPModel.save` (``uamcts table1 --out``) or any
registered model's ``to_dict`` wrote (``docs/model.md``, "File format"). A run identifies
it by the SHA-256 of its bytes (``ReproduceSettings.model_sha256``), so that a changed
file is refused when the run resumes; the user's own pours are read by
:func:`~uamcts.experiments.table1.load_user_datasets`.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uamcts._validation import check_int
from uamcts.experiments.paper import DATASET_SIZES
from uamcts.models import get_model_spec, model_from_dict, model_names
from uamcts.models.fileformat import ModelFileError, read_document

__all__ = [
    "BUILTIN_POURS",
    "NO_DATA_SIZE",
    "ModelFile",
    "check_sources",
    "file_sha256",
    "read_model_file",
    "training_rows",
]

#: The pours of the built-in data's largest training set: every size from 2 up to it is
#: a nested random subset of it (:func:`~uamcts.pouring.data.make_paper_datasets`).
BUILTIN_POURS = max(DATASET_SIZES)

#: The ``dataset_size`` of the one run of a model that needs no data (the oracle) unless
#: the run names another.
NO_DATA_SIZE = 0


def file_sha256(path: str | os.PathLike[str]) -> str:
    """The SHA-256 (hex) of the bytes of ``path``."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def training_rows(model: Any) -> int | None:
    """How many rows the model was fitted on, if it keeps them (a GP keeps its training
    inputs, and so do the models built on one GP); ``None`` if it does not say."""
    X = getattr(model, "X_train_", None)
    if X is not None:
        return len(X)
    for attr in ("mean_model_", "gp_"):
        inner = getattr(model, attr, None)
        if inner is not None:
            return training_rows(inner)
    outputs = getattr(model, "outputs", None)
    if outputs:
        rows = {training_rows(m) for m in outputs}
        return rows.pop() if len(rows) == 1 else None
    return None


@dataclass(frozen=True)
class ModelFile:
    """A model read from a file: the registered ``name`` of its format, the ``model``,
    the file's ``sha256`` and the number of training rows it keeps (or ``None``)."""

    name: str
    model: Any
    sha256: str
    rows: int | None


def read_model_file(
    path: str | os.PathLike[str],
    task: str,
    n_features: int | None = None,
    *,
    what: str = "model file",
    sha256: str | None = None,
) -> ModelFile:
    """The model saved in ``path``, checked for the task ``task``: a registered format
    of that task, ``n_features`` feature columns (if given) and, if ``sha256`` is given,
    those bytes. Anything else raises :class:`ValueError` naming ``what`` and the file."""
    where = f"{what} {os.fspath(path)!r}"
    p = Path(path)
    if not p.exists():
        raise ValueError(f"{where} does not exist")
    if p.is_dir():
        raise ValueError(f"{where} is a folder, not a model file")
    digest = file_sha256(p)
    if sha256 is not None and digest != sha256:
        raise ValueError(
            f"{where} changed: its sha256 is {digest}, the run's settings have {sha256}"
        )
    try:
        doc = read_document(p)
        fmt = doc.get("format") if isinstance(doc, dict) else None
        model = model_from_dict(doc, os.fspath(p))
    except ModelFileError as exc:
        raise ValueError(f"{where} is not a model file: {exc.problem}") from exc
    except OSError as exc:
        raise ValueError(f"{where} cannot be read: {exc.strerror or exc}") from exc
    name = next(n for n in model_names(task=None) if get_model_spec(n).format == fmt)
    spec = get_model_spec(name)
    if spec.task != task:
        raise ValueError(
            f"{where} holds a {name!r} model, of task {spec.task!r}; this run's task is {task!r}"
        )
    have = getattr(model, "n_features", None)
    if n_features is not None and have != n_features:
        raise ValueError(
            f"{where} holds a model of {have} features; task {task!r} plans with "
            f"{n_features} features"
        )
    return ModelFile(name, model, digest, training_rows(model))


def check_sources(settings: Any, spec: Any) -> None:
    """Check a reproduction's ``sizes`` against where the models come from: the built-in data (any
    size from 2 to :data:`BUILTIN_POURS`), the user's data (``data_sha256``), a
    model file (``model_sha256``, one size) or no data at all (the oracle: one size,
    by default :data:`NO_DATA_SIZE`, or the paper's sizes of a folder from before)."""
    for name in ("data_sha256", "model_sha256"):
        value = getattr(settings, name)
        if value is not None and not _is_sha256(value):
            raise ValueError(f"{name} must be 64 lowercase hex digits, got {value!r}")
    for where, digest in (("data_dir", "data_sha256"), ("model_file", "model_sha256")):
        if getattr(settings, where) is not None and getattr(settings, digest) is None:
            raise ValueError(f"{where} needs {digest}, the digest of its content")
    if settings.data_sha256 is not None and settings.model_sha256 is not None:
        raise ValueError(
            "data_sha256 and model_sha256 exclude each other: a model file is fitted "
            "already, on its own data"
        )
    if not settings.sizes:
        raise ValueError("sizes must name at least one data-set size")
    for s in settings.sizes:
        check_int("sizes", s, low=0)
    if len(set(settings.sizes)) != len(settings.sizes):
        raise ValueError(f"sizes must not repeat a size, got {list(settings.sizes)}")
    if settings.model_sha256 is not None:
        if spec is not None and spec.from_dict is None:
            raise ValueError(f"model {settings.model!r} has no file format to read")
        if len(settings.sizes) != 1:
            raise ValueError(
                f"sizes must be one size with a model file (its label), got {list(settings.sizes)}"
            )
        return
    if spec is not None and spec.make is not None and spec.fit is None:
        if settings.data_sha256 is not None:
            raise ValueError(f"data_sha256: model {settings.model!r} needs no data")
        # one size, the label of its one run; or the paper's sizes, one run each, of
        # a folder written before
        if len(settings.sizes) > 1 and not set(settings.sizes) <= set(DATASET_SIZES):
            raise ValueError(
                f"sizes must be one size with model {settings.model!r} (it needs no data and "
                f"runs once, labelled with it; {NO_DATA_SIZE} by default); "
                f"got {list(settings.sizes)}"
            )
        return
    if settings.data_sha256 is not None:
        for s in settings.sizes:
            check_int("sizes", s, low=1)
        return
    for s in settings.sizes:
        if not 2 <= s <= BUILTIN_POURS:
            raise ValueError(
                f"sizes must be in [2, {BUILTIN_POURS}] (nested subsets of the built-in "
                f"data's {BUILTIN_POURS} training pours), got {s}"
            )


def _is_sha256(value: Any) -> bool:
    return (
        isinstance(value, str) and len(value) == 64 and all(c in "0123456789abcdef" for c in value)
    )
