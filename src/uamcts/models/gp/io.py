"""The GP's saved document: a fitted :class:`~uamcts.models.gp.GPModel` <-> JSON data.

The document layout (format ``"uamcts.models.gp.GPModel"``, version 1) is given in
``docs/model.md``, "File format"; the header, checksum and strict reading are those
of :mod:`uamcts.models.fileformat`. Reading rebuilds the predictor from the stored
values without optimising anything.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any, Final

import numpy as np

from uamcts.models.fileformat import (
    ModelFileError,
    expect_keys,
    json_array,
    json_real,
    make_document,
    read_header,
)
from uamcts.models.gp.settings import (
    _SETTING_NAMES,
    GPHyperparameters,
    _hyper_keys,
    _Settings,
)

if TYPE_CHECKING:
    from uamcts.models.gp.estimator import GPModel

__all__ = ["FORMAT_NAME", "FORMAT_VERSION"]

FORMAT_NAME: Final[str] = "uamcts.models.gp.GPModel"
"""The ``"format"`` string of a GP document."""

FORMAT_VERSION: Final[int] = 1
"""The ``"format_version"`` this code writes and reads."""


def gp_to_document(model: GPModel) -> dict[str, Any]:
    """The document of a fitted model (what :meth:`GPModel.save` writes)."""
    model._fitted_predictor()
    s = model._fitted_settings
    content: dict[str, Any] = {
        "settings": s.to_json(),
        "hyperparameters": model.hyperparameters_.to_json(s.kernel, s.noise),
        "scaling": {
            "x_mean": [float(v) for v in model.x_mean_],
            "x_scale": [float(v) for v in model.x_scale_],
            "y_mean": float(model.y_mean_),
            "y_scale": float(model.y_scale_),
        },
        "training": {
            "X": [[float(v) for v in row] for row in model.X_train_],
            "y": [float(v) for v in model.y_train_],
        },
        "fit_warnings": list(model.fit_warnings_),
    }
    return make_document(FORMAT_NAME, FORMAT_VERSION, content)


def gp_from_document(cls: type[GPModel], doc: Any, path: str | os.PathLike[str]) -> GPModel:
    """The model of a GP document; :class:`ModelFileError` naming ``path`` if it is not
    a valid one."""

    def fail(problem: str) -> ModelFileError:
        return ModelFileError(path, problem)

    content = expect_keys(
        read_header(doc, path, FORMAT_NAME, FORMAT_VERSION),
        ("settings", "hyperparameters", "scaling", "training", "fit_warnings"),
        "content",
        fail,
    )
    raw_settings = expect_keys(content["settings"], _SETTING_NAMES, "content.settings", fail)
    try:
        settings = _Settings(**raw_settings)
    except (TypeError, ValueError) as exc:
        raise fail(f"content.settings: {exc}") from exc

    keys = _hyper_keys(settings.kernel, settings.noise)
    raw_hp = expect_keys(content["hyperparameters"], keys, "content.hyperparameters", fail)
    hp_values: dict[str, float] = {}
    for key in keys:
        hp_values[key] = json_real(
            raw_hp[key], f"content.hyperparameters.{key}", fail, positive=True
        )
    hp = GPHyperparameters(**hp_values)

    scaling = expect_keys(
        content["scaling"], ("x_mean", "x_scale", "y_mean", "y_scale"), "content.scaling", fail
    )
    training = expect_keys(content["training"], ("X", "y"), "content.training", fail)
    X = json_array(training["X"], "content.training.X", 2, fail)
    n, d = X.shape
    if n < 2 or d < 1:
        raise fail(f"content.training.X must have at least 2 rows and 1 column, got {X.shape}")
    y = json_array(training["y"], "content.training.y", 1, fail)
    if y.shape != (n,):
        raise fail(f"content.training.y must have shape ({n},) to match X, got {y.shape}")
    x_mean = json_array(scaling["x_mean"], "content.scaling.x_mean", 1, fail)
    x_scale = json_array(scaling["x_scale"], "content.scaling.x_scale", 1, fail)
    for name, arr in (("x_mean", x_mean), ("x_scale", x_scale)):
        if arr.shape != (d,):
            raise fail(f"content.scaling.{name} must have shape ({d},), got {arr.shape}")
    if np.any(x_scale <= 0.0):
        raise fail(f"content.scaling.x_scale must be > 0, got {x_scale.tolist()}")
    y_mean = json_real(scaling["y_mean"], "content.scaling.y_mean", fail, positive=False)
    y_scale = json_real(scaling["y_scale"], "content.scaling.y_scale", fail, positive=True)

    warn_list = content["fit_warnings"]
    if not isinstance(warn_list, list) or not all(isinstance(w, str) for w in warn_list):
        raise fail(f"content.fit_warnings must be a list of strings, got {warn_list!r}")

    model = cls(**{name: getattr(settings, name) for name in _SETTING_NAMES})
    try:
        model._install(settings, X, y, x_mean, x_scale, y_mean, y_scale, hp, list(warn_list))
    except np.linalg.LinAlgError as exc:
        raise fail(f"the stored kernel matrix is not positive definite ({exc})") from exc
    return model
