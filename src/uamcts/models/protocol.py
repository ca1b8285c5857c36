"""The interface every model with uncertainty implements, and a mixin that does most of it.

A model maps feature rows ``Z`` of shape ``(n, n_features)`` to a predictive mean
and variance, and to the MDEs of :mod:`uamcts.models.mde` it can report, for many
rows in one call. The planners never see a model: a task wraps it (``docs/model.md``,
"Writing a model").
"""

from __future__ import annotations

from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from uamcts.models.mde import MDE_FUNCTIONS, MDE_KINDS, check_mde_name

__all__ = ["MeanVarianceRegressor", "UncertainRegressor", "VarianceMDEMixin"]


@runtime_checkable
class MeanVarianceRegressor(Protocol):
    """The part of :class:`UncertainRegressor` without MDEs: features in, mean and
    variance out."""

    @property
    def n_features(self) -> int:
        """Number of columns of a feature row."""
        ...

    def predict_mean_var(
        self, Z: Any, *, check_input: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """Return the predictive mean and variance, each of shape ``(n,)``."""
        ...


@runtime_checkable
class UncertainRegressor(MeanVarianceRegressor, Protocol):
    """A fitted regression model that reports its own predictive uncertainty.

    ``check_input=False`` lets a caller that passes a float64 ``(n, n_features)``
    array skip the model's input checks.
    """

    @property
    def mde_kinds(self) -> tuple[str, ...]:
        """The MDE names (of :data:`uamcts.models.mde.MDE_KINDS`) the model can report."""
        ...

    def predict_mean_mde(
        self, Z: Any, mde: str = "variance", *, check_input: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """Return the predictive mean and the MDE named ``mde``, each of shape ``(n,)``."""
        ...


class VarianceMDEMixin:
    """:meth:`predict_mean_var`, :meth:`predict_mean_mde` and :attr:`mde_kinds` from
    :meth:`predict_mean_var_prior`.

    A model that subclasses it writes ``n_features`` and ``predict_mean_var_prior(Z,
    *, check_input=True) -> (mean, var, prior_var)``, each of shape ``(n,)``, and
    satisfies :class:`UncertainRegressor`. A subclass may narrow ``mde_kinds`` to
    the names it can report (for example without ``"normalized"`` if it has no
    prior variance).
    """

    mde_kinds: ClassVar[tuple[str, ...]] = MDE_KINDS

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        unknown = [k for k in cls.mde_kinds if k not in MDE_FUNCTIONS]
        if unknown:
            raise TypeError(
                f"{cls.__name__}.mde_kinds names unknown MDE(s) {unknown!r}; "
                f"known: {', '.join(repr(k) for k in MDE_KINDS)}"
            )

    def predict_mean_var_prior(
        self, Z: Any, *, check_input: bool = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the predictive mean, variance and prior variance, each of shape ``(n,)``."""
        raise NotImplementedError(f"{type(self).__name__} must define predict_mean_var_prior")

    def predict_mean_var(
        self, Z: Any, *, check_input: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """Return the predictive mean and variance, each of shape ``(n,)``."""
        mean, var, _ = self.predict_mean_var_prior(Z, check_input=check_input)
        return mean, var

    def predict_mean_mde(
        self, Z: Any, mde: str = "variance", *, check_input: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """Return the predictive mean and the MDE named ``mde`` (one of :attr:`mde_kinds`;
        another name raises :class:`ValueError` listing them)."""
        if mde not in self.mde_kinds:
            check_mde_name(mde, self.mde_kinds)
        mean, var, prior = self.predict_mean_var_prior(Z, check_input=check_input)
        return mean, MDE_FUNCTIONS[mde](var, prior)
