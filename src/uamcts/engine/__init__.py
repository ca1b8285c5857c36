"""The domain-agnostic search engine: problem interface, tree, phase strategies,
planner loop, budgets and the planner registry (``docs/architecture.md``).

Nothing here knows about pouring; a problem plugs in through :class:`Problem` (with a
finite action table, or a continuous :class:`ActionBox`), a planner through
:func:`register_planner`.
"""

from uamcts.engine import planners as _builtin_planners  # registers the paper's four
from uamcts.engine import scores
from uamcts.engine.actions import ActionBox, UniformBoxSampler
from uamcts.engine.config import ChildInfo, PlanInfo, PlannerConfig
from uamcts.engine.planner import Planner, build_planner, make_planner
from uamcts.engine.problem import ModelOutputError, Problem
from uamcts.engine.registry import (
    Phases,
    PlannerSpec,
    get_planner_spec,
    planner_names,
    register_planner,
    unregister_planner,
)
from uamcts.engine.tree import ROOT, Tree

del _builtin_planners

__all__ = [
    "ROOT",
    "ActionBox",
    "ChildInfo",
    "ModelOutputError",
    "Phases",
    "PlanInfo",
    "Planner",
    "PlannerConfig",
    "PlannerSpec",
    "Problem",
    "Tree",
    "UniformBoxSampler",
    "build_planner",
    "get_planner_spec",
    "make_planner",
    "planner_names",
    "register_planner",
    "scores",
    "unregister_planner",
]
