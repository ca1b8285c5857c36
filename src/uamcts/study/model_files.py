"""A model read from a saved model file (``uamcts reproduce --model FILE``).

The file is one that :meth:`~uamcts.models.GPModel.save` (``uamcts table1 --out``) or any
registered model's ``to_dict`` wrote (``docs/model.md``, "File format"). A run identifies
it by the SHA-256 of its bytes (``ReproduceSettings.model_sha256``), so that a changed
file is refused when the run resumes.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uamcts.models import get_model_spec, model_from_dict, model_names
from uamcts.models.fileformat import ModelFileError, read_document

__all__ = ["ModelFile", "file_sha256", "read_model_file", "training_rows"]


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
