"""One closed-loop mixing episode: plan, pour, measure, repeat (``docs/mixing.md``).

From full bottles and an empty receiver: plan from the measured ``(level,
concentration)``, pour, measure, until the measured level reaches ``x_ref - tolerance`` or
``max_actions`` pours were made. Success: the *true* final state lies in the goal box. A
planned pour from an empty bottle ends the episode as a failure with
``empty_bottle=True``. :func:`draw_mixing_targets` draws a trial's targets (the same for
every planner of the trial).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from uamcts._validation import check_int, check_real
from uamcts.engine.planner import Planner
from uamcts.mixing.plant import EmptyBottleError, MixingPlant, MixingPlantConfig
from uamcts.mixing.task import MixingTask, reachable_concentrations, reachable_levels
from uamcts.pouring.plant import SeedLike, make_rng

__all__ = ["MixingEpisodeResult", "draw_mixing_targets", "run_mixing_episode"]


def draw_mixing_targets(
    rng: SeedLike,
    plant: MixingPlantConfig,
    x_ref_range: tuple[float, float] = (20.0, 80.0),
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
class MixingEpisodeResult:
    """The record of one episode: the verdict on the true final state, the final
    measured and true states, the pours ``(bottle, alpha, d)`` and whether the planner
    chose an empty bottle."""

    success: bool
    n_actions: int
    final_true_state: tuple[float, float]
    final_measured_state: tuple[float, float]
    actions: tuple[tuple[int, float, float], ...]
    empty_bottle: bool
    hit_action_limit: bool


def run_mixing_episode(
    planner: Planner,
    task: MixingTask,
    plant: MixingPlant,
    *,
    max_actions: int = 10,
    plant_seed: Any = None,
) -> MixingEpisodeResult:
    """Run one episode with ``planner`` on ``task`` (its config fixes the goal box)."""
    check_int("max_actions", max_actions, low=1)
    cfg = task.config
    state = plant.reset(seed=plant_seed)
    actions: list[tuple[int, float, float]] = []
    empty = False
    while state[0] < cfg.x_ref - cfg.tolerance and len(actions) < max_actions:
        action, _ = planner.plan(np.asarray(state))
        bottle, alpha, d = round(float(action[0])), float(action[1]), float(action[2])
        try:
            res = plant.pour(bottle, alpha, d)
        except EmptyBottleError:
            empty = True
            break
        actions.append((bottle, alpha, d))
        state = (res.measured_level_pct, res.measured_concentration)
    true = plant.true_state()
    ok = (
        not empty
        and abs(true[0] - cfg.x_ref) <= cfg.tolerance
        and abs(true[1] - cfg.y_ref) <= cfg.tolerance_y
    )
    return MixingEpisodeResult(
        success=bool(ok),
        n_actions=len(actions),
        final_true_state=true,
        final_measured_state=state,
        actions=tuple(actions),
        empty_bottle=empty,
        hit_action_limit=len(actions) >= max_actions and state[0] < cfg.x_ref - cfg.tolerance,
    )
