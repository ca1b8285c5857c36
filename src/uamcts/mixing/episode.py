"""One closed-loop mixing episode: plan, pour, measure, repeat (``docs/mixing.md``).

From full bottles and an empty receiver: plan from the measured ``(level,
concentration)``, pour, measure, until the measured level reaches ``x_ref - tolerance`` or
``max_actions`` pours were made. Success: the *true* final state lies in the goal box. A
planned pour from a bottle the plant finds empty ends the episode as a failure with
``empty_bottle=True``; a measured state in which the task's ``legal_mask`` leaves no
bottle ends it with ``no_legal_action=True``. :func:`draw_mixing_targets` draws a trial's
targets (the same for every planner of the trial).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from uamcts._validation import check_int, check_real
from uamcts.engine.planner import Planner
from uamcts.mixing.plant import EmptyBottleError, MixingPlant, MixingPlantConfig
from uamcts.mixing.problem import MixingProblem, reachable_concentrations, reachable_levels
from uamcts.pouring.plant import SeedLike, make_rng
from uamcts.pouring.problem import X_REF_RANGE

__all__ = [
    "MixingEpisodeResult",
    "MixingStepRecord",
    "draw_mixing_targets",
    "run_mixing_episode",
]


def draw_mixing_targets(
    rng: SeedLike,
    plant: MixingPlantConfig,
    x_ref_range: tuple[float, float] = X_REF_RANGE,
) -> tuple[float, float]:
    """``(x_ref, y_ref)``: ``x_ref`` uniform on ``x_ref_range`` (within what the bottles
    reach), then ``y_ref`` uniform on the concentrations reachable at ``x_ref``."""
    _, top = reachable_levels(plant)
    lo = check_real("x_ref_range[0]", x_ref_range[0], low=0.0, high=top, low_open=True)
    hi = check_real("x_ref_range[1]", x_ref_range[1], low=lo, high=top)
    gen = make_rng(rng)
    x_ref = float(gen.uniform(lo, hi))
    c_lo, c_hi = reachable_concentrations(plant, x_ref)
    return x_ref, float(gen.uniform(c_lo, c_hi))


@dataclass(frozen=True)
class MixingStepRecord:
    """One executed pour: the measured state it was planned from, the action, the model's
    prediction and MDE for it, the true and measured state after it, the search effort."""

    step: int
    level_before: float
    concentration_before: float
    bottle: int
    alpha: float
    d: float
    predicted_level: float
    predicted_concentration: float
    mde: float
    true_level: float
    true_concentration: float
    measured_level: float
    measured_concentration: float
    iterations: int
    elapsed_s: float


@dataclass(frozen=True)
class MixingEpisodeResult:
    """The record of one episode. ``success`` judges the true final state (level within
    ``x_ref +- tolerance`` and concentration within ``y_ref +- tolerance_y``),
    ``success_measured`` the last measurement. ``empty_bottle``: the planner chose a
    bottle the plant found empty (the episode then ended, a failure); ``no_legal_action``:
    the measured state left no bottle to pour from (likewise)."""

    x_ref: float
    tolerance: float
    y_ref: float
    tolerance_y: float
    success: bool
    success_measured: bool
    n_actions: int
    final_true_level: float
    final_true_concentration: float
    final_measured_level: float
    final_measured_concentration: float
    hit_action_limit: bool
    empty_bottle: bool
    no_legal_action: bool
    steps: tuple[MixingStepRecord, ...] = field(default=())

    @property
    def actions(self) -> tuple[tuple[int, float, float], ...]:
        """The pours ``(bottle, alpha, d)``."""
        return tuple((s.bottle, s.alpha, s.d) for s in self.steps)

    @property
    def final_true_state(self) -> tuple[float, float]:
        return (self.final_true_level, self.final_true_concentration)

    @property
    def final_measured_state(self) -> tuple[float, float]:
        return (self.final_measured_level, self.final_measured_concentration)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["steps"] = [asdict(s) for s in self.steps]
        return d


def _in_box(cfg: Any, level: float, conc: float) -> bool:
    return abs(level - cfg.x_ref) <= cfg.tolerance and abs(conc - cfg.y_ref) <= cfg.tolerance_y


def run_mixing_episode(
    planner: Planner,
    task: MixingProblem,
    plant: MixingPlant,
    *,
    max_actions: int = 10,
    plant_seed: Any = None,
) -> MixingEpisodeResult:
    """Run one episode with ``planner`` on ``task`` (its config fixes the goal box)."""
    check_int("max_actions", max_actions, low=1)
    cfg = task.config
    state = plant.reset(seed=plant_seed)
    steps: list[MixingStepRecord] = []
    empty = stuck = False
    while state[0] < cfg.x_ref - cfg.tolerance and len(steps) < max_actions:
        here = np.asarray(state, dtype=np.float64)
        mask = task.legal_mask(here[None, :])
        if mask is not None and not mask.any():
            stuck = True
            break
        action, info = planner.plan(here)
        bottle, alpha, d = round(float(action[0])), float(action[1]), float(action[2])
        try:
            res = plant.pour(bottle, alpha, d)
        except EmptyBottleError:
            empty = True
            break
        pred, mde = task.step(here[None, :], np.asarray(action, dtype=np.float64)[None, :])
        steps.append(
            MixingStepRecord(
                step=len(steps),
                level_before=float(state[0]),
                concentration_before=float(state[1]),
                bottle=bottle,
                alpha=res.alpha,
                d=res.d,
                predicted_level=float(pred[0, 0]),
                predicted_concentration=float(pred[0, 1]),
                mde=float(mde[0]),
                true_level=res.true_level_pct,
                true_concentration=res.true_concentration,
                measured_level=res.measured_level_pct,
                measured_concentration=res.measured_concentration,
                iterations=int(getattr(info, "iterations", 0)),
                elapsed_s=float(getattr(info, "elapsed_s", 0.0)),
            )
        )
        state = (res.measured_level_pct, res.measured_concentration)
    true = plant.true_state()
    failed = empty or stuck
    return MixingEpisodeResult(
        x_ref=cfg.x_ref,
        tolerance=cfg.tolerance,
        y_ref=cfg.y_ref,
        tolerance_y=cfg.tolerance_y,
        success=not failed and _in_box(cfg, *true),
        success_measured=not failed and _in_box(cfg, *state),
        n_actions=len(steps),
        final_true_level=true[0],
        final_true_concentration=true[1],
        final_measured_level=float(state[0]),
        final_measured_concentration=float(state[1]),
        hit_action_limit=len(steps) >= max_actions and state[0] < cfg.x_ref - cfg.tolerance,
        empty_bottle=empty,
        no_legal_action=stuck,
        steps=tuple(steps),
    )
