"""The model registry: one :class:`ModelSpec` per model class, found by name or file format.

A spec says how to get a model of its class: fit it on data, rebuild it from a saved
document, or make it from nothing (a model that needs no data). :func:`fit_model` and
:func:`load_model` are what the command line, the experiments and the ROS nodes call;
a package adds its models with :func:`register_model` (``docs/model.md``, "Writing a
model").
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uamcts._registry import Registry
from uamcts.models.fileformat import ModelFileError, read_document

__all__ = [
    "MODELS",
    "ModelSpec",
    "fit_model",
    "get_model_spec",
    "load_model",
    "model_from_dict",
    "model_names",
    "register_model",
    "unregister_model",
]


@dataclass(frozen=True)
class ModelSpec:
    """How to get a model of one class.

    Attributes:
        name: the registry name (``"gp"``), also accepted by :func:`load_model`
            when ``make`` is set.
        help: one line for ``--help`` texts and error messages.
        fit: ``fit(X, y, seed) -> model``, a model fitted on features ``X`` of shape
            ``(n, n_features)`` and targets ``y`` of shape ``(n,)``; ``seed`` fixes
            any randomness of the fit.
        from_dict: ``from_dict(doc, source) -> model``, the model of a saved document;
            ``source`` names the document in error messages.
        make: ``make(**context) -> model``, for a model that needs no data; ``context``
            holds what the application passes to :func:`load_model` (the pouring
            experiments pass ``plant_config``, the plant the model stands for).
        min_rows: the fewest training rows ``fit`` accepts (checked by the experiments
            before they write anything).
        format: the ``"format"`` string of the documents ``from_dict`` reads; given
            exactly when ``from_dict`` is.
        task: the task whose features and targets the model is fitted on (default
            ``"pouring"``: features ``(level, alpha, d)``, one target); ``model_names()``
            lists one task's models.
    """

    name: str
    help: str
    fit: Callable[[np.ndarray, np.ndarray, int], Any] | None = None
    from_dict: Callable[[Any, str], Any] | None = None
    make: Callable[[], Any] | None = None
    format: str | None = None
    min_rows: int = 2
    task: str = "pouring"

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name or self.name != self.name.strip():
            raise ValueError(f"model name must be a non-empty, unpadded string, got {self.name!r}")
        if not isinstance(self.help, str) or not self.help or "\n" in self.help:
            raise ValueError(f"model {self.name!r}: help must be one non-empty line")
        if self.fit is None and self.from_dict is None and self.make is None:
            raise ValueError(f"model {self.name!r}: give at least one of fit, from_dict, make")
        if (
            isinstance(self.min_rows, bool)
            or not isinstance(self.min_rows, int)
            or self.min_rows < 1
        ):
            raise ValueError(f"model {self.name!r}: min_rows must be an integer >= 1")
        if (self.from_dict is None) != (self.format is None):
            raise ValueError(f"model {self.name!r}: give format exactly when from_dict is given")
        if self.format is not None and (not isinstance(self.format, str) or not self.format):
            raise ValueError(f"model {self.name!r}: format must be a non-empty string")
        if not isinstance(self.task, str) or not self.task:
            raise ValueError(f"model {self.name!r}: task must be a non-empty string")


def _quoted(names: Any) -> str:
    return ", ".join(repr(n) for n in names) or "none"


def _check(spec: ModelSpec) -> None:
    for other in MODELS.specs():
        if spec.format is not None and other.format == spec.format and other.name != spec.name:
            raise ValueError(
                f"model {spec.name!r}: format {spec.format!r} is registered already "
                f"by model {other.name!r}"
            )


#: The models by name. The built-in ones are declared here, each by the module and
#: attribute of its spec (imported on first use), so that every list of models is whole
#: whichever modules were imported; a plugin's are added by :func:`register_model`.
MODELS: Registry[ModelSpec] = Registry(
    "model",
    ModelSpec,
    builtin={
        "gp": "uamcts.models.gp:MODEL_SPEC",
        "gp-paper": "uamcts.models.gp:PAPER_MODEL_SPEC",
        "gp-ensemble": "uamcts.models.ensemble:MODEL_SPEC",
        "gp-error": "uamcts.models.error_model:MODEL_SPEC",
        "gbr-ensemble": "uamcts.models.gbr:MODEL_SPEC",
        "gp-hetero": "uamcts.models.heteroscedastic:MODEL_SPEC",
        "oracle": "uamcts.pouring.oracle:MODEL_SPEC",
        "mixing-gp": "uamcts.mixing.model:MODEL_SPEC",
        "mixing-oracle": "uamcts.mixing.oracle:MODEL_SPEC",
    },
    check=_check,
)
#: Add a model: :class:`ValueError` if a different model of its name or another model of
#: its format is registered (registering the same spec again does nothing).
register_model = MODELS.register
#: Remove the model called ``name`` from the registry and return its spec.
unregister_model = MODELS.unregister
#: The spec of the model ``name``; an unknown one raises :class:`ValueError` calling it ``what``.
get_model_spec = MODELS.get


def model_names(task: str | None = "pouring") -> tuple[str, ...]:
    """The registered model names of ``task`` (``None``: of every task, without importing
    any model), in the registry's order."""
    if task is None:
        return MODELS.names()
    return tuple(s.name for s in MODELS.specs() if s.task == task)


def fit_model(name: str, X: Any, y: Any, *, seed: int = 0) -> Any:
    """The model called ``name`` fitted on ``(X, y)`` with randomness seed ``seed``."""
    spec = get_model_spec(name)
    if spec.fit is None:
        can = [s.name for s in MODELS.specs() if s.fit is not None]
        raise ValueError(f"model {name!r} is not fitted from data; models that are: {_quoted(can)}")
    return spec.fit(X, y, seed)


def model_from_dict(doc: Any, source: str = "<dict>") -> Any:
    """The model of a saved document, by the spec registered for its ``"format"``.

    Raises :class:`ModelFileError` naming ``source`` if ``doc`` has no format string
    or one no model registered, or if the model's reader refuses the document.
    """
    fmt = doc.get("format") if isinstance(doc, dict) else None
    if not isinstance(fmt, str):
        raise ModelFileError(source, 'not a model document: no "format" string at the top level')
    for spec in MODELS.specs():
        if spec.format == fmt and spec.from_dict is not None:
            return spec.from_dict(doc, source)
    known = [s.format for s in MODELS.specs() if s.format is not None]
    raise ModelFileError(source, f"unknown format {fmt!r}; known formats: {_quoted(known)}")


def load_model(source: str | os.PathLike[str], **context: Any) -> Any:
    """The model named ``source`` (a registered name with ``make``, called with
    ``context``) or saved in the file ``source``.

    Raises :class:`ModelFileError` (a :class:`ValueError`) naming the file if it does
    not exist, is a folder, cannot be read or is not a valid model file of a
    registered format.
    """
    spec = MODELS.get(source) if isinstance(source, str) and source in MODELS else None
    if spec is not None and spec.make is not None:
        return spec.make(**context)
    path = Path(source)
    if not path.exists():
        names = [s.name for s in MODELS.specs() if s.make is not None]
        hint = f"load_model takes a model file or one of {_quoted(names)}"
        if spec is not None:
            needs = "data (fit_model)" if spec.fit is not None else "a saved file"
            hint += f"; model {source!r} needs {needs}"
        raise ModelFileError(path, f"the file does not exist ({hint})")
    if path.is_dir():
        raise ModelFileError(path, "it is a folder, not a model file")
    try:
        doc = read_document(path)
    except OSError as exc:
        raise ModelFileError(path, exc.strerror or str(exc)) from exc
    return model_from_dict(doc, os.fspath(path))
