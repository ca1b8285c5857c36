"""Gaussian-process model of the pouring dynamics and its model deviation estimate.

The paper (Sec. IV-B, "Modeling uncertainty", and Sec. V-C, "Pouring modeling")
models the dynamics ``x_{k+1} = f(x_k, u_k)`` (Sec. III) with Gaussian-process
regression (GPR) on feature rows ``z_k = (x_k, alpha_k, d_k)`` -- the level of
the receiving container in % of its maximum, the tool rotation in rad and the
pouring duration in s -- with the kernel DotProduct + RationalQuadratic, and
uses the GP predictive variance as the model deviation estimate (MDE) of
Alg. 2 and Alg. 3.

For new rows ``z'`` the joint Gaussian of eq. (6) gives, with
``K = k(z, z) + sigma_n^2 I`` and ``k_* = k(z, z')``, the posterior

    mean(z') = k_*^T K^{-1} y,          var(z') = k(z', z') - k_*^T K^{-1} k_*

(Rasmussen & Williams, *Gaussian Processes for Machine Learning*, Alg. 2.1).
:class:`GPModel` fits the hyperparameters with scikit-learn's
:class:`~sklearn.gaussian_process.GaussianProcessRegressor` and evaluates the
posterior with its own batched numpy predictor (the planners' hot path), built
from the Cholesky factor ``L`` of ``K``, ``alpha = K^{-1} y`` and ``L^{-1}``, all
computed once at fit (or load) time.

Choices the paper leaves open (see ``docs/model.md``):

* **Noise.** Default ``noise="white"``: a :class:`WhiteKernel` whose level is
  fitted by maximum marginal likelihood. The plant's data are noisy (about 1 %
  level measurement noise plus pour-to-pour variability); without a noise term
  the GP interpolates the noise exactly -- the mean chases it and the variance
  collapses to zero at every training row, so the MDE would call noisy regions
  certain. ``noise="fixed"`` uses a known noise variance and
  ``noise="none"`` the literal paper kernel with only a ``1e-10`` jitter.
* **Which variance.** The MDE estimates the model mismatch
  ``||f - f_hat||^2`` (Sec. III), the *epistemic* part, so by default the
  variance is that of the latent function (noise excluded, ``include_noise=False``);
  this is also what the paper's noise-free kernel reports. ``include_noise=True``
  adds the fitted noise variance (the variance of a new *measurement*).
* **Amplitudes.** Default ``kernel="dotproduct+rq"`` as in the paper: with a
  normalised target the unit amplitudes are already on the right scale, and two
  extra hyperparameters are poorly identified by 5-40 points.
  ``kernel="c*dotproduct+c*rq"`` adds a :class:`ConstantKernel` amplitude to each term.
* **Scaling.** Inputs are standardised (``scale_features=True``) so that the
  single, isotropic length scale of the RationalQuadratic kernel sees features
  of comparable spread (level 0-100 %, angle ~1 rad, time ~1 s); the target is
  standardised (``normalize_y=True``) so that the GP prior mean is the data
  mean and unit amplitudes fit. Predictions are returned in % level.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np
from scipy.linalg import cho_solve, cholesky, solve_triangular
from scipy.spatial.distance import cdist, pdist, squareform
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.exceptions import NotFittedError
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import (
    ConstantKernel,
    DotProduct,
    Kernel,
    RationalQuadratic,
    WhiteKernel,
)

from uamcts._validation import check_array, check_int, check_real

# The predictor's hot path calls the compiled routines behind ``cdist(..., "sqeuclidean")``
# and ``numpy.einsum`` directly when they are importable: the same arithmetic (they are
# what the public functions call) without the per-call argument handling, which costs
# more than the arithmetic for the few rows of a search step.
try:  # pragma: no cover - depends on the scipy version
    from scipy.spatial._distance_pybind import cdist_sqeuclidean as _sqdist
except ImportError:  # pragma: no cover

    def _sqdist(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        out: np.ndarray = cdist(a, b, "sqeuclidean")
        return out


try:  # pragma: no cover - depends on the numpy version
    from numpy._core.multiarray import c_einsum as _einsum
except ImportError:  # pragma: no cover
    _einsum = np.einsum

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "JITTER",
    "KERNELS",
    "MDE_NAMES",
    "MDE_UNITS",
    "NOISE_MODES",
    "GPHyperparameters",
    "GPModel",
    "ModelFileError",
    "check_mde_name",
    "mde_transform",
]

logger = logging.getLogger(__name__)

KERNELS: Final[tuple[str, ...]] = ("dotproduct+rq", "c*dotproduct+c*rq")
"""Kernel names: the paper's DotProduct + RationalQuadratic, and the same with amplitudes."""

NOISE_MODES: Final[tuple[str, ...]] = ("white", "fixed", "none")
"""Noise models: fitted WhiteKernel, known fixed variance, jitter only (paper-literal)."""

MDE_NAMES: Final[tuple[str, ...]] = ("variance", "std", "normalized")
"""Named transforms of the predictive variance into an MDE."""

MDE_UNITS: Final[Mapping[str, str]] = {
    "variance": "(% level)^2",
    "std": "% level",
    "normalized": "dimensionless, in [0, 1]",
}
"""Unit of each MDE transform for a target in % level."""

JITTER: Final[float] = 1e-10
"""Value added to the diagonal of the training kernel matrix (scikit-learn's default ``alpha``)."""

FORMAT_NAME: Final[str] = "uamcts.models.gp.GPModel"
FORMAT_VERSION: Final[int] = 1

_MAX_SEED: Final[int] = 2**32 - 1
_MAX_RESTARTS: Final[int] = 1000
_CONSTANT_EPS: Final[float] = 10.0 * float(np.finfo(np.float64).eps)


# --------------------------------------------------------------------------- MDE


def check_mde_name(mde: Any) -> str:
    """Return ``mde`` if it names a known MDE transform, else raise.

    Raises :class:`TypeError` for a non-string and :class:`ValueError` listing
    the allowed names for an unknown one.
    """
    if not isinstance(mde, str):
        raise TypeError(f"mde must be one of {_quoted(MDE_NAMES)}, got {mde!r}")
    if mde not in MDE_NAMES:
        raise ValueError(f"mde must be one of {_quoted(MDE_NAMES)}, got {mde!r}")
    return mde


def _mde_variance(var: np.ndarray, prior_var: np.ndarray) -> np.ndarray:
    return var


def _mde_std(var: np.ndarray, prior_var: np.ndarray) -> np.ndarray:
    return np.sqrt(var)


def _mde_normalized(var: np.ndarray, prior_var: np.ndarray) -> np.ndarray:
    return np.divide(var, prior_var)


_MDE_FUNCS: Final[Mapping[str, Callable[[np.ndarray, np.ndarray], np.ndarray]]] = {
    "variance": _mde_variance,
    "std": _mde_std,
    "normalized": _mde_normalized,
}


def mde_transform(name: str) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """Return the MDE transform ``(var, prior_var) -> mde`` called ``name``.

    * ``"variance"``: the predictive variance ``sigma^2(z)`` itself, the paper's
      MDE (Sec. IV-B), in (% level)^2.
    * ``"std"``: ``sigma(z) = sqrt(sigma^2(z))``, in % level.
    * ``"normalized"``: ``sigma^2(z) / k(z, z)``, the posterior variance divided
      by the prior variance at the same row (both in output units); dimensionless,
      in ``[0, 1]`` (0: the data pin the prediction down, 1: the data say nothing).

    ``var`` and ``prior_var`` are arrays of the same shape, as returned by
    :meth:`GPModel.predict_mean_var_prior`.
    """
    return _MDE_FUNCS[check_mde_name(name)]


# ------------------------------------------------------------------ file errors


class ModelFileError(ValueError):
    """A saved model file is malformed, of an unknown version, or fails its checksum."""

    def __init__(self, path: str | os.PathLike[str], problem: str) -> None:
        self.path = os.fspath(path)
        self.problem = problem
        super().__init__(f"cannot load GP model from {self.path!r}: {problem}")


# ------------------------------------------------------------------- settings


@dataclass(frozen=True)
class _Settings:
    kernel: str
    noise: str
    noise_level: float
    noise_bounds: tuple[float, float]
    normalize_y: bool
    n_restarts_optimizer: int
    random_state: int
    scale_features: bool
    include_noise: bool

    def to_json(self) -> dict[str, Any]:
        return {
            "kernel": self.kernel,
            "noise": self.noise,
            "noise_level": self.noise_level,
            "noise_bounds": [self.noise_bounds[0], self.noise_bounds[1]],
            "normalize_y": self.normalize_y,
            "n_restarts_optimizer": self.n_restarts_optimizer,
            "random_state": self.random_state,
            "scale_features": self.scale_features,
            "include_noise": self.include_noise,
        }


_SETTING_NAMES: Final[tuple[str, ...]] = (
    "kernel",
    "noise",
    "noise_level",
    "noise_bounds",
    "normalize_y",
    "n_restarts_optimizer",
    "random_state",
    "scale_features",
    "include_noise",
)


def _quoted(names: Sequence[str]) -> str:
    return ", ".join(repr(n) for n in names)


def _check_choice(name: str, value: Any, choices: Sequence[str]) -> str:
    if not isinstance(value, str):
        raise TypeError(f"{name} must be one of {_quoted(choices)}, got {value!r}")
    if value not in choices:
        raise ValueError(f"{name} must be one of {_quoted(choices)}, got {value!r}")
    return value


def _check_bool(name: str, value: Any) -> bool:
    if not isinstance(value, bool | np.bool_):
        raise TypeError(f"{name} must be a bool (True or False), got {value!r}")
    return bool(value)


def _validate_settings(
    *,
    kernel: Any,
    noise: Any,
    noise_level: Any,
    noise_bounds: Any,
    normalize_y: Any,
    n_restarts_optimizer: Any,
    random_state: Any,
    scale_features: Any,
    include_noise: Any,
) -> _Settings:
    kernel_v = _check_choice("kernel", kernel, KERNELS)
    noise_v = _check_choice("noise", noise, NOISE_MODES)
    level = check_real("noise_level", noise_level, low=0.0, low_open=True)
    if isinstance(noise_bounds, str | bytes) or not isinstance(noise_bounds, Sequence):
        raise TypeError(
            f"noise_bounds must be a pair (low, high) with 0 < low < high, got {noise_bounds!r}"
        )
    if len(noise_bounds) != 2:
        raise ValueError(
            "noise_bounds must be a pair (low, high) with 0 < low < high, "
            f"got {len(noise_bounds)} value(s): {noise_bounds!r}"
        )
    low = check_real("noise_bounds[0]", noise_bounds[0], low=0.0, low_open=True)
    high = check_real("noise_bounds[1]", noise_bounds[1], low=low, low_open=True)
    if noise_v == "white" and not low <= level <= high:
        raise ValueError(
            f"noise_level must be in noise_bounds [{low:g}, {high:g}] when noise='white' "
            f"(it is the optimizer's starting value), got {level!r}"
        )
    return _Settings(
        kernel=kernel_v,
        noise=noise_v,
        noise_level=level,
        noise_bounds=(low, high),
        normalize_y=_check_bool("normalize_y", normalize_y),
        n_restarts_optimizer=check_int(
            "n_restarts_optimizer", n_restarts_optimizer, low=0, high=_MAX_RESTARTS
        ),
        random_state=check_int("random_state", random_state, low=0, high=_MAX_SEED),
        scale_features=_check_bool("scale_features", scale_features),
        include_noise=_check_bool("include_noise", include_noise),
    )


# ------------------------------------------------------------- hyperparameters


@dataclass(frozen=True)
class GPHyperparameters:
    """Fitted kernel hyperparameters, in the model's scaled feature / normalised target space.

    The kernel is ``a_dp * (sigma_0^2 + z.z') + a_rq * (1 + |z - z'|^2 / (2 alpha l^2))^(-alpha)``
    (DotProduct + RationalQuadratic) plus, for ``noise="white"``, ``white_noise``
    on the diagonal. ``dot_amplitude`` and ``rq_amplitude`` are 1 for the kernel
    ``"dotproduct+rq"``; ``white_noise`` is 0 unless ``noise="white"``.
    """

    sigma_0: float
    length_scale: float
    rq_alpha: float
    dot_amplitude: float = 1.0
    rq_amplitude: float = 1.0
    white_noise: float = 0.0

    def to_json(self, kernel: str, noise: str) -> dict[str, float]:
        return {k: float(getattr(self, k)) for k in _hyper_keys(kernel, noise)}


def _hyper_keys(kernel: str, noise: str) -> tuple[str, ...]:
    keys: tuple[str, ...] = ("sigma_0", "length_scale", "rq_alpha")
    if kernel == "c*dotproduct+c*rq":
        keys += ("dot_amplitude", "rq_amplitude")
    if noise == "white":
        keys += ("white_noise",)
    return keys


def _latent_kernel(kernel: str, hp: GPHyperparameters | None) -> Kernel:
    """The scikit-learn kernel without noise, with ``hp`` values or the defaults (all 1)."""
    h = hp if hp is not None else GPHyperparameters(1.0, 1.0, 1.0)
    dp = DotProduct(sigma_0=h.sigma_0)
    rq = RationalQuadratic(length_scale=h.length_scale, alpha=h.rq_alpha)
    if kernel == "c*dotproduct+c*rq":
        return ConstantKernel(h.dot_amplitude) * dp + ConstantKernel(h.rq_amplitude) * rq
    return dp + rq


def _kernel_leaves(kernel: Kernel) -> Iterator[Kernel]:
    if hasattr(kernel, "k1") and hasattr(kernel, "k2"):
        yield from _kernel_leaves(kernel.k1)
        yield from _kernel_leaves(kernel.k2)
    else:
        yield kernel


def _extract_hyperparameters(kernel: Kernel, kernel_name: str) -> GPHyperparameters:
    leaves = list(_kernel_leaves(kernel))
    dps = [k for k in leaves if isinstance(k, DotProduct)]
    rqs = [k for k in leaves if isinstance(k, RationalQuadratic)]
    consts = [k for k in leaves if isinstance(k, ConstantKernel)]
    whites = [k for k in leaves if isinstance(k, WhiteKernel)]
    if len(dps) != 1 or len(rqs) != 1 or len(whites) > 1:
        raise RuntimeError(f"unexpected fitted kernel structure: {kernel}")
    amps = (1.0, 1.0)
    if kernel_name == "c*dotproduct+c*rq":
        if len(consts) != 2:
            raise RuntimeError(f"unexpected fitted kernel structure: {kernel}")
        amps = (float(consts[0].constant_value), float(consts[1].constant_value))
    return GPHyperparameters(
        sigma_0=float(dps[0].sigma_0),
        length_scale=float(rqs[0].length_scale),
        rq_alpha=float(rqs[0].alpha),
        dot_amplitude=amps[0],
        rq_amplitude=amps[1],
        white_noise=float(whites[0].noise_level) if whites else 0.0,
    )


def _scale_of(values: np.ndarray) -> np.ndarray:
    """Standard deviation along axis 0, with (near-)constant columns mapped to 1."""
    std = np.std(values, axis=0)
    return np.where(std < _CONSTANT_EPS, 1.0, std)


# ------------------------------------------------------------------ predictor


class _Predictor:
    """Batched GP posterior from precomputed factors (Rasmussen & Williams, Alg. 2.1).

    For query rows ``Z`` (raw units) with ``Zs = (Z - x_mean) / x_scale``:

    * ``k_* = a_dp (sigma_0^2 + Zs Xs^T) + a_rq (1 + D / (2 alpha l^2))^(-alpha)`` with
      ``D`` the squared distances between the rows of ``Zs`` and ``Xs``;
    * mean ``= k_* (y_scale alpha) + y_mean`` with ``alpha = K^{-1} y_n``;
    * variance ``= y_scale^2 k(z, z) - |k_* (y_scale L^{-T})|^2``, clipped at 0.

    ``L^{-1}`` is formed once, so a call costs two small matrix products and a
    few element-wise operations, whether it holds one row or hundreds.
    """

    __slots__ = (
        "_alpha_y",
        "_dot_amp",
        "_dp_var",
        "_gain",
        "_neg_alpha",
        "_prior_const",
        "_rq_amp",
        "_rq_denom",
        "_s0sq",
        "_x_mean",
        "_x_scale",
        "_xs",
        "_xs_t",
        "_y_mean",
        "lml",
        "n_features",
        "noise_out",
    )

    def __init__(
        self,
        X: np.ndarray,
        y: np.ndarray,
        x_mean: np.ndarray,
        x_scale: np.ndarray,
        y_mean: float,
        y_scale: float,
        hp: GPHyperparameters,
        diag_noise: float,
        include_noise: bool,
    ) -> None:
        xs = (X - x_mean) / x_scale
        yn = (y - y_mean) / y_scale
        n = xs.shape[0]
        s0sq = hp.sigma_0**2
        rq_denom = 2.0 * hp.rq_alpha * hp.length_scale**2
        # Training kernel matrix, eq. (6) top-left block, plus the noise (Alg. 2.1, line 2).
        sq = squareform(pdist(xs, metric="sqeuclidean"))
        rq = (1.0 + sq / rq_denom) ** -hp.rq_alpha
        np.fill_diagonal(rq, 1.0)
        K = hp.dot_amplitude * (xs @ xs.T + s0sq) + hp.rq_amplitude * rq
        K[np.diag_indices_from(K)] += diag_noise + JITTER
        L = cholesky(K, lower=True, check_finite=False)
        alpha = cho_solve((L, True), yn, check_finite=False)
        l_inv = solve_triangular(L, np.eye(n), lower=True, check_finite=False)
        y_var = y_scale**2

        self.n_features = int(xs.shape[1])
        self._x_mean = np.ascontiguousarray(x_mean)
        self._x_scale = np.ascontiguousarray(x_scale)
        self._xs = np.ascontiguousarray(xs)
        self._xs_t = np.ascontiguousarray(xs.T)
        self._s0sq = s0sq
        self._rq_denom = rq_denom
        self._neg_alpha = -hp.rq_alpha
        self._rq_amp = hp.rq_amplitude
        self._dot_amp = hp.dot_amplitude
        self._alpha_y = alpha * y_scale
        self._gain = np.ascontiguousarray(l_inv.T * y_scale)
        self._y_mean = y_mean
        self.noise_out = diag_noise * y_var
        # prior variance k(z, z) = a_dp (sigma_0^2 + |z|^2) + a_rq [+ noise], in output units
        self._dp_var = hp.dot_amplitude * y_var
        self._prior_const = (
            hp.dot_amplitude * s0sq * y_var
            + hp.rq_amplitude * y_var
            + (self.noise_out if include_noise else 0.0)
        )
        # log p(y | X, theta) (Alg. 2.1, line 8), in the normalised target space.
        self.lml = float(
            -0.5 * float(yn @ alpha)
            - float(np.log(np.diag(L)).sum())
            - 0.5 * n * math.log(2 * math.pi)
        )

    def transform(self, Z: np.ndarray) -> np.ndarray:
        out: np.ndarray = (Z - self._x_mean) / self._x_scale
        return out

    def __call__(self, Z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        zs = Z - self._x_mean
        zs /= self._x_scale
        # RationalQuadratic part: (1 + |z - x|^2 / (2 alpha l^2))^(-alpha). The squared
        # distances are taken directly (not as |z|^2 + |x|^2 - 2 z.x): the power -alpha
        # multiplies any relative error of the base by alpha, which may reach 1e5.
        rq = _sqdist(zs, self._xs)
        rq /= self._rq_denom
        rq += 1.0
        np.power(rq, self._neg_alpha, out=rq)
        if self._rq_amp != 1.0:
            rq *= self._rq_amp
        # DotProduct part: a_dp (sigma_0^2 + z . x); k_* = DotProduct + RationalQuadratic
        k_star = zs @ self._xs_t
        k_star += self._s0sq
        if self._dot_amp != 1.0:
            k_star *= self._dot_amp
        k_star += rq
        mean = k_star @ self._alpha_y
        mean += self._y_mean
        v = k_star @ self._gain  # rows: y_scale L^{-1} k_*
        prior = _einsum("ij,ij->i", zs, zs)
        prior *= self._dp_var
        prior += self._prior_const
        var = prior - _einsum("ij,ij->i", v, v)
        np.maximum(var, 0.0, out=var)
        return mean, var, prior


# ---------------------------------------------------------------------- model


class GPModel(RegressorMixin, BaseEstimator):
    """GP regression of the next level from ``(level %, alpha rad, d s)``, with an MDE.

    Implements :class:`uamcts.models.base.UncertainRegressor`. The kernel is the
    paper's DotProduct + RationalQuadratic (Sec. V-C); the MDE is the predictive
    variance of eq. (6) or one of its named transforms (:func:`mde_transform`).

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
        Noise variance in (% level)^2 (1.0: the camera's ~1 % accuracy); the
        starting value for ``"white"``, the value for ``"fixed"``.
    noise_bounds : pair of floats, default (1e-2, 1e4)
        Bounds in (% level)^2 of the fitted noise variance for ``"white"``. The
        floor, a noise std of 0.1 % level (a tenth of the camera's accuracy),
        stops the optimizer from declaring 5-10 noisy points noise-free, which
        would also make ``K`` ill-conditioned.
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
    noise_variance_ : float, noise variance in (% level)^2 (0 for noise="none")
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
        return _validate_settings(**{name: getattr(self, name) for name in _SETTING_NAMES})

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

        ``X`` has shape ``(n, n_features)`` with ``n >= 2`` -- for the pouring
        task the columns are the level ``x_k`` (%), the rotation ``alpha_k`` (rad)
        and the duration ``d_k`` (s) -- and ``y`` shape ``(n,)``, the next level
        ``x_{k+1}`` (%). All values must be finite. Warnings raised by the fit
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
        for text in fit_warnings:
            logger.warning("GPModel.fit on %d rows: %s", n, text)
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
            "GPModel fitted on %d rows: %s, noise variance %.4g (%% level)^2, log-ML %.4g",
            n,
            ", ".join(f"{k}={v:.4g}" for k, v in hp.to_json(s.kernel, s.noise).items()),
            self.noise_variance_,
            self.log_marginal_likelihood_value_,
        )
        return self

    # ---------------------------------------------------------------- predict

    @property
    def n_features(self) -> int:
        """Number of columns of a feature row (3 for the pouring task)."""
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
        """Return the predictive mean (% level), variance and prior variance ``k(z, z)``.

        Each has shape ``(n,)`` for ``Z`` of shape ``(n, n_features)``. Variances are
        in (% level)^2; the posterior variance is clipped at 0 (as scikit-learn
        does) and never exceeds the prior variance. ``check_input=False`` skips
        the shape and finiteness checks for callers that guarantee a float64
        ``(n, n_features)`` array.
        """
        predictor = self._fitted_predictor()
        Z_arr = self._check_Z(Z, predictor) if check_input else Z
        return predictor(Z_arr)

    def predict_mean_var(
        self, Z: Any, *, check_input: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """Return the predictive mean and variance of eq. (6), each of shape ``(n,)``.

        Equal to scikit-learn's ``predict(transform(Z), return_std=True)`` (standard
        deviation squared) of :meth:`to_sklearn`. The variance is the latent
        (epistemic) one unless ``include_noise=True``.
        """
        mean, var, _ = self.predict_mean_var_prior(Z, check_input=check_input)
        return mean, var

    def predict_mean_mde(
        self, Z: Any, mde: str = "variance", *, check_input: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """Return the predictive mean and the MDE named ``mde`` (see :func:`mde_transform`).

        ``"variance"`` (default, the paper's) in (% level)^2, ``"std"`` in % level,
        ``"normalized"`` = variance / prior variance, dimensionless in [0, 1].
        """
        transform = _MDE_FUNCS.get(mde) if isinstance(mde, str) else None
        if transform is None:
            transform = mde_transform(mde)  # raises for an unknown name
        predictor = self._fitted_predictor()
        Z_arr = self._check_Z(Z, predictor) if check_input else Z
        mean, var, prior = predictor(Z_arr)
        return mean, transform(var, prior)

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
        self._fitted_predictor()
        s = self._fitted_settings
        content: dict[str, Any] = {
            "settings": s.to_json(),
            "hyperparameters": self.hyperparameters_.to_json(s.kernel, s.noise),
            "scaling": {
                "x_mean": [float(v) for v in self.x_mean_],
                "x_scale": [float(v) for v in self.x_scale_],
                "y_mean": float(self.y_mean_),
                "y_scale": float(self.y_scale_),
            },
            "training": {
                "X": [[float(v) for v in row] for row in self.X_train_],
                "y": [float(v) for v in self.y_train_],
            },
            "fit_warnings": list(self.fit_warnings_),
        }
        header = {"format": FORMAT_NAME, "format_version": FORMAT_VERSION, "content": content}
        return {**header, "sha256": _checksum(header)}

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the fitted model to ``path`` as JSON (no pickle) and return the path.

        The file holds the training data, the fitted hyperparameters, the scaling
        parameters, the settings, a format version and a SHA-256 checksum of the
        canonical serialisation. The file is written to a temporary name first
        and then renamed, so a crash never leaves a half-written model.
        """
        target = Path(path)
        text = json.dumps(self.to_dict(), indent=1, sort_keys=True, allow_nan=False) + "\n"
        tmp = target.with_name(target.name + ".tmp")
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, target)
        return target

    @classmethod
    def from_dict(cls, doc: Any, source: str = "<dict>") -> GPModel:
        """Rebuild a model from a :meth:`to_dict` document, with the checks of :meth:`load`
        (``source`` names the document in error messages)."""
        return cls._from_document(doc, source)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> GPModel:
        """Read a model written by :meth:`save`; the predictor is rebuilt without optimising.

        Raises :class:`ModelFileError` (a :class:`ValueError`) naming the file if it
        is not JSON, lacks or has unexpected keys, holds values of the wrong type or
        shape, non-finite numbers or non-positive hyperparameters, has an unknown
        format version, or fails its checksum (modified or corrupted).
        ``OSError`` (e.g. a missing file) propagates unchanged.
        """
        raw = Path(path).read_bytes()
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ModelFileError(path, f"not UTF-8 text ({exc})") from exc
        try:
            doc = json.loads(text, parse_constant=_reject_constant, object_pairs_hook=_no_dupes)
        except (json.JSONDecodeError, _JSONContentError) as exc:
            raise ModelFileError(path, f"not valid JSON: {exc}") from exc
        return cls._from_document(doc, path)

    @classmethod
    def _from_document(cls, doc: Any, path: str | os.PathLike[str]) -> GPModel:
        def fail(problem: str) -> ModelFileError:
            return ModelFileError(path, problem)

        top = _expect_keys(
            doc, ("format", "format_version", "content", "sha256"), "top level", fail
        )
        if top["format"] != FORMAT_NAME:
            raise fail(f"format must be {FORMAT_NAME!r}, got {top['format']!r}")
        version = top["format_version"]
        if isinstance(version, bool) or not isinstance(version, int):
            raise fail(f"format_version must be an integer, got {version!r}")
        if version != FORMAT_VERSION:
            raise fail(
                f"unsupported format_version {version}; this version of uamcts reads "
                f"format_version {FORMAT_VERSION}"
            )
        if not isinstance(top["sha256"], str):
            raise fail(f"sha256 must be a hex string, got {top['sha256']!r}")
        expected = _checksum({k: top[k] for k in ("format", "format_version", "content")})
        if top["sha256"] != expected:
            raise fail(
                "checksum mismatch: the file was modified or corrupted after it was saved "
                f"(stored sha256 {top['sha256']!r}, content hashes to {expected!r})"
            )

        content = _expect_keys(
            top["content"],
            ("settings", "hyperparameters", "scaling", "training", "fit_warnings"),
            "content",
            fail,
        )
        raw_settings = _expect_keys(content["settings"], _SETTING_NAMES, "content.settings", fail)
        try:
            settings = _validate_settings(**raw_settings)
        except (TypeError, ValueError) as exc:
            raise fail(f"content.settings: {exc}") from exc

        keys = _hyper_keys(settings.kernel, settings.noise)
        raw_hp = _expect_keys(content["hyperparameters"], keys, "content.hyperparameters", fail)
        hp_values: dict[str, float] = {}
        for key in keys:
            hp_values[key] = _json_real(
                raw_hp[key], f"content.hyperparameters.{key}", fail, positive=True
            )
        hp = GPHyperparameters(**hp_values)

        scaling = _expect_keys(
            content["scaling"], ("x_mean", "x_scale", "y_mean", "y_scale"), "content.scaling", fail
        )
        training = _expect_keys(content["training"], ("X", "y"), "content.training", fail)
        X = _json_array(training["X"], "content.training.X", 2, fail)
        n, d = X.shape
        if n < 2 or d < 1:
            raise fail(f"content.training.X must have at least 2 rows and 1 column, got {X.shape}")
        y = _json_array(training["y"], "content.training.y", 1, fail)
        if y.shape != (n,):
            raise fail(f"content.training.y must have shape ({n},) to match X, got {y.shape}")
        x_mean = _json_array(scaling["x_mean"], "content.scaling.x_mean", 1, fail)
        x_scale = _json_array(scaling["x_scale"], "content.scaling.x_scale", 1, fail)
        for name, arr in (("x_mean", x_mean), ("x_scale", x_scale)):
            if arr.shape != (d,):
                raise fail(f"content.scaling.{name} must have shape ({d},), got {arr.shape}")
        if np.any(x_scale <= 0.0):
            raise fail(f"content.scaling.x_scale must be > 0, got {x_scale.tolist()}")
        y_mean = _json_real(scaling["y_mean"], "content.scaling.y_mean", fail, positive=False)
        y_scale = _json_real(scaling["y_scale"], "content.scaling.y_scale", fail, positive=True)

        warn_list = content["fit_warnings"]
        if not isinstance(warn_list, list) or not all(isinstance(w, str) for w in warn_list):
            raise fail(f"content.fit_warnings must be a list of strings, got {warn_list!r}")

        model = cls(**{name: getattr(settings, name) for name in _SETTING_NAMES})
        try:
            model._install(settings, X, y, x_mean, x_scale, y_mean, y_scale, hp, list(warn_list))
        except np.linalg.LinAlgError as exc:
            raise fail(f"the stored kernel matrix is not positive definite ({exc})") from exc
        return model


# ---------------------------------------------------------------- JSON helpers


class _JSONContentError(ValueError):
    pass


def _reject_constant(token: str) -> Any:
    raise _JSONContentError(f"non-finite number {token!r} (NaN/Infinity are not allowed)")


def _no_dupes(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _JSONContentError(f"duplicate key {key!r}")
        out[key] = value
    return out


def _canonical(obj: Any) -> bytes:
    """Canonical serialisation: sorted keys, no whitespace, ASCII, no NaN/Infinity."""
    return json.dumps(
        obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False
    ).encode("ascii")


def _checksum(obj: Any) -> str:
    return hashlib.sha256(_canonical(obj)).hexdigest()


def _expect_keys(
    value: Any, keys: Sequence[str], where: str, fail: Callable[[str], ModelFileError]
) -> dict[str, Any]:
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


def _json_real(
    value: Any, where: str, fail: Callable[[str], ModelFileError], *, positive: bool
) -> float:
    if not _is_json_number(value):
        raise fail(f"{where} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise fail(f"{where} must be finite, got {v!r}")
    if positive and v <= 0.0:
        raise fail(f"{where} must be > 0, got {v!r}")
    return v


def _json_array(
    value: Any, where: str, ndim: int, fail: Callable[[str], ModelFileError]
) -> np.ndarray:
    rows: list[Any]
    if ndim == 1:
        if not isinstance(value, list) or not all(_is_json_number(v) for v in value):
            raise fail(f"{where} must be a list of numbers")
        rows = value
    else:
        if not isinstance(value, list) or not all(
            isinstance(r, list) and all(_is_json_number(v) for v in r) for r in value
        ):
            raise fail(f"{where} must be a list of lists of numbers")
        widths = {len(r) for r in value}
        if len(widths) > 1:
            raise fail(f"{where} has rows of different lengths {sorted(widths)}")
        rows = value
    try:
        return check_array(where, rows, ndim=ndim)
    except (TypeError, ValueError) as exc:
        raise fail(str(exc)) from exc
