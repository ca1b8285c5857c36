"""The pouring application (Sec. V): plant, task, data, environment, perception.

- :mod:`uamcts.pouring.plant`: the simulated plant standing in for the robot.
- :mod:`uamcts.pouring.problem`: the pouring task as a problem for the engine.
- :mod:`uamcts.pouring.data`: random pours and the paper's data sets.
- :mod:`uamcts.pouring.env`: a Gymnasium environment, id ``uamcts/Pouring-v0``.
- :mod:`uamcts.pouring.oracle`: the noise-free plant as a model (``"oracle"`` in the registry).
"""

from uamcts.pouring.plant import (
    PlantConfig,
    PouringPlant,
    PourResult,
    default_action_grid,
    default_alpha_grid,
    default_d_grid,
)
from uamcts.pouring.problem import PouringProblem, PouringProblemConfig, action_grid

__all__ = [
    "PlantConfig",
    "PourResult",
    "PouringPlant",
    "PouringProblem",
    "PouringProblemConfig",
    "action_grid",
    "default_action_grid",
    "default_alpha_grid",
    "default_d_grid",
]
