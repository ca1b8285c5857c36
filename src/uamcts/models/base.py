"""The small batched interface every model with uncertainty implements.

A model maps feature rows ``z = (x, u)`` (state then action) to a predictive
mean and a predictive variance, for many rows in one call. The planners never
see the model directly: a problem (for example the pouring task) wraps it and
turns the prediction into next states and an MDE.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["UncertainRegressor"]


@runtime_checkable
class UncertainRegressor(Protocol):
    """A fitted regression model that reports its own predictive uncertainty."""

    @property
    def n_features(self) -> int:
        """Number of columns of a feature row."""
        ...

    def predict_mean_var(self, Z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return the predictive mean and variance, each of shape ``(n,)``, for ``Z`` of
        shape ``(n, n_features)``."""
        ...
