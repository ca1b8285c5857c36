"""Continuous action spaces: a box of actions and the samplers that propose new ones.

A problem whose :attr:`~uamcts.engine.problem.Problem.action_space` is an :class:`ActionBox`
is planned on with progressive widening (``docs/planners.md``, "Continuous actions"):
a node's children are actions drawn from the problem's sampler, a few more each time the
node is visited. A sampler is any callable ``sampler(states, rng) -> actions`` that
returns one action per row of ``states`` (shape ``(B, action_dim)``) from the numpy
``Generator`` it is given; :class:`UniformBoxSampler` (uniform over the box) is the
default. Every sampled batch is checked (:func:`check_sampled`): an action outside the
box, of the wrong shape or not finite is refused with the sampler's name.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from uamcts.engine.problem import ModelOutputError

__all__ = ["ActionBox", "ActionSampler", "UniformBoxSampler", "check_sampled", "sampler_name"]

#: What a sampler is: ``(states (B, state_dim), rng) -> actions (B, action_dim)``.
ActionSampler = Callable[[np.ndarray, np.random.Generator], Any]


@dataclass(frozen=True)
class ActionBox:
    """The actions ``low <= u <= high`` (component-wise, both ends included).

    Attributes:
        low, high: the bounds, one per action component, ``low < high``, finite.
        names: optional names of the components (tree printers use them).
    """

    low: tuple[float, ...]
    high: tuple[float, ...]
    names: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        lo = _bounds("low", self.low)
        hi = _bounds("high", self.high)
        if lo.size != hi.size:
            raise ValueError(
                f"ActionBox: low has {lo.size} components and high {hi.size}; they must match"
            )
        if not (lo < hi).all():
            i = int(np.flatnonzero(~(lo < hi))[0])
            raise ValueError(
                f"ActionBox: low must be < high in every component, component {i} has "
                f"low {lo[i]:g} and high {hi[i]:g}"
            )
        object.__setattr__(self, "low", tuple(float(x) for x in lo))
        object.__setattr__(self, "high", tuple(float(x) for x in hi))
        if self.names is not None:
            names = tuple(self.names)
            if len(names) != lo.size or not all(isinstance(n, str) for n in names):
                raise ValueError(f"ActionBox: names must be {lo.size} strings, got {self.names!r}")
            object.__setattr__(self, "names", names)

    @property
    def dim(self) -> int:
        """The number of action components."""
        return len(self.low)

    @property
    def low_array(self) -> np.ndarray:
        """``low`` as a read-only float array."""
        return self._arrays()[0]

    @property
    def high_array(self) -> np.ndarray:
        """``high`` as a read-only float array."""
        return self._arrays()[1]

    def _arrays(self) -> tuple[np.ndarray, np.ndarray]:
        cached = self.__dict__.get("_cached_arrays")
        if cached is None:
            lo = np.asarray(self.low, dtype=np.float64)
            hi = np.asarray(self.high, dtype=np.float64)
            lo.flags.writeable = False
            hi.flags.writeable = False
            cached = (lo, hi)
            object.__setattr__(self, "_cached_arrays", cached)
        return cached

    def contains(self, actions: np.ndarray) -> np.ndarray:
        """Whether each row of ``actions`` lies inside the box."""
        a = np.asarray(actions, dtype=np.float64)
        return np.asarray(((a >= self.low_array) & (a <= self.high_array)).all(axis=-1))


def _bounds(name: str, value: Sequence[float]) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"ActionBox: {name} must be a sequence of real numbers") from exc
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"ActionBox: {name} must be a non-empty 1-d sequence, got {value!r}")
    if not np.isfinite(arr).all():
        raise ValueError(f"ActionBox: {name} must be finite, got {value!r}")
    return arr


class UniformBoxSampler:
    """Actions drawn uniformly from a box, independently of the state."""

    def __init__(self, box: ActionBox) -> None:
        if not isinstance(box, ActionBox):
            raise TypeError(f"UniformBoxSampler takes an ActionBox, got {type(box).__name__}")
        self.box = box
        self._low = box.low_array
        self._high = box.high_array
        self._width = box.high_array - box.low_array

    def __call__(self, states: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        u = rng.random((states.shape[0], self._low.size))
        # low + width * [0, 1) stays inside the box; the clip guards the rounding of the sum.
        out = self._width * u
        out += self._low
        return np.minimum(out, self._high, out=out)

    def __repr__(self) -> str:
        return f"UniformBoxSampler(low={list(self.box.low)}, high={list(self.box.high)})"


def sampler_name(sampler: Any) -> str:
    """A readable name of a sampler for error messages."""
    name = getattr(sampler, "__qualname__", None)
    if isinstance(name, str):
        return name
    if type(sampler).__repr__ is not object.__repr__:
        return repr(sampler)
    return type(sampler).__name__


def check_sampled(sampler: Any, out: Any, box: ActionBox, n: int) -> np.ndarray:
    """The batch ``out`` that ``sampler`` returned for ``n`` states, as a float array of
    shape ``(n, box.dim)``; :class:`~uamcts.engine.problem.ModelOutputError` naming the
    sampler for a wrong shape, a NaN or infinite value, or an action outside the box."""
    arr = out if isinstance(out, np.ndarray) and out.dtype == np.float64 else None
    # The fast path: a NaN or an infinity fails one of the two comparisons.
    if (
        arr is not None
        and arr.shape == (n, box.dim)
        and (arr >= box.low_array).all()
        and (arr <= box.high_array).all()
    ):
        return arr
    return _refuse_sampled(sampler, out, box, n)


def _refuse_sampled(sampler: Any, out: Any, box: ActionBox, n: int) -> np.ndarray:
    """:func:`check_sampled` off its fast path: convert, or say what is wrong."""
    who = f"action sampler {sampler_name(sampler)}"
    try:
        arr = np.asarray(out, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ModelOutputError(f"{who} returned {type(out).__name__}, not an array") from exc
    if arr.shape != (n, box.dim):
        raise ModelOutputError(
            f"{who} returned shape {arr.shape}; expected ({n}, {box.dim}): one action per state"
        )
    if not np.isfinite(arr).all():
        raise ModelOutputError(f"{who} returned a non-finite action (NaN or inf)")
    inside = box.contains(arr)
    if not inside.all():
        bad = arr[int(np.flatnonzero(~inside)[0])]
        raise ModelOutputError(
            f"{who} returned the action {[float(x) for x in bad]} outside the box "
            f"low {list(box.low)}, high {list(box.high)}"
        )
    return arr
