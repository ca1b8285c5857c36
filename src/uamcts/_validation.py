"""Parameter checks shared by every layer.

Each check raises :class:`ValueError` (or :class:`TypeError` for a value of the
wrong kind) with a message that names the parameter, the allowed range and the
value received, in the manner of scikit-learn's parameter validation.
"""

from __future__ import annotations

import math
from numbers import Integral, Real
from typing import Any

import numpy as np

__all__ = ["check_array", "check_int", "check_real", "non_finite_text", "plain", "range_text"]


def plain(value: Any) -> str:
    """``value`` as a message shows it: a numpy scalar as the plain number (``nan``, ``3``,
    ``0.5``), not its repr (``np.float64(nan)``); anything else as ``repr``."""
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return repr(value)


def non_finite_text(what: str, values: Any) -> str:
    """``what`` (say, ``"problem.reward returned a non-finite reward"``) and which rows of
    the batch ``values`` (one row per entry of its first axis) hold NaN and which inf, at
    most five listed of each."""
    arr = np.asarray(values, dtype=np.float64)
    rows = arr.reshape(arr.shape[0], -1) if arr.ndim else arr.reshape(1, 1)
    parts = []
    for label, mask in (("NaN", np.isnan(rows)), ("inf", np.isinf(rows))):
        idx = np.flatnonzero(mask.any(axis=1))
        if idx.size:
            shown = ", ".join(str(int(i)) for i in idx[:5]) + (", ..." if idx.size > 5 else "")
            parts.append(f"{label} at row{'s' if idx.size > 1 else ''} {shown}")
    return f"{what}: {' and '.join(parts)} of a batch of {rows.shape[0]}"


def _num(v: float) -> str:
    return str(v) if isinstance(v, int) else f"{v:g}"


def range_text(low: float | None, high: float | None, low_open: bool, high_open: bool) -> str:
    """A range in words: ``"in [0, 1)"``, ``"> 0"``, ``"<= 5"`` (``"finite"``: no bound)."""
    if low is not None and high is not None:
        left = "(" if low_open else "["
        right = ")" if high_open else "]"
        return f"in {left}{_num(low)}, {_num(high)}{right}"
    if low is not None:
        return f"{'>' if low_open else '>='} {_num(low)}"
    if high is not None:
        return f"{'<' if high_open else '<='} {_num(high)}"
    return "finite"


def check_real(
    name: str,
    value: Any,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """Return ``value`` as a float after checking it is a finite real in range.

    ``low_open``/``high_open`` make the corresponding bound strict.
    """
    allowed = range_text(low, high, low_open, high_open)
    if isinstance(value, bool) or not isinstance(value, Real):
        raise TypeError(f"{name} must be a real number {allowed}, got {plain(value)}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be a finite number {allowed}, got {v!r}")
    if low is not None and (v < low or (low_open and v == low)):
        raise ValueError(f"{name} must be {allowed}, got {v!r}")
    if high is not None and (v > high or (high_open and v == high)):
        raise ValueError(f"{name} must be {allowed}, got {v!r}")
    return v


def check_int(name: str, value: Any, *, low: int | None = None, high: int | None = None) -> int:
    """Return ``value`` as an int after checking it is an integer in ``[low, high]``."""
    allowed = range_text(low, high, False, False)
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise TypeError(f"{name} must be an integer {allowed}, got {plain(value)}")
    v = int(value)
    if (low is not None and v < low) or (high is not None and v > high):
        raise ValueError(f"{name} must be an integer {allowed}, got {v!r}")
    return v


def check_array(
    name: str,
    value: Any,
    *,
    ndim: int | None = None,
    shape: tuple[int | None, ...] | None = None,
    finite: bool = True,
) -> np.ndarray:
    """Return ``value`` as a float64 array after checking its shape and values.

    ``shape`` may hold ``None`` for a free axis.
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be an array of real numbers, got {value!r}") from exc
    if ndim is not None and arr.ndim != ndim:
        raise ValueError(f"{name} must be a {ndim}-d array, got shape {arr.shape}")
    if shape is not None:
        ok = arr.ndim == len(shape) and all(
            want is None or want == got for want, got in zip(shape, arr.shape, strict=True)
        )
        if not ok:
            want_text = "(" + ", ".join("any" if s is None else str(s) for s in shape) + ")"
            raise ValueError(f"{name} must have shape {want_text}, got {arr.shape}")
    if finite and not np.all(np.isfinite(arr)):
        bad = np.flatnonzero(~np.isfinite(arr.ravel()))
        raise ValueError(
            f"{name} must contain only finite numbers; found {plain(arr.ravel()[bad[0]])} "
            f"at flat index {int(bad[0])} ({bad.size} non-finite value(s))"
        )
    return arr
