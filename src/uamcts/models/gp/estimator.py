"""The GP as a scikit-learn estimator: :class:`GPModel` fits, predicts and saves.

Fitting runs scikit-learn's :class:`~sklearn.gaussian_process.GaussianProcessRegressor`
for the hyperparameters only; prediction uses the numpy predictor of
:mod:`uamcts.models.gp.predictor`, and the MDEs come from
:class:`~uamcts.models.protocol.VarianceMDEMixin`. The model, its choices and its file
format are described in ``docs/model.md``.
"""

from __future__ import annotations

import logging
import os
import re
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Final

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.exceptions import NotFittedError
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import Kernel, WhiteKernel

from uamcts._validation import check_array
from uamcts.models.fileformat import read_document, write_document
from uamcts.models.gp.io import gp_from_document, gp_to_document
from uamcts.models.gp.predictor import SharedInputPredictor, _Predictor
from uamcts.models.gp.settings import (
    _SETTING_NAMES,
    JITTER,
    GPHyperparameters,
    _check_bool,
    _extract_hyperparameters,
    _latent_kernel,
    _Settings,
)
from uamcts.models.protocol import VarianceMDEMixin

__all__ = ["GPModel", "shared_input_predictor"]

# Named, not ``__name__``: the fit's warnings go to the logger ``uamcts.models.gp``.
logger = logging.getLogger("uamcts.models.gp")

_CONSTANT_EPS: Final[float] = 10.0 * float(np.finfo(np.float64).eps)


def _scale_of(values: np.ndarray) -> np.ndarray:
    """Standard deviation along axis 0, with (near-)constant columns mapped to 1."""
    std = np.std(values, axis=0)
    return np.where(std < _CONSTANT_EPS, 1.0, std)


def explain_fit_warnings(fit_warnings: list[str]) -> str:
    """One line on a fit's warnings: which hyperparameters ended at a bound of their
    search range and whether that matters (the warnings themselves: ``fit_warnings_``)."""
    at_bound = re.findall(
        r"parameter (\S+) is close to the specified (lower|upper) bound", " ".join(fit_warnings)
    )
    other = [w for w in fit_warnings if "is close to the specified" not in w]
    parts = []
    if at_bound:
        names = ", ".join(f"{p.rsplit('__', 1)[-1]} at its {side} bound" for p, side in at_bound)
        parts.append(
            f"{len(at_bound)} hyperparameter(s) ended at a bound of the search range ({names}): "
            "the data do not determine them (common with few points); the fit is the "
            "likelihood's best within the bounds"
        )
    if other:
        first = " ".join(str(other[0]).split()[:25])  # one line, however long the message
        parts.append(f"{len(other)} other warning(s), see fit_warnings_: {first}")
    return "; ".join(parts)


class GPModel(VarianceMDEMixin, RegressorMixin, BaseEstimator):
    """GP regression with the paper's kernel, DotProduct + RationalQuadratic (Sec. V-C).

    Implements :class:`uamcts.models.protocol.UncertainRegressor`: the MDE is the
    predictive variance of eq. (6) or one of its named transforms
    (:mod:`uamcts.models.mde`). Values are in the target's unit; noise variances
    in its square. The pouring task fits it on ``(level, alpha, d)``.

    Parameters
    ----------
    kernel : {"dotproduct+rq", "c*dotproduct+c*rq"}, default "dotproduct+rq"
        The paper's kernel, or the same with a fitted constant amplitude per term.
    noise : {"white", "fixed", "none"}, default "white"
        ``"white"``: add a WhiteKernel whose variance is fitted by maximum
        marginal likelihood, starting at ``noise_level`` within ``noise_bounds``.
        ``"fixed"``: a known noise variance ``noise_level``. ``"none"``: only a
        ``1e-10`` jitter (the paper's kernel with scikit-learn's defaults); the
        GP then interpolates the noisy data.
    noise_level : float > 0, default 1.0
        Noise variance (1.0: the pouring camera's accuracy); the starting value for
        ``"white"``, the value for ``"fixed"``.
    noise_bounds : pair of floats, default (1e-2, 1e4)
        Bounds of the fitted noise variance for ``"white"``. The floor (a tenth
        of the pouring camera's accuracy as a standard deviation) stops the
        optimizer from declaring 5-10 noisy points noise-free, which would also
        make ``K`` ill-conditioned.
    normalize_y : bool, default True
        Standardise the target before fitting (prior mean = data mean).
    n_restarts_optimizer : int in [0, 1000], default 5
        Extra optimizer runs from log-uniform random starts within the bounds.
    random_state : int in [0, 2**32 - 1], default 0
        Seed of the restarts, so that a fit is reproducible.
    scale_features : bool, default True
        Standardise each input column (mean 0, std 1) inside the model.
    include_noise : bool, default False
        Add the noise variance to the predictive variance (variance of a new
        measurement) instead of the latent function's (epistemic) variance.

    Attributes (after :meth:`fit` or :meth:`load`)
    ----------------------------------------------
    hyperparameters_ : GPHyperparameters
    kernel_ : sklearn Kernel with the fitted values (noise as a WhiteKernel unless noise="none")
    noise_variance_ : float, noise variance in the target's unit squared (0 for noise="none")
    log_marginal_likelihood_value_ : float
    fit_warnings_ : list[str], warnings raised while fitting (also logged)
    X_train_, y_train_, x_mean_, x_scale_, y_mean_, y_scale_
    """

    def __init__(
        self,
        kernel: str = "dotproduct+rq",
        noise: str = "white",
        noise_level: float = 1.0,
        noise_bounds: tuple[float, float] = (1e-2, 1e4),
        normalize_y: bool = True,
        n_restarts_optimizer: int = 5,
        random_state: int = 0,
        scale_features: bool = True,
        include_noise: bool = False,
    ) -> None:
        self.kernel = kernel
        self.noise = noise
        self.noise_level = noise_level
        self.noise_bounds = noise_bounds
        self.normalize_y = normalize_y
        self.n_restarts_optimizer = n_restarts_optimizer
        self.random_state = random_state
        self.scale_features = scale_features
        self.include_noise = include_noise
        self._settings()  # fail early; fit validates again (set_params may change them)

    # ---------------------------------------------------------------- helpers

    def _settings(self) -> _Settings:
        return _Settings(**{name: getattr(self, name) for name in _SETTING_NAMES})

    def _fitted_predictor(self) -> _Predictor:
        predictor: _Predictor | None = getattr(self, "_predictor", None)
        if predictor is None:
            raise NotFittedError(
                "This GPModel is not fitted yet; call fit(X, y) or GPModel.load(path) first."
            )
        return predictor

    def __sklearn_is_fitted__(self) -> bool:
        return getattr(self, "_predictor", None) is not None

    @staticmethod
    def _diag_noise(s: _Settings, hp: GPHyperparameters, y_scale: float) -> float:
        if s.noise == "white":
            return hp.white_noise
        if s.noise == "fixed":
            return s.noise_level / y_scale**2
        return 0.0

    def _install(
        self,
        s: _Settings,
        X: np.ndarray,
        y: np.ndarray,
        x_mean: np.ndarray,
        x_scale: np.ndarray,
        y_mean: float,
        y_scale: float,
        hp: GPHyperparameters,
        fit_warnings: list[str],
    ) -> None:
        """Set the fitted state and build the predictor (no optimisation)."""
        predictor = _Predictor(
            X, y, x_mean, x_scale, y_mean, y_scale, hp, self._diag_noise(s, hp, y_scale),
            s.include_noise,
        )  # fmt: skip
        self._fitted_settings = s
        self.X_train_ = X
        self.y_train_ = y
        self.x_mean_ = x_mean
        self.x_scale_ = x_scale
        self.y_mean_ = y_mean
        self.y_scale_ = y_scale
        self.hyperparameters_ = hp
        self.fit_warnings_ = fit_warnings
        self.n_features_in_ = int(X.shape[1])
        self.noise_variance_ = predictor.noise_out
        self.log_marginal_likelihood_value_ = predictor.lml
        self.kernel_ = self._sklearn_kernel(include_noise=True)
        self._predictor = predictor

    def _sklearn_kernel(self, include_noise: bool) -> Kernel:
        s = self._fitted_settings
        kernel = _latent_kernel(s.kernel, self.hyperparameters_)
        if include_noise and s.noise != "none":
            noise = self._diag_noise(s, self.hyperparameters_, self.y_scale_)
            kernel = kernel + WhiteKernel(noise_level=noise)
        return kernel

    # -------------------------------------------------------------------- fit

    def fit(self, X: Any, y: Any) -> GPModel:
        """Fit the hyperparameters by maximum marginal likelihood and build the predictor.

        ``X`` has shape ``(n, n_features)`` with ``n >= 2`` and ``y`` shape ``(n,)``;
        all values must be finite. Warnings raised by the fit
        (for example scikit-learn's ConvergenceWarning when the optimizer stops
        early or a hyperparameter ends at a bound) are stored in
        ``fit_warnings_`` and logged at WARNING level on ``uamcts.models.gp``.
        """
        s = self._settings()
        X_arr = check_array("X", X, ndim=2)
        n, d = X_arr.shape
        if n < 2:
            raise ValueError(f"X must have at least 2 rows (samples), got {n}")
        if d < 1:
            raise ValueError(f"X must have at least 1 column (feature), got shape {X_arr.shape}")
        y_arr = check_array("y", y, shape=(n,))
        X_arr = X_arr.copy()
        y_arr = y_arr.copy()

        if s.scale_features:
            x_mean = np.mean(X_arr, axis=0)
            x_scale = _scale_of(X_arr)
        else:
            x_mean = np.zeros(d)
            x_scale = np.ones(d)
        if s.normalize_y:
            y_mean = float(np.mean(y_arr))
            y_scale = float(_scale_of(y_arr))
        else:
            y_mean, y_scale = 0.0, 1.0
        y_var = y_scale**2

        kernel = _latent_kernel(s.kernel, None)
        alpha = JITTER
        if s.noise == "white":
            low, high = s.noise_bounds
            kernel = kernel + WhiteKernel(
                noise_level=s.noise_level / y_var, noise_level_bounds=(low / y_var, high / y_var)
            )
        elif s.noise == "fixed":
            alpha = s.noise_level / y_var + JITTER
        gpr = GaussianProcessRegressor(
            kernel=kernel,
            alpha=alpha,
            optimizer="fmin_l_bfgs_b",
            n_restarts_optimizer=s.n_restarts_optimizer,
            normalize_y=s.normalize_y,
            copy_X_train=True,
            random_state=s.random_state,
        )
        xs = (X_arr - x_mean) / x_scale
        failure: np.linalg.LinAlgError | None = None
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                gpr.fit(xs, y_arr)
            except np.linalg.LinAlgError as exc:
                failure = exc
        fit_warnings: list[str] = []
        for w in caught:
            text = f"{w.category.__name__}: {w.message}"
            if text not in fit_warnings:
                fit_warnings.append(text)
        if fit_warnings:
            logger.warning("GPModel.fit on %d rows: %s", n, explain_fit_warnings(fit_warnings))
        if failure is not None:
            raise ValueError(
                f"GP fit failed: the kernel matrix is not positive definite ({failure}); "
                "duplicate or near-duplicate rows in X need a noise term "
                "(noise='white' or noise='fixed')"
            ) from failure
        hp = _extract_hyperparameters(gpr.kernel_, s.kernel)
        try:
            self._install(s, X_arr, y_arr, x_mean, x_scale, y_mean, y_scale, hp, fit_warnings)
        except np.linalg.LinAlgError as exc:
            raise ValueError(
                f"GP fit failed: the fitted kernel matrix is not positive definite ({exc})"
            ) from exc
        logger.info(
            "GPModel fitted on %d rows: %s, noise variance %.4g, log-ML %.4g",
            n,
            ", ".join(f"{k}={v:.4g}" for k, v in hp.to_json(s.kernel, s.noise).items()),
            self.noise_variance_,
            self.log_marginal_likelihood_value_,
        )
        return self

    # ---------------------------------------------------------------- predict

    @property
    def n_features(self) -> int:
        """Number of columns of a feature row."""
        return self._fitted_predictor().n_features

    def _check_Z(self, Z: Any, predictor: _Predictor) -> np.ndarray:
        Z_arr = check_array("Z", Z, ndim=2)
        if Z_arr.shape[1] != predictor.n_features:
            raise ValueError(
                f"Z must have shape (any, {predictor.n_features}) to match the training "
                f"features, got {Z_arr.shape}"
            )
        return Z_arr

    def predict_mean_var_prior(
        self, Z: Any, *, check_input: bool = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the predictive mean, variance and prior variance ``k(z, z)``.

        Each has shape ``(n,)`` for ``Z`` of shape ``(n, n_features)``. The variance
        is the latent (epistemic) one unless ``include_noise=True`` and equals
        scikit-learn's of :meth:`to_sklearn` (standard deviation squared, fed
        :meth:`transform`); it is clipped at 0 (as scikit-learn does) and never
        exceeds the prior variance. ``check_input=False`` skips the shape and
        finiteness checks for callers that guarantee a float64 ``(n, n_features)``
        array. :meth:`predict_mean_var` and :meth:`predict_mean_mde` are built on it.
        """
        predictor = self._fitted_predictor()
        Z_arr = self._check_Z(Z, predictor) if check_input else Z
        return predictor(Z_arr)

    def predict(self, Z: Any, return_std: bool = False) -> Any:
        """scikit-learn style prediction: the mean, or ``(mean, std)`` if ``return_std``."""
        mean, var = self.predict_mean_var(Z)
        if _check_bool("return_std", return_std):
            return mean, np.sqrt(var)
        return mean

    def transform(self, Z: Any) -> np.ndarray:
        """Return ``Z`` in the model's scaled feature space, ``(Z - x_mean_) / x_scale_``."""
        predictor = self._fitted_predictor()
        return predictor.transform(self._check_Z(Z, predictor))

    def to_sklearn(self, include_noise: bool | None = None) -> GaussianProcessRegressor:
        """Return an equivalent fitted scikit-learn regressor, built without optimisation.

        The regressor has the fitted kernel with fixed values, ``optimizer=None``
        and is fitted on ``(transform(X_train_), y_train_)``; feed it
        ``transform(Z)``. With ``include_noise=False`` (default: the model's setting)
        the noise goes into ``alpha`` so that its ``predict(..., return_std=True)``
        gives the latent standard deviation; with ``True`` it is a WhiteKernel term
        and the standard deviation includes the noise.
        """
        predictor = self._fitted_predictor()
        s = self._fitted_settings
        with_noise = s.include_noise if include_noise is None else _check_bool(
            "include_noise", include_noise
        )  # fmt: skip
        kernel = self._sklearn_kernel(include_noise=with_noise)
        alpha = JITTER
        if not with_noise:
            alpha = self._diag_noise(s, self.hyperparameters_, self.y_scale_) + JITTER
        gpr = GaussianProcessRegressor(
            kernel=kernel,
            alpha=alpha,
            optimizer=None,
            normalize_y=s.normalize_y,
            random_state=s.random_state,
        )
        gpr.fit(predictor.transform(self.X_train_), self.y_train_)
        return gpr

    # -------------------------------------------------------------- save/load

    def to_dict(self) -> dict[str, Any]:
        """Return the JSON document that :meth:`save` writes (see ``docs/model.md``)."""
        return gp_to_document(self)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the fitted model to ``path`` as JSON (no pickle) and return the path.

        The file is written atomically (:func:`uamcts.models.fileformat.write_document`);
        a folder that does not exist raises :class:`ModelFileError`.
        """
        return write_document(path, self.to_dict())

    @classmethod
    def from_dict(cls, doc: Any, source: str = "<dict>") -> GPModel:
        """Rebuild a model from a :meth:`to_dict` document, with the checks of :meth:`load`
        (``source`` names the document in error messages)."""
        return gp_from_document(cls, doc, source)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> GPModel:
        """Read a model written by :meth:`save`; the predictor is rebuilt without optimising.

        Raises :class:`ModelFileError` (a :class:`ValueError`) naming the file if it is
        not a valid GP file (``docs/model.md``, "File format"); ``OSError`` (e.g. a
        missing file) propagates unchanged.
        """
        return gp_from_document(cls, read_document(path), path)


def shared_input_predictor(models: Sequence[GPModel]) -> SharedInputPredictor | None:
    """One callable predicting with every fitted GP of ``models`` at once, or ``None``
    when their training inputs (or scaling) differ. Fitted on the same features (one GP
    per output of a multi-output model), the query rows' distances and products are
    computed once: ``f(Z)`` gives means, variances and prior variances ``(B, k)``, column
    ``j`` bit-identical to ``models[j].predict_mean_var_prior(Z, check_input=False)``.
    ``Z`` must be a float64 ``(B, n_features)`` array (no checks). It captures the
    models' fits: refitting one afterwards does not update it."""
    predictors = [m._fitted_predictor() for m in models]
    if not predictors or not all(predictors[0].same_inputs(p) for p in predictors):
        return None
    return SharedInputPredictor(predictors)
