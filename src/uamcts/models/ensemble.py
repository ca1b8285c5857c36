"""A bootstrap ensemble of GPs, registered as ``"gp-ensemble"``: the MDE is the spread of
the members' means.

:class:`GPMeans` evaluates the means of several GPs in one batched call (the planners'
hot path); :class:`GPEnsemble` is the model. See ``docs/model.md``, "Other models and
their MDEs".
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from uamcts.models._support import (
    MEMBERS,
    MIN_ROWS_BOOTSTRAP,
    DocumentModel,
    bootstrap_indices,
    check_rows,
    check_seed,
    check_training,
    json_positive,
    member_spread,
    merged_warnings,
    read_gp,
    target_variance,
)
from uamcts.models.fileformat import Fail
from uamcts.models.gp import GPModel
from uamcts.models.gp.predictor import _sqdist

__all__ = ["GPEnsemble", "GPMeans"]

_WHY_BOOTSTRAP = (
    "a bootstrap resample of n rows holds about 0.63 n distinct ones, about 3 of 5, too "
    "few for the GP's hyperparameters and noise"
)


class GPMeans:
    """The posterior means of several GPs as one ``(members, rows)`` array per call: the
    arithmetic of :mod:`uamcts.models.gp.predictor` for the mean (``k_* alpha y_scale +
    y_mean``), stacked over the members."""

    def __init__(self, gps: Sequence[GPModel]) -> None:
        ps = [gp._fitted_predictor() for gp in gps]
        if len({p.n_features for p in ps}) != 1:
            raise ValueError("GPMeans needs GPs of equally many features")
        # Members with fewer training rows are padded with rows of weight 0.
        n = max(p._xs.shape[0] for p in ps)

        def col(name: str) -> np.ndarray:
            return np.array([float(getattr(p, name)) for p in ps])[:, None, None]

        def padded(a: np.ndarray) -> np.ndarray:
            return np.concatenate([a, np.zeros((n - a.shape[0], *a.shape[1:]))])

        self._x_mean = np.stack([p._x_mean for p in ps])[:, None, :]
        self._x_scale = np.stack([p._x_scale for p in ps])[:, None, :]
        self._xs = [np.ascontiguousarray(padded(p._xs)) for p in ps]
        self._xs_t = np.stack([x.T for x in self._xs])
        self._s0sq = col("_s0sq")
        self._rq_denom = col("_rq_denom")
        self._neg_alpha = col("_neg_alpha")
        self._rq_amp = col("_rq_amp")
        self._dot_amp = col("_dot_amp")
        self._alpha_y = np.stack([padded(p._alpha_y) for p in ps])[:, :, None]
        self._y_mean = col("_y_mean")[:, :, 0]

    def __call__(self, Z: np.ndarray) -> np.ndarray:
        zs = Z - self._x_mean
        zs /= self._x_scale  # (members, rows, features)
        rq = np.empty((len(self._xs), Z.shape[0], self._xs_t.shape[2]))
        for m, xs in enumerate(self._xs):  # squared distances taken directly, as the GP does
            rq[m] = _sqdist(zs[m], xs)
        rq /= self._rq_denom
        rq += 1.0
        np.power(rq, self._neg_alpha, out=rq)
        rq *= self._rq_amp
        k_star = zs @ self._xs_t
        k_star += self._s0sq
        k_star *= self._dot_amp
        k_star += rq
        out: np.ndarray = (k_star @ self._alpha_y)[:, :, 0]
        out += self._y_mean
        return out


class GPEnsemble(DocumentModel):
    """GPs (the default :class:`~uamcts.models.gp.GPModel`) fitted on bootstrap resamples
    (their distinct rows: a GP reads a repeated row with its equal target as a noise-free
    repeat and drives its noise to the floor).

    The mean is the members' mean; the variance (the MDE) is the variance of the
    members' means (``ddof=1``); the prior variance of ``"normalized"`` is the training
    target's variance, or the members' variance where that is larger. The members'
    own noise variances, averaged, are :attr:`noise_variance_`.
    """

    FORMAT = "uamcts.models.ensemble.GPEnsemble"
    MIN_ROWS = MIN_ROWS_BOOTSTRAP
    CONTENT_KEYS = ("members", "target_variance")

    def __init__(self, members: Sequence[GPModel], target_variance: float) -> None:
        self.members_ = list(members)
        self.target_variance_ = float(target_variance)
        self.fit_warnings_ = merged_warnings(self.members_)
        self.noise_variance_ = float(np.mean([m.noise_variance_ for m in self.members_]))
        self._means = GPMeans(self.members_)
        self._n_features = self.members_[0].n_features

    @classmethod
    def fit(cls, X: Any, y: Any, seed: int = 0) -> GPEnsemble:
        """Fit :data:`MEMBERS` GPs, each on the distinct rows of a bootstrap resample of
        ``(X, y)`` drawn from ``seed`` (member ``m``'s optimizer restarts use seed
        ``seed + m``, modulo 2**32)."""
        seed = check_seed(seed)
        X_arr, y_arr = check_training(
            "gp-ensemble", X, y, min_rows=MIN_ROWS_BOOTSTRAP, why=_WHY_BOOTSTRAP
        )
        members = []
        for m, idx in enumerate(bootstrap_indices(len(y_arr), MEMBERS, seed)):
            rows = np.unique(idx)  # a GP reads repeated rows as noise-free repeats
            members.append(GPModel(random_state=(seed + m) % 2**32).fit(X_arr[rows], y_arr[rows]))
        return cls(members, target_variance(y_arr))

    def predict_mean_var_prior(
        self, Z: Any, *, check_input: bool = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The members' mean, their variance and the prior variance, each ``(n,)``."""
        Z_arr = check_rows(Z, self._n_features) if check_input else Z
        return member_spread(self._means(Z_arr), self.target_variance_)

    def predict_observation_var(self, Z: Any) -> np.ndarray:
        """The variance of a new measurement: the spread plus :attr:`noise_variance_`."""
        return self.predict_mean_var(Z)[1] + self.noise_variance_

    def _content(self) -> dict[str, Any]:
        return {
            "members": [m.to_dict() for m in self.members_],
            "target_variance": self.target_variance_,
        }

    @classmethod
    def _from_content(cls, content: dict[str, Any], source: str, fail: Fail) -> GPEnsemble:
        docs = content["members"]
        if not isinstance(docs, list) or len(docs) < 2:
            raise fail("content.members must be a list of at least 2 GP documents")
        members = [read_gp(d, f"content.members[{i}]", source) for i, d in enumerate(docs)]
        if len({m.n_features for m in members}) != 1:
            raise fail("content.members must be GPs of equally many features")
        tv = json_positive(content["target_variance"], "content.target_variance", fail)
        return cls(members, tv)


#: The registry entry (declared in :data:`uamcts.models.registry.MODELS`).
MODEL_SPEC = GPEnsemble.model_spec(
    "gp-ensemble",
    f"{MEMBERS} GPs on bootstrap resamples; MDE: the variance of their means",
)
