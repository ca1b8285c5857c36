"""A GP with a learned error model, registered as ``"gp-error"``: the MDE is a second GP's
prediction of the first one's absolute error, learned from out-of-fold residuals (in the
spirit of Mitrano et al. and LaGrassa et al.).

See ``docs/model.md``, "Other models and their MDEs".
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from uamcts.models._support import (
    MIN_ROWS_CV,
    DocumentModel,
    check_rows,
    fit_gp_out_of_fold,
    merged_warnings,
    read_gp,
)
from uamcts.models.ensemble import GPMeans
from uamcts.models.fileformat import Fail
from uamcts.models.gp import GPModel

__all__ = ["GPErrorModel"]


class GPErrorModel(DocumentModel):
    """The GP's mean, and as MDE the expected absolute error ``e(z)`` predicted by a second
    GP (both :class:`~uamcts.models.gp.GPModel` with its default settings).

    The error GP is fitted on ``|y_i - m_{-i}(z_i)|``, the absolute residuals of GPs
    fitted without row ``i`` (5-fold, :func:`~uamcts.models._support.gp_out_of_fold`);
    its prediction is clipped at 0. ``"variance"`` is ``e^2``, ``"std"`` is ``e``; there
    is no prior variance, so no ``"normalized"`` (``predict_mean_var_prior`` returns the
    variance in its place). As a distribution of a new measurement it is read as the
    Gaussian whose mean absolute deviation is ``e``: variance ``pi / 2 * e^2``.
    """

    mde_kinds = ("variance", "std")
    FORMAT = "uamcts.models.error_model.GPErrorModel"
    MIN_ROWS = MIN_ROWS_CV
    CONTENT_KEYS = ("mean_model", "error_model")

    def __init__(self, mean_model: GPModel, error_model: GPModel) -> None:
        self.mean_model_ = mean_model
        self.error_model_ = error_model
        self.fit_warnings_ = merged_warnings([mean_model, error_model])
        self._n_features = mean_model.n_features
        self._means = GPMeans([mean_model, error_model])

    @classmethod
    def fit(cls, X: Any, y: Any, seed: int = 0) -> GPErrorModel:
        """Fit the GP on ``(X, y)`` and the error GP on its out-of-fold absolute residuals
        (folds and restarts drawn from ``seed``)."""
        X_arr, y_arr, mean_model, oof, seed = fit_gp_out_of_fold("gp-error", X, y, seed)
        return cls(mean_model, GPModel(random_state=seed).fit(X_arr, np.abs(y_arr - oof)))

    def predict_mean_var_prior(
        self, Z: Any, *, check_input: bool = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The GP's mean and the squared predicted absolute error (twice), each ``(n,)``."""
        Z_arr = check_rows(Z, self._n_features) if check_input else Z
        mean, error = self._means(Z_arr)
        np.maximum(error, 0.0, out=error)
        var = error * error
        return mean, var, var

    def predict_observation_var(self, Z: Any) -> np.ndarray:
        """``pi / 2`` times the squared predicted absolute error."""
        return (math.pi / 2.0) * self.predict_mean_var(Z)[1]

    def _content(self) -> dict[str, Any]:
        return {
            "mean_model": self.mean_model_.to_dict(),
            "error_model": self.error_model_.to_dict(),
        }

    @classmethod
    def _from_content(cls, content: dict[str, Any], source: str, fail: Fail) -> GPErrorModel:
        mean_model = read_gp(content["mean_model"], "content.mean_model", source)
        error_model = read_gp(content["error_model"], "content.error_model", source)
        if error_model.n_features != mean_model.n_features:
            raise fail("content.error_model must have the mean model's number of features")
        return cls(mean_model, error_model)


#: The registry entry (declared in :data:`uamcts.models.registry.MODELS`).
MODEL_SPEC = GPErrorModel.model_spec(
    "gp-error",
    "the GP's mean; MDE: a second GP's prediction of its absolute error, learned "
    "from 5-fold residuals",
)
