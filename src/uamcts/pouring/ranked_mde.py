"""An MDE of known quality: a model's mean with an MDE whose rank correlation with the
mean's true error is a chosen ``rho`` (``docs/model.md``, "The MDE-quality knob").

The true one-step error of a model's mean ``mu(z)`` at a feature row ``z = (level, alpha,
d)`` is computable on the simulated plant: ``e(z) = |mu(z) - f(z)|``, with ``f`` the
noise-free plant's next level (:class:`~uamcts.pouring.oracle.NominalPlantModel`, the
plant the data came from, run without its pour-to-pour variability). The knob turns
``e`` into an MDE through a Gaussian copula:

1. ``a(z) = Phi^-1(F_e(e(z)))``: the normal score of the error, ``F_e`` the empirical
   distribution function of ``e`` over a reference set (every grid action at the levels
   0, 1, ..., 100 %: the queries a search makes);
2. ``n(z)``: a standard normal noise field, a fixed function of the row's bits and the
   knob's seed (a hash, so that the same row always gets the same MDE);
3. ``s(z) = r a(z) + sqrt(1 - r^2) n(z)`` with ``r = 2 sin(pi rho / 6)``, for which a
   bivariate normal pair has Spearman correlation ``rho`` (Pearson's identity
   ``rho_S = (6 / pi) asin(r / 2)``);
4. ``MDE(z) = Q_m(Phi(s(z)))``, ``Q_m`` the empirical quantile function of the model's
   own MDE over the reference set, so the knob's MDE has the model's scale and
   distribution (the planners' ``tau``, ``h`` and ``w`` keep their meaning) and only
   its ranking changes.

``rho = 1`` ranks the queries exactly by their true error, ``rho = 0`` at random. The
correlation reached on the reference set and on held-out pours is measured by
:func:`knob_spearman` and printed by ``uamcts knob``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.special import ndtr, ndtri

from uamcts._validation import check_array, check_int, check_real
from uamcts.models.mde import check_mde_name
from uamcts.pouring.oracle import NominalPlantModel
from uamcts.pouring.plant_config import PlantConfig, default_action_grid

__all__ = ["KnobMDE", "knob_spearman", "noise_field", "reference_rows"]

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


def _splitmix64(z: np.ndarray) -> np.ndarray:
    """The splitmix64 finaliser, elementwise on uint64 (wrapping arithmetic)."""
    z = z + _GOLDEN
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    out: np.ndarray = z ^ (z >> np.uint64(31))
    return out


def noise_field(Z: np.ndarray, seed: int) -> np.ndarray:
    """A standard normal value per row of ``Z``, a deterministic function of the row's
    float64 bits and ``seed``: rows that differ in any bit are independent draws."""
    bits = np.ascontiguousarray(Z, dtype=np.float64).view(np.uint64)
    h = _splitmix64(bits[:, 0] ^ _splitmix64(np.array([seed], dtype=np.uint64)))
    for j in range(1, bits.shape[1]):
        h = _splitmix64(h ^ bits[:, j])
    u = (h >> np.uint64(11)).astype(np.float64) * 2.0**-53 + 2.0**-54  # in (0, 1)
    out: np.ndarray = ndtri(u)
    return out


def reference_rows(levels: np.ndarray | None = None, actions: np.ndarray | None = None) -> Any:
    """The reference set: every action of ``actions`` (default the grid) at every level
    of ``levels`` (default 0, 1, ..., 100 %), as feature rows ``(level, alpha, d)``."""
    lv = np.arange(0.0, 101.0) if levels is None else np.asarray(levels, np.float64)
    acts = default_action_grid() if actions is None else np.asarray(actions, np.float64)
    return np.column_stack([np.repeat(lv, len(acts)), np.tile(acts, (lv.size, 1))])


class KnobMDE:
    """The mean of ``model`` with an MDE of rank correlation ``rho`` with its true error.

    Parameters
    ----------
    model:
        An :class:`~uamcts.models.UncertainRegressor` on ``(level %, alpha, d)``.
    rho:
        The Spearman correlation of the MDE with the true error, in ``[0, 1]``.
    plant_config:
        The plant the model's data came from; its noise-free version gives the truth.
    seed:
        The noise field's seed, an integer in [0, 2**64 - 1].
    truth:
        A ready noise-free plant model of ``plant_config`` (tabulating one takes a few
        seconds; share it between knobs).
    """

    n_features = 3

    def __init__(
        self,
        model: Any,
        rho: float,
        *,
        plant_config: PlantConfig | None = None,
        seed: int = 0,
        truth: NominalPlantModel | None = None,
    ) -> None:
        self.model = model
        self.rho = check_real("rho", rho, low=0.0, high=1.0)
        self.seed = check_int("seed", seed, low=0, high=2**64 - 1)
        self.truth = truth if truth is not None else NominalPlantModel(plant_config)
        self.mde_kinds: tuple[str, ...] = tuple(model.mde_kinds)
        # 2 sin(pi / 6) is 0.9999999999999999 in floating point: rho 1 is r 1 exactly
        self.r = 1.0 if self.rho == 1.0 else 2.0 * math.sin(math.pi * self.rho / 6.0)
        ref = reference_rows(actions=_grid(self.truth))
        self._ref = ref
        mean, _ = model.predict_mean_var(ref, check_input=False)
        self._errors = np.sort(self.true_error(ref, mean))
        self._probs = (np.arange(self._errors.size) + 0.5) / self._errors.size
        self._quantiles: dict[str, np.ndarray] = {}

    def true_error(self, Z: np.ndarray, mean: np.ndarray) -> np.ndarray:
        """``|mean - f(Z)|``: the error of ``mean`` against the noise-free plant."""
        out: np.ndarray = np.abs(mean - self.truth.predict_mean_var(Z, check_input=False)[0])
        return out

    def _quantile(self, mde: str) -> np.ndarray:
        if mde not in self._quantiles:
            _, m = self.model.predict_mean_mde(self._ref, mde, check_input=False)
            self._quantiles[mde] = np.sort(np.asarray(m, np.float64))
        return self._quantiles[mde]

    def score(self, Z: np.ndarray, mean: np.ndarray) -> np.ndarray:
        """The copula score ``s(z)`` (step 3 of the module docstring), standard normal."""
        u = np.interp(self.true_error(Z, mean), self._errors, self._probs)
        a = ndtri(u)
        if self.r >= 1.0:
            out: np.ndarray = a
            return out
        return self.r * a + math.sqrt(1.0 - self.r**2) * noise_field(Z, self.seed)

    def predict_mean_mde(
        self, Z: np.ndarray, mde: str = "variance", *, check_input: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """The model's mean and the knob's MDE of kind ``mde`` (the model's own MDE of
        that kind, re-ranked)."""
        if mde not in self.mde_kinds:
            check_mde_name(mde, self.mde_kinds)
        Z = check_array("Z", Z, shape=(None, 3)) if check_input else np.asarray(Z, np.float64)
        mean, _ = self.model.predict_mean_var(Z, check_input=False)
        q = self._quantile(mde)
        p = ndtr(self.score(Z, mean))
        value = np.interp(p, self._probs, q)
        return mean, value

    def predict_mean_var(
        self, Z: np.ndarray, *, check_input: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """The model's mean and the knob's ``"variance"`` MDE."""
        return self.predict_mean_mde(Z, "variance", check_input=check_input)


def _grid(truth: NominalPlantModel) -> np.ndarray:
    a, d = np.meshgrid(truth.alphas, truth.durations, indexing="ij")
    return np.column_stack([a.ravel(), d.ravel()])


def knob_spearman(knob: KnobMDE, Z: np.ndarray | None = None, mde: str = "variance") -> float:
    """The Spearman correlation of the knob's MDE with the true error on the rows ``Z``
    (default the reference set)."""
    from scipy.stats import spearmanr

    rows = knob._ref if Z is None else check_array("Z", Z, shape=(None, 3))
    mean, value = knob.predict_mean_mde(rows, mde, check_input=False)
    return float(spearmanr(value, knob.true_error(rows, mean)).statistic)
