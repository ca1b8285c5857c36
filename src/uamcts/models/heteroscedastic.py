"""A GP whose variance includes a noise that grows with the predicted step, registered as
``"gp-hetero"``: the latent (epistemic) variance plus an aleatoric variance fitted on
out-of-fold squared residuals.

For a dynamics model whose first feature is the current value of the target
(``x_{k+1} = f(x_k, u_k)``), the noise is a function of the predicted step
``|mean - x_k|``. See ``docs/model.md``, "Other models and their MDEs".
"""

from __future__ import annotations

from typing import Any, Final

import numpy as np
from scipy.optimize import nnls

from uamcts.models._support import (
    MIN_ROWS_CV,
    DocumentModel,
    check_rows,
    fit_gp_out_of_fold,
    json_int,
    read_gp,
)
from uamcts.models.fileformat import Fail, json_array
from uamcts.models.gp import GPModel

__all__ = ["HeteroscedasticGP"]

STATE_COLUMN: Final[int] = 0
"""The feature holding the target's current value (the registered model's choice)."""


def _noise_design(step: np.ndarray) -> np.ndarray:
    return np.column_stack([np.ones_like(step), step, step * step])


class HeteroscedasticGP(DocumentModel):
    """A GP (:class:`~uamcts.models.gp.GPModel`, default settings) whose variance adds a
    noise variance ``c0 + c1 s + c2 s^2`` of the predicted step ``s = |mean -
    z[state_column]|``.

    The coefficients are non-negative least squares (:func:`scipy.optimize.nnls`) of the
    squared out-of-fold residuals ``(y_i - m_{-i}(z_i))^2`` on ``(1, s_i, s_i^2)`` with
    ``s_i = |m_{-i}(z_i) - z_i[state_column]|`` (5-fold; a residual also holds the fold
    GP's own error, so the fit is an upper reading of the noise). The variance is the
    latent variance plus the noise; the prior variance of ``"normalized"`` is the GP's
    prior variance plus the same noise. It is also the variance of a new measurement.
    """

    FORMAT = "uamcts.models.heteroscedastic.HeteroscedasticGP"
    MIN_ROWS = MIN_ROWS_CV
    CONTENT_KEYS = ("gp", "noise_coefficients", "state_column")

    def __init__(self, gp: GPModel, noise_coefficients: Any, state_column: int) -> None:
        self.gp_ = gp
        self.noise_coefficients_ = np.asarray(noise_coefficients, dtype=np.float64)
        self.state_column_ = int(state_column)
        self.fit_warnings_ = list(gp.fit_warnings_)
        self._n_features = gp.n_features
        self._predictor = gp._fitted_predictor()
        self._c0, self._c1, self._c2 = (float(c) for c in self.noise_coefficients_)

    @classmethod
    def fit(
        cls, X: Any, y: Any, seed: int = 0, state_column: int = STATE_COLUMN
    ) -> HeteroscedasticGP:
        """Fit the GP on ``(X, y)`` and the noise on its out-of-fold residuals (folds and
        restarts drawn from ``seed``)."""
        X_arr, y_arr, gp, oof, _ = fit_gp_out_of_fold("gp-hetero", X, y, seed)
        if not 0 <= state_column < X_arr.shape[1]:
            raise ValueError(
                f"state_column must be a column of X, 0 to {X_arr.shape[1] - 1}, got {state_column}"
            )
        step = np.abs(oof - X_arr[:, state_column])
        coefficients, _ = nnls(_noise_design(step), (y_arr - oof) ** 2)
        return cls(gp, coefficients, state_column)

    def noise_variance(self, step: np.ndarray) -> np.ndarray:
        """The noise variance at predicted steps ``step``."""
        out: np.ndarray = self._c0 + step * (self._c1 + self._c2 * step)
        return out

    def predict_mean_var_prior(
        self, Z: Any, *, check_input: bool = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The GP's mean, latent variance plus noise, prior variance plus noise, ``(n,)``."""
        Z_arr = check_rows(Z, self._n_features) if check_input else Z
        mean, var, prior = self._predictor(Z_arr)
        noise = self.noise_variance(np.abs(mean - Z_arr[:, self.state_column_]))
        var += noise
        prior += noise
        return mean, var, prior

    def predict_observation_var(self, Z: Any) -> np.ndarray:
        """The variance of a new measurement: the variance (it holds the noise)."""
        return self.predict_mean_var(Z)[1]

    def _content(self) -> dict[str, Any]:
        return {
            "gp": self.gp_.to_dict(),
            "noise_coefficients": [float(c) for c in self.noise_coefficients_],
            "state_column": self.state_column_,
        }

    @classmethod
    def _from_content(cls, content: dict[str, Any], source: str, fail: Fail) -> HeteroscedasticGP:
        gp = read_gp(content["gp"], "content.gp", source)
        c = json_array(content["noise_coefficients"], "content.noise_coefficients", 1, fail)
        if c.shape != (3,) or np.any(c < 0.0):
            raise fail(f"content.noise_coefficients must be 3 numbers >= 0, got {c.tolist()}")
        column = json_int(
            content["state_column"], "content.state_column", fail, low=0, high=gp.n_features - 1
        )
        return cls(gp, c, column)


#: The registry entry (declared in :data:`uamcts.models.registry.MODELS`).
MODEL_SPEC = HeteroscedasticGP.model_spec(
    "gp-hetero",
    "the GP; MDE: its latent variance plus a noise variance that grows with the "
    "predicted step (first feature to target), fitted on 5-fold residuals",
)
