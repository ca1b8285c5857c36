"""The seeds of a reproduction's episodes (``docs/defaults.md``, section "Experiment"):
every stream is a ``SeedSequence`` of the settings' seed, the trial and a tag, so that
every planner and model of a trial meets the same target and the same plant noise.
``settings`` is a reproduction's ``ReproduceSettings`` (typed ``Any``: this layer lies
below the experiments)."""

from __future__ import annotations

from typing import Any

import numpy as np

from uamcts.engine.config import PlannerConfig
from uamcts.engine.planner import Planner, make_planner
from uamcts.engine.registry import planner_seed_key

__all__ = ["episode_planner", "planner_seed", "trial_plant_seed", "trial_x_ref"]


def trial_x_ref(settings: Any, trial: int) -> float:
    """The target of a trial, the same for every planner and model."""
    rng = np.random.default_rng(np.random.SeedSequence([settings.seed, trial, 1]))
    return float(rng.uniform(settings.x_ref_low, settings.x_ref_high))


def trial_plant_seed(settings: Any, trial: int) -> np.random.SeedSequence:
    """The plant's noise stream of a trial, the same for every planner and model."""
    return np.random.SeedSequence([settings.seed, trial, 2])


def planner_seed(settings: Any, trial: int, size: int, planner: str) -> np.random.SeedSequence:
    """The planner's generator of one episode."""
    return np.random.SeedSequence([settings.seed, trial, 3, size, planner_seed_key(planner)])


def episode_planner(settings: Any, problem: Any, planner: str, trial: int, size: int) -> Planner:
    """The planner ``planner`` of one episode on ``problem``: the settings' planner
    parameters, its generator seeded by :func:`planner_seed`."""
    rng = np.random.default_rng(planner_seed(settings, trial, size, planner))
    return make_planner(planner, problem, rng=rng, **PlannerConfig.params_of(settings))
