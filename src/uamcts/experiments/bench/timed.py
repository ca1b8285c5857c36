"""The pouring task with a stopwatch on its model call, for the benchmark's model
shares, and the tally of timed searches (``docs/performance.md``)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from uamcts.pouring.task import PouringTask

__all__ = ["Tally", "timed_search", "timed_task"]

_TIMED: type | None = None


def timed_task(model: Any, x_ref: float, actions: str = "grid") -> PouringTask:
    """The pouring task (default settings, target ``x_ref``, the ``actions`` space) with a
    stopwatch on its model call: ``task.model_s`` seconds inside :meth:`PouringTask.step` over
    ``task.model_calls`` calls. (The pouring package is imported on first use, so
    that building the command line stays quick.)"""
    global _TIMED
    from uamcts.pouring.task import PouringTask, PouringTaskConfig

    if _TIMED is None:

        class TimedPouringTask(PouringTask):
            def __init__(self, model: Any, config: PouringTaskConfig) -> None:
                super().__init__(model, config)
                self.model_s = 0.0
                self.model_calls = 0

            def step(
                self, states: np.ndarray, actions: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray]:
                t0 = time.perf_counter()
                out = super().step(states, actions)
                self.model_s += time.perf_counter() - t0
                self.model_calls += 1
                return out

        _TIMED = TimedPouringTask
    task: PouringTask = _TIMED(model, PouringTaskConfig(x_ref=x_ref, actions=actions))
    return task


def timed_search(
    model: Any,
    planner: str,
    x_ref: float,
    level: float,
    rng: Any,
    *,
    actions: str = "grid",
    **budget: Any,
) -> tuple[tuple[int, float, float, int, int, float], Any]:
    """One decision of ``planner`` from ``level`` on the timed task: ``(counts, info)``,
    ``counts`` the arguments of :meth:`Tally.add` (iterations, seconds, seconds in the
    model, model calls, growing iterations and their seconds), ``info`` the planner's
    search info. ``budget``: ``seconds`` and/or ``iterations``."""
    from uamcts.engine.planner import make_planner

    task: Any = timed_task(model, x_ref, actions=actions)
    _, info = make_planner(planner, task, rng=rng, **budget).plan(np.array([level]))
    counts = (
        info.iterations,
        info.elapsed_s,
        task.model_s,
        task.model_calls,
        info.growth_iterations,
        info.growth_s,
    )
    return counts, info


@dataclass
class Tally:
    """Sums over timed searches: iterations, seconds, seconds inside the model, model
    calls, and the iterations that grew the tree with their seconds."""

    iterations: int = 0
    seconds: float = 0.0
    model_s: float = 0.0
    model_calls: int = 0
    growth_iterations: int = 0
    growth_s: float = 0.0

    def add(
        self,
        iterations: int,
        seconds: float,
        model_s: float,
        calls: int,
        growth_iterations: int = 0,
        growth_s: float = 0.0,
    ) -> None:
        self.iterations += iterations
        self.seconds += seconds
        self.model_s += model_s
        self.model_calls += calls
        self.growth_iterations += growth_iterations
        self.growth_s += growth_s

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
