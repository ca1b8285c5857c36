"""The GP's batched posterior predictor, the planners' hot path.

:class:`_Predictor` holds the factors computed once at fit (or load) time and
returns mean, variance and prior variance for a batch of rows. Its arithmetic is
what the search trees are built from: change it and the trees change
(``docs/model.md``, "Kernel and posterior"; ``docs/performance.md``).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import cho_solve, cholesky, solve_triangular
from scipy.spatial.distance import cdist, pdist, squareform

from uamcts.models.gp.settings import JITTER, GPHyperparameters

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
        return self.posterior(
            _sqdist(zs, self._xs), zs @ self._xs_t, _einsum("ij,ij->i", zs, zs), own=True
        )

    def same_inputs(self, other: _Predictor) -> bool:
        """Whether ``other`` has the same scaled training inputs (and scaling), so that
        the ``Z``-dependent terms of :meth:`posterior` are the same for both."""
        return (
            self._xs.shape == other._xs.shape
            and np.array_equal(self._x_mean, other._x_mean)
            and np.array_equal(self._x_scale, other._x_scale)
            and np.array_equal(self._xs, other._xs)
        )

    def posterior(
        self, sqdist: np.ndarray, dot: np.ndarray, zz: np.ndarray, *, own: bool = False
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Mean, variance and prior variance from the terms that depend on the scaled
        query rows ``zs`` only: ``sqdist`` the squared distances to the training rows,
        ``dot = zs Xs^T``, ``zz`` the rows' squared norms. ``own``: the arrays may be
        overwritten (one predictor); otherwise they are left as they are (several
        predictors on the same inputs share them, :class:`SharedInputPredictor`). The
        same operations in the same order either way."""
        # RationalQuadratic part: (1 + |z - x|^2 / (2 alpha l^2))^(-alpha). The squared
        # distances are taken directly (not as |z|^2 + |x|^2 - 2 z.x): the power -alpha
        # multiplies any relative error of the base by alpha, which may reach 1e5.
        if own:
            rq = sqdist
            rq /= self._rq_denom
        else:
            rq = sqdist / self._rq_denom
        rq += 1.0
        np.power(rq, self._neg_alpha, out=rq)
        if self._rq_amp != 1.0:
            rq *= self._rq_amp
        # DotProduct part: a_dp (sigma_0^2 + z . x); k_* = DotProduct + RationalQuadratic
        if own:
            k_star = dot
            k_star += self._s0sq
        else:
            k_star = dot + self._s0sq
        if self._dot_amp != 1.0:
            k_star *= self._dot_amp
        k_star += rq
        mean = k_star @ self._alpha_y
        mean += self._y_mean
        v = k_star @ self._gain  # rows: y_scale L^{-1} k_*
        if own:
            prior = zz
            prior *= self._dp_var
        else:
            prior = zz * self._dp_var
        prior += self._prior_const
        var = prior - _einsum("ij,ij->i", v, v)
        np.maximum(var, 0.0, out=var)
        return mean, var, prior


class SharedInputPredictor:
    """Several GP posteriors fitted on the same training inputs (the outputs of a
    multi-output model fitted one GP per output): the query rows' scaling, squared
    distances, dot products and norms are computed once per call and shared. Each
    output's mean, variance and prior variance are those of its own predictor, bit for
    bit (the same operations in the same order). Call it with a float64 ``(B, d)``
    array; it returns three ``(B, k)`` arrays, column ``j`` the ``j``-th predictor's."""

    __slots__ = ("_first", "_predictors")

    def __init__(self, predictors: list[_Predictor]) -> None:
        if not predictors or not all(predictors[0].same_inputs(p) for p in predictors):
            raise ValueError("the predictors must share their training inputs")
        self._predictors = list(predictors)
        self._first = predictors[0]

    def __call__(self, Z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        first = self._first
        zs = Z - first._x_mean
        zs /= first._x_scale
        sq = _sqdist(zs, first._xs)
        dot = zs @ first._xs_t
        zz = _einsum("ij,ij->i", zs, zs)
        shape = (Z.shape[0], len(self._predictors))
        mean, var, prior = np.empty(shape), np.empty(shape), np.empty(shape)
        for j, p in enumerate(self._predictors):
            mean[:, j], var[:, j], prior[:, j] = p.posterior(sq, dot, zz)
        return mean, var, prior
