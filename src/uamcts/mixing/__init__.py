"""The mixing task: two bottles, water and a dye concentrate, one receiver;
state level and concentration (``docs/mixing.md``). Imports engine, models and pouring's
physics only.

- :mod:`uamcts.mixing.plant`, :mod:`uamcts.mixing.problem`, :mod:`uamcts.mixing.data`,
  :mod:`uamcts.mixing.episode`; :mod:`uamcts.mixing.env` (``uamcts/Mixing-v0``, imported
  on demand as the pouring environment is).
- :mod:`uamcts.mixing.model`: ``PerOutputGP``, registered as ``"mixing-gp"``, and
  :mod:`uamcts.mixing.oracle`: ``MixingPlantModel``, the noise-free plant, registered as
  ``"mixing-oracle"`` (both declared in the model registry, imported on first use).
- :mod:`uamcts.mixing.camera`: ``camera_concentration_sensor`` (Beer-Lambert; imported on
  demand, it needs OpenCV).
"""

from uamcts.mixing.plant import (
    BOTTLES,
    EmptyBottleError,
    MixingPlant,
    MixingPlantConfig,
    MixingPourResult,
)
from uamcts.mixing.problem import MIXING_MDE_KINDS, MixingProblem, MixingProblemConfig

__all__ = [
    "BOTTLES",
    "MIXING_MDE_KINDS",
    "EmptyBottleError",
    "MixingPlant",
    "MixingPlantConfig",
    "MixingPourResult",
    "MixingProblem",
    "MixingProblemConfig",
]
