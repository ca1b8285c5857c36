"""The pouring task with a stopwatch on its model call, for the benchmark's model
shares (``docs/performance.md``)."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from uamcts.pouring.task import PouringTask

__all__ = ["timed_task"]

_TIMED: type | None = None


def timed_task(model: Any, x_ref: float) -> PouringTask:
    """The pouring task (default settings, target ``x_ref``) with a stopwatch on its
    model call: ``task.model_s`` seconds inside :meth:`PouringTask.step` over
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
    task: PouringTask = _TIMED(model, PouringTaskConfig(x_ref=x_ref))
    return task
