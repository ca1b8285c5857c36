"""One closed-loop pouring episode: plan, pour, measure, repeat (Sec. V-B, VI-A).

From a full bottle and an empty container with target ``x_ref``: plan from the
measured level, execute the action, measure, and repeat until the measured level
is at least ``x_ref - tolerance`` or ``max_actions`` actions were taken. Success: the
final level lies within ``x_ref +- tolerance``. Every step is recorded. The
choices behind these rules: ``docs/defaults.md`` ("Experiment").
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any, Protocol

import numpy as np

from uamcts._validation import check_int, check_real
from uamcts.engine.planner import Planner
from uamcts.pouring.problem import PouringProblem

__all__ = ["EpisodeResult", "PourExecutor", "StepRecord", "run_episode"]


class _PourOutcome(Protocol):
    @property
    def measured_level_pct(self) -> float: ...
    @property
    def true_level_pct(self) -> float: ...


class PourExecutor(Protocol):
    """What the episode runner drives: the simulated plant, or a robot."""

    def reset(self, seed: Any = None) -> float:
        """Bring a full bottle and an empty container; return the measured level."""
        ...

    def pour(self, alpha: float, d: float) -> _PourOutcome:
        """Execute one pour and report the levels."""
        ...


@dataclass(frozen=True)
class StepRecord:
    """One executed action of an episode."""

    step: int
    level_before: float
    alpha: float
    d: float
    predicted_level: float
    mde: float
    true_level: float
    measured_level: float
    iterations: int
    elapsed_s: float


@dataclass(frozen=True)
class EpisodeResult:
    """The record of one episode. ``success`` judges the true final level (the
    experimenter's ground truth); ``success_measured`` the last measurement."""

    x_ref: float
    tolerance: float
    success: bool
    success_measured: bool
    n_actions: int
    final_true_level: float
    final_measured_level: float
    hit_action_limit: bool
    steps: tuple[StepRecord, ...] = field(default=())

    @classmethod
    def judge(
        cls,
        x_ref: float,
        tolerance: float,
        steps: Sequence[StepRecord],
        final_true_level: float,
        final_measured_level: float,
        max_actions: int,
    ) -> EpisodeResult:
        """The verdict of an episode from its steps and final levels: success when the
        level ends within ``x_ref +- tolerance``; the action limit was hit when ``max_actions``
        actions left the measured level below ``x_ref - tolerance``."""
        return cls(
            x_ref=x_ref,
            tolerance=tolerance,
            success=abs(final_true_level - x_ref) <= tolerance,
            success_measured=abs(final_measured_level - x_ref) <= tolerance,
            n_actions=len(steps),
            final_true_level=final_true_level,
            final_measured_level=final_measured_level,
            hit_action_limit=len(steps) >= max_actions and final_measured_level < x_ref - tolerance,
            steps=tuple(steps),
        )

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["steps"] = [asdict(s) for s in self.steps]
        return d


def run_episode(
    planner: Planner,
    task: PouringProblem,
    plant: PourExecutor,
    *,
    max_actions: int = 10,
    plant_seed: Any = None,
    measure: Callable[[float], float] | None = None,
) -> EpisodeResult:
    """Run one episode with ``planner`` on ``task`` (which fixes ``x_ref`` and ``tolerance``).

    ``measure``, when given, replaces the plant's level measurement: it receives the
    true level and returns the measured one (for example a camera in the loop).
    """
    check_int("max_actions", max_actions, low=1)
    x_ref, tolerance = task.config.x_ref, task.config.tolerance
    check_real("x_ref", x_ref, low=0.0, high=100.0)
    level = float(plant.reset(seed=plant_seed))
    true_level = 0.0
    if measure is not None:
        level = float(measure(true_level))
    steps: list[StepRecord] = []
    while level < x_ref - tolerance and len(steps) < max_actions:
        action, info = planner.plan(np.array([level]))
        alpha, d = float(action[0]), float(action[1])
        pred, mde = task.predict(np.array([[level]]), action[None, :])
        out = plant.pour(alpha, d)
        true_level = float(out.true_level_pct)
        new_level = float(out.measured_level_pct) if measure is None else measure(true_level)
        steps.append(
            StepRecord(
                step=len(steps),
                level_before=level,
                alpha=alpha,
                d=d,
                predicted_level=float(pred[0]),
                mde=float(mde[0]),
                true_level=true_level,
                measured_level=float(new_level),
                iterations=info.iterations,
                elapsed_s=info.elapsed_s,
            )
        )
        level = float(new_level)
    return EpisodeResult.judge(x_ref, tolerance, steps, true_level, level, max_actions)
