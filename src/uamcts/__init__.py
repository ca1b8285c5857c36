"""uamcts: uncertainty-aware Monte Carlo Tree Search for planning with inaccurate models.

The planners of Faroni et al., "Uncertainty-aware Planning with Inaccurate Models
for Robotized Liquid Handling": MCTS, UA-MCTS-0, MCTS-inflated and UA-MCTS-1, and any
planner registered with :func:`register_planner` (``docs/architecture.md``). The top
level re-exports the engine's public names, and :func:`setting`, with which a planner
declares a hyperparameter of its own (``PlannerSpec.parameters``).

>>> import uamcts
>>> planner = uamcts.make_planner("ua-mcts-1", problem, iterations=500, rng=0)  # doctest: +SKIP
>>> action, info = planner.plan(state)  # doctest: +SKIP
"""

from uamcts import engine as _engine
from uamcts._params import setting
from uamcts.engine import *  # noqa: F403

__version__ = "0.1.0"

__all__ = [*_engine.__all__, "__version__", "setting"]
