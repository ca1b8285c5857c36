"""Domain-agnostic Monte Carlo Tree Search engine: tree, phases, budgets, planners.

Nothing here knows about pouring; a problem plugs in through :class:`Problem`.
"""

from uamcts.engine import scores
from uamcts.engine.planner import (
    PLANNERS,
    ChildInfo,
    PlanInfo,
    Planner,
    PlannerConfig,
    build_planner,
    make_planner,
)
from uamcts.engine.problem import ModelOutputError, Problem
from uamcts.engine.tree import Tree

__all__ = [
    "PLANNERS",
    "ChildInfo",
    "ModelOutputError",
    "PlanInfo",
    "Planner",
    "PlannerConfig",
    "Problem",
    "Tree",
    "build_planner",
    "make_planner",
    "scores",
]
