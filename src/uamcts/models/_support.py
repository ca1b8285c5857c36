"""What the models beside the GP share: training-data checks, bootstrap and k-fold splits,
and a base class that saves and loads a model as a checksummed document.

The models themselves are described in ``docs/model.md``, "Other models and their MDEs".
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from uamcts._validation import check_array, check_int
from uamcts.models.fileformat import (
    Fail,
    ModelFileError,
    expect_keys,
    json_real,
    make_document,
    read_document,
    read_header,
    write_document,
)
from uamcts.models.gp import GPModel
from uamcts.models.protocol import VarianceMDEMixin
from uamcts.models.registry import ModelSpec

__all__ = [
    "DocumentModel",
    "bootstrap_data",
    "bootstrap_indices",
    "check_rows",
    "check_training",
    "fit_gp_out_of_fold",
    "gp_out_of_fold",
    "json_int",
    "member_spread",
    "merged_warnings",
    "read_gp",
    "target_variance",
]

MAX_SEED = 2**32 - 1

MEMBERS = 5
"""Members of a bootstrap ensemble."""

MIN_ROWS_BOOTSTRAP = 10
"""Fewest rows a bootstrap ensemble is fitted on."""


def check_training(
    model: str, X: Any, y: Any, *, min_rows: int, why: str
) -> tuple[np.ndarray, np.ndarray]:
    """``(X, y)`` as float64 copies, or one :class:`ValueError` naming ``model`` and the
    minimum number of rows ``min_rows`` (``why`` says where the minimum comes from)."""
    X_arr = check_array("X", X, ndim=2)
    n, d = X_arr.shape
    if d < 1:
        raise ValueError(f"X must have at least 1 column (feature), got shape {X_arr.shape}")
    y_arr = check_array("y", y, shape=(n,))
    if n < min_rows:
        raise ValueError(f"model {model!r} needs at least {min_rows} rows of data ({why}), got {n}")
    return X_arr.copy(), y_arr.copy()


def check_rows(Z: Any, n_features: int) -> np.ndarray:
    """``Z`` as a float64 ``(n, n_features)`` array, or a :class:`ValueError` saying so."""
    Z_arr = check_array("Z", Z, ndim=2)
    if Z_arr.shape[1] != n_features:
        raise ValueError(
            f"Z must have shape (any, {n_features}) to match the training features, "
            f"got {Z_arr.shape}"
        )
    return Z_arr


def bootstrap_indices(n: int, members: int, seed: int) -> np.ndarray:
    """``members`` bootstrap resamples of ``range(n)`` (rows of an ``(members, n)`` array)
    and nothing else drawn from ``seed``."""
    return np.random.default_rng(np.random.SeedSequence(seed)).integers(0, n, size=(members, n))


def bootstrap_data(
    model: str, X: Any, y: Any, seed: Any, why: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """The checked data ``(X, y)`` (at least :data:`MIN_ROWS_BOOTSTRAP` rows, else a
    :class:`ValueError` naming ``model`` and ``why``), :data:`MEMBERS` bootstrap
    resamples of its rows (:func:`bootstrap_indices`) and the checked seed."""
    seed = check_seed(seed)
    X_arr, y_arr = check_training(model, X, y, min_rows=MIN_ROWS_BOOTSTRAP, why=why)
    return X_arr, y_arr, bootstrap_indices(len(y_arr), MEMBERS, seed), seed


FOLDS = 5
"""Folds of the out-of-fold residuals of the error and noise models."""

MIN_ROWS_CV = 2 * FOLDS
WHY_CV = f"{FOLDS} folds of at least 2 held-out rows each"


def gp_out_of_fold(X: np.ndarray, y: np.ndarray, seed: int) -> np.ndarray:
    """Out-of-fold GP means: each row predicted by a GP (the defaults, restarts seeded
    with ``seed``) fitted without it, over :data:`FOLDS` shuffled folds of near-equal
    size drawn from ``seed``."""
    order = np.random.default_rng(np.random.SeedSequence(seed)).permutation(len(y))
    out = np.empty(len(y))
    for held in np.array_split(order, FOLDS):
        keep = np.setdiff1d(order, held)
        gp = GPModel(random_state=seed).fit(X[keep], y[keep])
        out[held] = gp.predict_mean_var(X[held])[0]
    return out


def fit_gp_out_of_fold(
    model: str, X: Any, y: Any, seed: Any
) -> tuple[np.ndarray, np.ndarray, GPModel, np.ndarray, int]:
    """The checked data ``(X, y)`` (at least :data:`MIN_ROWS_CV` rows, else a
    :class:`ValueError` naming ``model``), a GP fitted on it (default settings, restarts
    seeded with ``seed``), its out-of-fold means (:func:`gp_out_of_fold`) and the seed."""
    seed = check_seed(seed)
    X_arr, y_arr = check_training(model, X, y, min_rows=MIN_ROWS_CV, why=WHY_CV)
    gp = GPModel(random_state=seed).fit(X_arr, y_arr)
    return X_arr, y_arr, gp, gp_out_of_fold(X_arr, y_arr, seed), seed


def merged_warnings(models: Any) -> list[str]:
    """The ``fit_warnings_`` of several models, duplicates merged, order kept."""
    out: list[str] = []
    for m in models:
        for w in getattr(m, "fit_warnings_", ()):
            if w not in out:
                out.append(w)
    return out


def member_spread(
    means: np.ndarray, target_variance: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(mean, var, prior_var)`` of an ensemble from its members' means, shape
    ``(members, n)``: the mean over members, their variance (``ddof=1``) and as prior
    variance the training target's variance, or the members' where that is larger (so
    that ``var / prior_var`` stays in [0, 1])."""
    mean = means.mean(axis=0)
    var = means.var(axis=0, ddof=1)
    return mean, var, np.maximum(var, target_variance)


def target_variance(y: np.ndarray) -> float:
    """The variance of the training target (1 for a constant one), the prior variance of
    the ensembles' ``"normalized"`` MDE."""
    v = float(np.var(y))
    return v if v > 0.0 else 1.0


def read_gp(doc: Any, where: str, source: str) -> GPModel:
    """The GP of a GP document nested at ``where`` in the document ``source``."""
    return GPModel.from_dict(doc, f"{source}, {where}")


def json_int(value: Any, where: str, fail: Fail, *, low: int, high: int) -> int:
    """Return ``value`` if it is a JSON integer in ``[low, high]``."""
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise fail(f"{where} must be an integer in [{low}, {high}], got {value!r}")
    return value


class DocumentModel(VarianceMDEMixin):
    """A model saved as one document of :mod:`uamcts.models.fileformat`.

    A subclass sets :attr:`FORMAT`, :attr:`CONTENT_KEYS` and ``_n_features``, writes
    :meth:`_content` (the JSON data of a fitted model) and :meth:`_from_content` (the
    model of checked content, raising through ``fail``) and gets :attr:`n_features`,
    :meth:`to_dict`, :meth:`save`, :meth:`from_dict`, :meth:`load` and
    :meth:`model_spec`; it writes :meth:`fit` too.
    """

    #: The fewest training rows the model fits on (its registry entry says so).
    MIN_ROWS: ClassVar[int] = 2

    FORMAT: ClassVar[str]
    VERSION: ClassVar[int] = 1
    #: The keys of the document's ``content``, checked before :meth:`_from_content`.
    CONTENT_KEYS: ClassVar[tuple[str, ...]]
    _n_features: int

    @property
    def n_features(self) -> int:
        """Number of columns of a feature row."""
        return self._n_features

    @classmethod
    def fit(cls, X: Any, y: Any, seed: int = 0) -> Any:
        """The model fitted on ``(X, y)``, its randomness drawn from ``seed``."""
        raise NotImplementedError

    @classmethod
    def model_spec(cls, name: str, help: str) -> ModelSpec:
        """The registry entry of the class: fitted by :meth:`fit`, read by :meth:`from_dict`."""
        return ModelSpec(
            name=name,
            help=help,
            fit=cls.fit,
            from_dict=cls.from_dict,
            format=cls.FORMAT,
            min_rows=cls.MIN_ROWS,
        )

    def _content(self) -> dict[str, Any]:
        raise NotImplementedError

    @classmethod
    def _from_content(cls, content: dict[str, Any], source: str, fail: Fail) -> Any:
        raise NotImplementedError

    def to_dict(self) -> dict[str, Any]:
        """The JSON document that :meth:`save` writes (``docs/model.md``)."""
        return make_document(self.FORMAT, self.VERSION, self._content())

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the model to ``path`` as JSON (atomically, no pickle); return the path."""
        return write_document(path, self.to_dict())

    @classmethod
    def from_dict(cls, doc: Any, source: str = "<dict>") -> Any:
        """The model of a :meth:`to_dict` document; :class:`ModelFileError` naming
        ``source`` if it is not a valid one."""
        source = os.fspath(source)

        def fail(problem: str) -> ModelFileError:
            return ModelFileError(source, problem)

        content = read_header(doc, source, cls.FORMAT, cls.VERSION)
        return cls._from_content(
            expect_keys(content, cls.CONTENT_KEYS, "content", fail), source, fail
        )

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Any:
        """The model saved in ``path`` (see :meth:`from_dict`)."""
        return cls.from_dict(read_document(path), os.fspath(path))


def check_seed(seed: Any) -> int:
    """A fit seed: an integer in ``[0, 2**32 - 1]``."""
    return check_int("seed", seed, low=0, high=MAX_SEED)


def json_positive(value: Any, where: str, fail: Fail) -> float:
    """A finite number > 0."""
    return json_real(value, where, fail, positive=True)
