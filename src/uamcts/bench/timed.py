"""Any problem with a stopwatch on its model call, for the benchmark's model shares, and
the tally of timed searches (``docs/performance.md``).

:func:`timed_class` gives, for a :class:`~uamcts.engine.problem.Problem` class, a
subclass whose ``step`` adds its time and its calls to ``model_s`` and ``model_calls``
(nothing else changes: the same model calls, the same results); :func:`timed_task` is
the pouring task with it, :func:`timed_plan` one timed decision of a planner on any
such problem and :func:`timed_search` one on the timed pouring task.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from uamcts.pouring.problem import PouringProblem

__all__ = [
    "Tally",
    "timed_class",
    "timed_plan",
    "timed_search",
    "timed_task",
]

_TIMED: dict[type, type] = {}


def timed_class(cls: Any) -> Any:
    """The subclass of the problem class ``cls`` with a stopwatch on ``step``: an instance
    counts ``model_s`` (seconds inside ``step``) and ``model_calls``, both from 0. One
    class per ``cls``, made on first use."""
    timed = _TIMED.get(cls)
    if timed is None:

        def __init__(self: Any, *args: Any, **kwargs: Any) -> None:
            cls.__init__(self, *args, **kwargs)
            self.model_s = 0.0
            self.model_calls = 0

        def step(self: Any, states: np.ndarray, actions: np.ndarray) -> Any:
            t0 = time.perf_counter()
            out = cls.step(self, states, actions)
            self.model_s += time.perf_counter() - t0
            self.model_calls += 1
            return out

        timed = type(f"Timed{cls.__name__}", (cls,), {"__init__": __init__, "step": step})
        _TIMED[cls] = timed
    return timed


def timed_task(model: Any, x_ref: float, actions: str = "grid") -> PouringProblem:
    """The pouring task (default settings, target ``x_ref``, the ``actions`` space) with a
    stopwatch on its model call (:func:`timed_class`). (The pouring package is imported
    on first use, so that building the command line stays quick.)"""
    from uamcts.pouring.problem import PouringProblem, PouringProblemConfig

    task: PouringProblem = timed_class(PouringProblem)(
        model, PouringProblemConfig(x_ref=x_ref, actions=actions)
    )
    return task


def timed_plan(task: Any, planner: str, state: Any, rng: Any, **budget: Any) -> tuple:
    """One decision of ``planner`` from ``state`` on ``task``, an instance of a
    :func:`timed_class` (fresh: its stopwatch at 0): the arguments of :meth:`Tally.add`
    (iterations, seconds, seconds in the model, model calls, growing iterations and their
    seconds, tree size). ``budget``: ``seconds`` and/or ``iterations`` and other planner
    settings."""
    from uamcts.engine.planner import make_planner

    _, info = make_planner(planner, task, rng=rng, **budget).plan(np.asarray(state, dtype=float))
    return (
        info.iterations,
        info.elapsed_s,
        task.model_s,
        task.model_calls,
        info.growth_iterations,
        info.growth_s,
        info.tree_size,
    )


def timed_search(
    model: Any,
    planner: str,
    x_ref: float,
    level: float,
    rng: Any,
    *,
    actions: str = "grid",
    **budget: Any,
) -> tuple:
    """:func:`timed_plan` on the timed pouring task (target ``x_ref``, the ``actions``
    space) from ``level``."""
    task = timed_task(model, x_ref, actions=actions)
    return timed_plan(task, planner, np.array([level]), rng, **budget)


@dataclass
class Tally:
    """Sums over timed searches: iterations, seconds, seconds inside the model, model
    calls, the iterations that grew the tree with their seconds, and the tree sizes."""

    iterations: int = 0
    seconds: float = 0.0
    model_s: float = 0.0
    model_calls: int = 0
    growth_iterations: int = 0
    growth_s: float = 0.0
    nodes: int = 0
    searches: int = 0

    def add(
        self,
        iterations: int,
        seconds: float,
        model_s: float,
        calls: int,
        growth_iterations: int = 0,
        growth_s: float = 0.0,
        nodes: int = 0,
    ) -> None:
        self.iterations += iterations
        self.seconds += seconds
        self.model_s += model_s
        self.model_calls += calls
        self.growth_iterations += growth_iterations
        self.growth_s += growth_s
        self.nodes += nodes
        self.searches += 1

    @property
    def rate(self) -> float:
        """Iterations per second."""
        return self.iterations / self.seconds if self.seconds > 0 else float("nan")

    @property
    def share(self) -> float:
        """The model's share of the search time."""
        return self.model_s / self.seconds if self.seconds > 0 else float("nan")

    @property
    def growth_share(self) -> float:
        """The model's share of the growing iterations' time."""
        return self.model_s / self.growth_s if self.growth_s > 0 else float("nan")

    @property
    def growth_rate(self) -> float:
        """Growing iterations per second of their own time."""
        return self.growth_iterations / self.growth_s if self.growth_s > 0 else float("nan")
