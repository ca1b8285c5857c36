"""uamcts: uncertainty-aware Monte Carlo Tree Search for planning with inaccurate models.

The planners of Faroni et al., "Uncertainty-aware Planning with Inaccurate Models
for Robotized Liquid Handling": MCTS, UA-MCTS-0, MCTS-inflated and UA-MCTS-1, and any
planner registered with :func:`register_planner` (``docs/architecture.md``).

>>> import uamcts
>>> planner = uamcts.make_planner("ua-mcts-1", problem, iterations=500, rng=0)  # doctest: +SKIP
>>> action, info = planner.plan(state)  # doctest: +SKIP
"""

from uamcts.engine import (
    ROOT,
    ChildInfo,
    ModelOutputError,
    Phases,
    PlanInfo,
    Planner,
    PlannerConfig,
    PlannerSpec,
    Problem,
    Tree,
    get_planner_spec,
    make_planner,
    planner_names,
    register_planner,
    scores,
)

__version__ = "0.1.0"

__all__ = [
    "ROOT",
    "ChildInfo",
    "ModelOutputError",
    "Phases",
    "PlanInfo",
    "Planner",
    "PlannerConfig",
    "PlannerSpec",
    "Problem",
    "Tree",
    "__version__",
    "get_planner_spec",
    "make_planner",
    "planner_names",
    "register_planner",
    "scores",
]
