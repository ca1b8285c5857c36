"""A model's predictive variance made into a calibrated distribution of the next value.

:func:`fit_calibrated` fits a registered model and refits it without each training row
in turn (leave-one-out, through the model's own :attr:`ModelSpec.fit` and seed); the
left-out rows' residuals, standardised by the refitted models' predicted standard
deviations, fix the scale of a normal around the model's mean (``asymmetric=True``: the
two scales of a two-piece normal).
:class:`CalibratedModel` is the result: a model of the protocol whose variance is the
calibrated one, with :meth:`~CalibratedModel.cdf`, :meth:`~CalibratedModel.sf` and
:meth:`~CalibratedModel.interval`; the distribution's arithmetic on arrays is
:mod:`uamcts._two_piece`.
Formulas and what few rows allow: ``docs/model.md``, "Calibrated predictive distributions".
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, Final

import numpy as np

from uamcts._two_piece import two_piece_cdf, two_piece_moments, two_piece_ppf, two_piece_sf
from uamcts._validation import check_array, check_real
from uamcts.models._support import DocumentModel, check_rows, check_seed
from uamcts.models.fileformat import Fail, json_array, json_real
from uamcts.models.protocol import MeanVarianceRegressor
from uamcts.models.registry import ModelSpec, get_model_spec, model_from_dict

__all__ = [
    "PRIOR_RESIDUALS",
    "VAR_FLOOR",
    "CalibratedModel",
    "fit_calibrated",
    "loo_residuals",
    "observation_variance",
    "predictive_variance",
    "two_piece_scales",
]

PRIOR_RESIDUALS: Final[float] = 2.0
"""Pseudo-residuals of the scale fit (:func:`two_piece_scales`): two of size 1 for the
overall scale, the model's own standard deviation as the prior guess, and one on each
side of the mean, at the residuals' mean square, for the asymmetry (``docs/model.md``)."""

VAR_FLOOR: Final[float] = 1e-12
"""Smallest predictive variance a standardisation or a prediction uses (a variance of 0
would make a residual infinite or a distribution a point)."""


# ------------------------------------------------------------ the base variance


def observation_variance(model: Any, Z: np.ndarray) -> np.ndarray | None:
    """The variance of a new measurement where the model is probabilistic: its own
    ``predict_observation_var(Z)`` if it has one, else its predictive variance plus its
    fitted constant noise ``noise_variance_`` (the GP, whose variance is the latent
    function's); ``None`` for other models."""
    own = getattr(model, "predict_observation_var", None)
    if own is not None:
        return np.asarray(own(Z), dtype=float)
    noise = getattr(model, "noise_variance_", None)
    if noise is None:
        return None
    return np.asarray(model.predict_mean_var(Z)[1] + float(noise), dtype=float)


def predictive_variance(model: Any, Z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The model's mean and the variance a calibration scales: that of a new measurement
    (:func:`observation_variance`) where the model has one, else its predictive variance
    (a model without a noise model, whose scale then absorbs the noise); floored at
    :data:`VAR_FLOOR`. ``Z`` must be a checked float64 array."""
    mean, var = model.predict_mean_var(Z, check_input=False)
    own = getattr(model, "predict_observation_var", None)
    noise = getattr(model, "noise_variance_", None)
    if own is not None:
        var = np.asarray(own(Z), dtype=float)
    elif noise is not None:
        var = var + float(noise)
    return np.asarray(mean, dtype=float), np.maximum(var, VAR_FLOOR)


# ---------------------------------------------------- the two-piece normal


def two_piece_scales(
    z: Any, *, asymmetric: bool = False, prior_residuals: float = PRIOR_RESIDUALS
) -> tuple[float, float]:
    """The scales ``(s_below, s_above)`` of standardised residuals ``z`` (``n`` of them,
    ``k = prior_residuals``; ``docs/model.md``).

    Their second moment about 0 is ``s^2 = (k + sum z^2) / (n + k - 2)``: the posterior
    predictive variance of a new residual after ``k`` pseudo-residuals of size 1 (the
    model's own standard deviation as the prior guess). ``asymmetric=False``: both are
    ``s``. Else their ratio is the two-piece normal's maximum-likelihood ratio
    ``s_above / s_below = (A / B)^(1/3)``, ``A`` and ``B`` the sums of ``z^2`` above and
    below 0, each with ``k / 2`` pseudo-residuals of the mean ``z^2`` (a pull toward
    symmetry), and their level gives the two-piece normal the second moment ``s^2``."""
    z_arr = check_array("z", z, ndim=1)
    if z_arr.size < 2:
        raise ValueError(f"z must hold at least 2 residuals, got {z_arr.size}")
    prior = check_real("prior_residuals", prior_residuals, low=0.0, high=1e6, low_open=True)
    square = np.square(z_arr)
    total = float(np.sum(square))
    s = math.sqrt((prior + total) / (z_arr.size + prior - 2.0))
    if not _check_flag("asymmetric", asymmetric) or total == 0.0:
        return s, s
    pseudo = 0.5 * prior * total / z_arr.size
    below = pseudo + float(np.sum(square[z_arr < 0.0]))
    above = pseudo + float(np.sum(square[z_arr > 0.0]))
    ratio = (above / below) ** (1.0 / 3.0)
    # (s_b^3 + s_a^3) / (s_b + s_a), the second moment about the mode, is s^2.
    s_below = s * math.sqrt((1.0 + ratio) / (1.0 + ratio**3))
    return s_below, ratio * s_below


def _check_flag(name: str, value: Any) -> bool:
    if not isinstance(value, bool | np.bool_):
        raise TypeError(f"{name} must be True or False, got {value!r}")
    return bool(value)


# --------------------------------------------------------- leave-one-out


def _fitted_spec(model: Any) -> ModelSpec:
    if isinstance(model, ModelSpec):
        spec = model
    elif isinstance(model, str):
        spec = get_model_spec(model)
    else:
        raise TypeError(f"model must be a registered model name or a ModelSpec, got {model!r}")
    if spec.fit is None:
        raise ValueError(
            f"model {spec.name!r} is not fitted from data, so it has no leave-one-out "
            "residuals to calibrate on"
        )
    return spec


def loo_residuals(model: str | ModelSpec, X: Any, y: Any, *, seed: int = 0) -> np.ndarray:
    """The standardised leave-one-out residuals of the model ``model`` (a registered name
    or a spec) on ``(X, y)``: ``z_i = (y_i - m_{-i}(x_i)) / sd_{-i}(x_i)``, the model
    refitted by its spec's ``fit`` with the seed ``seed`` on every row but ``i``,
    ``sd_{-i}^2`` its :func:`predictive_variance` at row ``i``."""
    spec = _fitted_spec(model)
    seed = check_seed(seed)
    X_arr = check_array("X", X, ndim=2)
    n = X_arr.shape[0]
    y_arr = check_array("y", y, shape=(n,))
    need = max(spec.min_rows, 2) + 1
    if n < need:
        raise ValueError(
            f"calibrating model {spec.name!r} needs at least {need} rows of data (it is "
            f"refitted without each row in turn and fits on at least {need - 1}), got {n}"
        )
    assert spec.fit is not None
    z = np.empty(n)
    rows = np.arange(n)
    for i in range(n):
        keep = rows != i
        refit = spec.fit(X_arr[keep], y_arr[keep], seed)
        mean, var = predictive_variance(refit, np.ascontiguousarray(X_arr[i : i + 1]))
        z[i] = (y_arr[i] - mean[0]) / math.sqrt(float(var[0]))
    return z


def fit_calibrated(
    model: str | ModelSpec,
    X: Any,
    y: Any,
    *,
    seed: int = 0,
    asymmetric: bool = False,
    prior_residuals: float = PRIOR_RESIDUALS,
) -> CalibratedModel:
    """The model ``model`` fitted on ``(X, y)`` with the seed ``seed`` and calibrated on
    its :func:`loo_residuals` (``n`` more fits; refused with fewer rows than the model's
    ``min_rows`` plus one). The options are checked before anything is fitted."""
    spec = _fitted_spec(model)
    two_piece_scales([0.0, 0.0], asymmetric=asymmetric, prior_residuals=prior_residuals)
    z = loo_residuals(spec, X, y, seed=seed)
    assert spec.fit is not None
    base = spec.fit(np.asarray(X, dtype=float), np.asarray(y, dtype=float), check_seed(seed))
    return CalibratedModel(base, z, asymmetric=asymmetric, prior_residuals=prior_residuals)


# ---------------------------------------------------------------- the model


class CalibratedModel(DocumentModel):
    """A model of the protocol whose next value is a two-piece normal: mode the model's
    mean ``m(z)``, standard deviations ``sd_below = s_below sigma(z)`` below the mode and
    ``sd_above = s_above sigma(z)`` above it, ``sigma^2`` the model's
    :func:`predictive_variance` and ``(s_below, s_above)`` the :func:`two_piece_scales`
    of standardised residuals the model did not see (:func:`fit_calibrated`: its
    leave-one-out ones); one scale, a normal, unless ``asymmetric``.

    ``predict_mean_var_prior`` gives the distribution's mean and variance
    (:func:`two_piece_moments`; the variance in place of a prior variance, so the MDEs
    are ``"variance"`` and ``"std"``), so a planner can use it as any model; the
    distribution itself is :meth:`predict_dist`, :meth:`cdf`, :meth:`sf` and
    :meth:`interval`. ``s_above`` is the scale of the model's under-predictions (the
    value ends above the mean), ``s_below`` of its over-predictions.
    """

    mde_kinds: ClassVar[tuple[str, ...]] = ("variance", "std")
    FORMAT = "uamcts.models.calibrated.CalibratedModel"
    CONTENT_KEYS = ("model", "residuals", "asymmetric", "prior_residuals")

    def __init__(
        self,
        model: Any,
        residuals: Any,
        *,
        asymmetric: bool = False,
        prior_residuals: float = PRIOR_RESIDUALS,
    ) -> None:
        if not isinstance(model, MeanVarianceRegressor):
            raise TypeError(
                "model must be a fitted model with n_features and predict_mean_var, got "
                f"{type(model).__name__}"
            )
        self.model_ = model
        self.residuals_ = check_array("residuals", residuals, ndim=1).copy()
        self.asymmetric = _check_flag("asymmetric", asymmetric)
        self.prior_residuals = check_real(
            "prior_residuals", prior_residuals, low=0.0, high=1e6, low_open=True
        )
        self.scale_below_, self.scale_above_ = two_piece_scales(
            self.residuals_, asymmetric=self.asymmetric, prior_residuals=self.prior_residuals
        )
        self.fit_warnings_ = list(getattr(model, "fit_warnings_", ()))
        self._n_features = int(model.n_features)

    @classmethod
    def fit(cls, X: Any, y: Any, seed: int = 0) -> Any:
        """Not this way: a calibration needs the model to refit, :func:`fit_calibrated`."""
        raise TypeError("CalibratedModel is fitted by fit_calibrated(model, X, y, seed=...)")

    def _rows(self, Z: Any) -> np.ndarray:
        return check_rows(Z, self._n_features)

    def predict_dist(
        self, Z: Any, *, check_input: bool = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(mode, sd_below, sd_above)`` of the distribution at each row, each ``(n,)``."""
        Z_arr = self._rows(Z) if check_input else Z
        mode, var = predictive_variance(self.model_, Z_arr)
        sigma = np.sqrt(var)
        return mode, self.scale_below_ * sigma, self.scale_above_ * sigma

    def predict_mean_var_prior(
        self, Z: Any, *, check_input: bool = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The distribution's mean and variance (twice), each ``(n,)``."""
        mean, var = two_piece_moments(*self.predict_dist(Z, check_input=check_input))
        return mean, var, var

    def predict_observation_var(self, Z: Any) -> np.ndarray:
        """The calibrated variance: it is that of a new measurement."""
        return self.predict_mean_var(Z)[1]

    def _dist_and_y(self, Z: Any, y: Any) -> tuple[np.ndarray, ...]:
        mode, below, above = self.predict_dist(Z)
        y_arr = check_array("y", y, finite=False)
        n = mode.shape[0]
        if np.isnan(y_arr).any():
            raise ValueError("y must not contain NaN")
        if y_arr.ndim == 0:
            return y_arr, mode, below, above
        if y_arr.ndim > 2 or y_arr.shape[0] != n:
            raise ValueError(
                f"y must be a number or have shape ({n},) or ({n}, k) for the {n} rows of Z, "
                f"got shape {y_arr.shape}"
            )
        if y_arr.ndim == 2:
            return y_arr, mode[:, None], below[:, None], above[:, None]
        return y_arr, mode, below, above

    def cdf(self, Z: Any, y: Any) -> np.ndarray:
        """``P(next value <= y)`` at each row of ``Z``; ``y`` a number, ``(n,)`` or
        ``(n, k)`` (``k`` values per row); the result has the shape of ``y`` broadcast
        to the rows."""
        return two_piece_cdf(*self._dist_and_y(Z, y))

    def sf(self, Z: Any, y: Any) -> np.ndarray:
        """``P(next value > y)``, as :meth:`cdf`."""
        return two_piece_sf(*self._dist_and_y(Z, y))

    def interval(self, Z: Any, level: float) -> tuple[np.ndarray, np.ndarray]:
        """The central interval ``(lo, hi)`` holding the next value with probability
        ``level`` in (0, 1), ``(1 - level) / 2`` of it below ``lo`` and as much above
        ``hi``; each ``(n,)``."""
        level = check_real("level", level, low=0.0, high=1.0, low_open=True, high_open=True)
        mode, below, above = self.predict_dist(Z)
        tail = 0.5 * (1.0 - level)
        return (
            two_piece_ppf(tail, mode, below, above),
            two_piece_ppf(1.0 - tail, mode, below, above),
        )

    def _content(self) -> dict[str, Any]:
        to_dict = getattr(self.model_, "to_dict", None)
        if to_dict is None:
            raise TypeError(f"the calibrated {type(self.model_).__name__} cannot be saved")
        return {
            "model": to_dict(),
            "residuals": [float(v) for v in self.residuals_],
            "asymmetric": self.asymmetric,
            "prior_residuals": self.prior_residuals,
        }

    @classmethod
    def _from_content(cls, content: dict[str, Any], source: str, fail: Fail) -> CalibratedModel:
        model = model_from_dict(content["model"], f"{source}, content.model")
        z = json_array(content["residuals"], "content.residuals", 1, fail)
        if z.size < 2:
            raise fail(f"content.residuals must hold at least 2 numbers, got {z.size}")
        flag = content["asymmetric"]
        if not isinstance(flag, bool):
            raise fail(f"content.asymmetric must be true or false, got {flag!r}")
        prior = json_real(
            content["prior_residuals"], "content.prior_residuals", fail, positive=True
        )
        try:
            return cls(model, z, asymmetric=flag, prior_residuals=prior)
        except (TypeError, ValueError) as exc:
            raise fail(str(exc)) from exc
