"""The two-piece normal's arithmetic on arrays (broadcast, no checks), shared by the
calibrated models (:mod:`uamcts.models.calibrated`) and planning on beliefs
(:mod:`uamcts.engine.risk`).

The distribution has a mode, a standard deviation ``sd_below`` below it and
``sd_above`` above it: the half of ``N(mode, sd_below^2)`` below the mode with mass
``sd_below / (sd_below + sd_above)``, the half of ``N(mode, sd_above^2)`` above it with
the rest. Equal spreads give the normal.
"""

from __future__ import annotations

import math
from typing import Any, Final

import numpy as np
from scipy.special import ndtr, ndtri

__all__ = ["two_piece_cdf", "two_piece_moments", "two_piece_ppf", "two_piece_sf"]

_SQRT_2_OVER_PI: Final[float] = math.sqrt(2.0 / math.pi)


def two_piece_moments(
    mode: np.ndarray, sd_below: np.ndarray, sd_above: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Mean and variance of the two-piece normal: ``mode + sqrt(2 / pi) (sd_above -
    sd_below)`` and ``(1 - 2 / pi) (sd_above - sd_below)^2 + sd_below sd_above``."""
    gap = sd_above - sd_below
    mean: np.ndarray = mode + _SQRT_2_OVER_PI * gap
    var: np.ndarray = (1.0 - 2.0 / math.pi) * gap * gap + sd_below * sd_above
    return mean, var


def two_piece_cdf(y: Any, mode: Any, sd_below: Any, sd_above: Any) -> np.ndarray:
    """``P(Y <= y)`` for the two-piece normal (broadcast, no checks): the half of
    ``N(mode, sd_below^2)`` below the mode with mass ``sd_below / (sd_below + sd_above)``,
    the half of ``N(mode, sd_above^2)`` above it with the rest."""
    u = np.subtract(y, mode)
    total = np.add(sd_below, sd_above)
    low = ndtr(np.minimum(u, 0.0) / sd_below)
    high = ndtr(np.maximum(u, 0.0) / sd_above)
    high -= 0.5
    out: np.ndarray = (2.0 * (low * sd_below + high * sd_above)) / total
    return out


def two_piece_sf(y: Any, mode: Any, sd_below: Any, sd_above: Any) -> np.ndarray:
    """``P(Y > y)``, as :func:`two_piece_cdf` (computed directly: exact in the upper tail)."""
    u = np.subtract(y, mode)
    total = np.add(sd_below, sd_above)
    low = ndtr(np.maximum(-u, 0.0) / sd_below)
    low -= 0.5
    high = ndtr(np.minimum(-u, 0.0) / sd_above)
    out: np.ndarray = (2.0 * (low * sd_below + high * sd_above)) / total
    return out


def two_piece_ppf(p: Any, mode: Any, sd_below: Any, sd_above: Any) -> np.ndarray:
    """The ``p``-quantile of the two-piece normal (broadcast, no checks; ``p`` in [0, 1])."""
    p_arr = np.asarray(p, dtype=float)
    w_below = np.divide(sd_below, np.add(sd_below, sd_above))
    w_above = 1.0 - w_below
    lower = p_arr < w_below
    q_low = ndtri(np.minimum(p_arr / (2.0 * w_below), 0.5))
    q_high = ndtri(np.minimum((1.0 - p_arr) / (2.0 * w_above), 0.5))
    out: np.ndarray = np.where(
        lower, np.add(mode, q_low * sd_below), np.subtract(mode, q_high * sd_above)
    )
    return out
