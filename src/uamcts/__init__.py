"""uamcts: uncertainty-aware Monte Carlo Tree Search for planning with inaccurate models.

The planners of Faroni et al., "Uncertainty-aware Planning with Inaccurate Models
for Robotized Liquid Handling": MCTS, UA-MCTS-0, MCTS-inflated and UA-MCTS-1.

>>> import uamcts
>>> planner = uamcts.make_planner("ua-mcts-1", problem, iterations=500, rng=0)  # doctest: +SKIP
>>> action, info = planner.plan(state)  # doctest: +SKIP
"""

from uamcts.engine import (
    PLANNERS,
    ChildInfo,
    ModelOutputError,
    PlanInfo,
    Planner,
    PlannerConfig,
    Problem,
    Tree,
    make_planner,
    scores,
)

__version__ = "0.1.0"

__all__ = [
    "PLANNERS",
    "ChildInfo",
    "ModelOutputError",
    "PlanInfo",
    "Planner",
    "PlannerConfig",
    "Problem",
    "Tree",
    "__version__",
    "make_planner",
    "scores",
]
