"""The named model deviation estimates (MDEs): the one place for their names and transforms.

An MDE is read off a model's predictive variance ``var`` and its prior variance
``prior_var`` at the same row (see ``docs/model.md``, "The MDE"). Units are
those of the model's target; nothing here knows what the target is.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Final

import numpy as np

__all__ = [
    "MDE_FUNCTIONS",
    "MDE_KINDS",
    "MDEFunction",
    "check_mde_name",
    "mde_description",
    "mde_function",
]

MDEFunction = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""An MDE transform ``(var, prior_var) -> mde`` on arrays of the same shape."""


def _variance(var: np.ndarray, prior_var: np.ndarray) -> np.ndarray:
    return var


def _std(var: np.ndarray, prior_var: np.ndarray) -> np.ndarray:
    return np.sqrt(var)


def _normalized(var: np.ndarray, prior_var: np.ndarray) -> np.ndarray:
    return np.divide(var, prior_var)


@dataclass(frozen=True)
class _Kind:
    function: MDEFunction
    description: str


_KINDS: Final[Mapping[str, _Kind]] = MappingProxyType(
    {
        "variance": _Kind(
            _variance, "the predictive variance, in the target's unit squared (the paper's MDE)"
        ),
        "std": _Kind(_std, "the square root of the predictive variance, in the target's unit"),
        "normalized": _Kind(
            _normalized,
            "the predictive variance over the prior variance at the same row, "
            "dimensionless in [0, 1]",
        ),
    }
)

MDE_KINDS: Final[tuple[str, ...]] = tuple(_KINDS)
"""The MDE names, in a fixed order; ``"variance"`` (the default) first."""

MDE_FUNCTIONS: Final[Mapping[str, MDEFunction]] = MappingProxyType(
    {name: kind.function for name, kind in _KINDS.items()}
)
"""Name -> transform, read-only; for callers that have checked the name already."""


def check_mde_name(mde: Any, allowed: Sequence[str] = MDE_KINDS) -> str:
    """Return ``mde`` if it is one of ``allowed`` (default: every MDE name), else raise.

    Raises :class:`TypeError` for a non-string and :class:`ValueError` for another
    name; both messages list the allowed names.
    """
    quoted = ", ".join(repr(name) for name in allowed)
    if not isinstance(mde, str):
        raise TypeError(f"mde must be one of {quoted}, got {mde!r}")
    if mde not in allowed:
        raise ValueError(f"mde must be one of {quoted}, got {mde!r}")
    return mde


def mde_function(name: str) -> MDEFunction:
    """Return the transform ``(var, prior_var) -> mde`` of the MDE called ``name``."""
    return MDE_FUNCTIONS[check_mde_name(name)]


def mde_description(name: str) -> str:
    """Return a one-line description of the MDE called ``name``, with its unit."""
    return _KINDS[check_mde_name(name)].description
