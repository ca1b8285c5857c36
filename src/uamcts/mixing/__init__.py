"""The mixing task (issue #13): two bottles, water and a dye concentrate, one receiver;
state level and concentration (``docs/mixing.md``). Imports engine, models and pouring's
physics only."""

from uamcts.mixing.plant import (
    BOTTLES,
    EmptyBottleError,
    MixingPlant,
    MixingPlantConfig,
    MixingPourResult,
)
from uamcts.mixing.task import MIXING_MDE_KINDS, MixingTask, MixingTaskConfig

__all__ = [
    "BOTTLES",
    "MIXING_MDE_KINDS",
    "EmptyBottleError",
    "MixingPlant",
    "MixingPlantConfig",
    "MixingPourResult",
    "MixingTask",
    "MixingTaskConfig",
]
