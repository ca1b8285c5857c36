"""The planners, registered by name (``docs/planners.md``).

They share the loop of Alg. 1 and differ only in the phase strategies below: the
paper's four, MCTS (eq. 3), UA-MCTS-0 (Kohankhaki et al., AAAI 2024), MCTS-inflated
(Sec. VI-A) and UA-MCTS-1 (eq. 4, Alg. 2 and Alg. 3), and ours, UA-risk: MCTS on the
problem's beliefs (:mod:`uamcts.engine.risk`). Each also names the widening strategy
that replaces its expansion on a continuous action space (the paper's Remark 2).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from uamcts._params import setting
from uamcts.engine.config import PlannerConfig
from uamcts.engine.registry import Phases, PlannerSpec, register_planner
from uamcts.engine.risk import RiskView
from uamcts.engine.strategies import (
    FullExpansion,
    InflatedModelStep,
    ModelStep,
    SigmoidExpansion,
    SumBackup,
    UA0Backup,
    UA0Expansion,
    UA0Rollout,
    UA0Selection,
    UCTSelection,
    UncertaintyAwareSelection,
    UniformRollout,
)
from uamcts.engine.widening import PlainWidening, SigmoidWidening, UA0Widening

__all__: list[str] = []


def _mcts(cfg: PlannerConfig) -> Phases:
    return Phases(
        ModelStep(),
        UCTSelection(cfg.c_uct),
        FullExpansion(),
        UniformRollout(),
        SumBackup(),
        widening=PlainWidening(),
    )


def _ua_mcts_0(cfg: PlannerConfig) -> Phases:
    return Phases(
        ModelStep(),
        UA0Selection(cfg.c_uct, cfg.tau),
        UA0Expansion(cfg.tau),
        UA0Rollout(cfg.n_rollouts, cfg.tau, cfg.gamma),
        UA0Backup(cfg.tau, cfg.gamma),
        expand_root_first=True,
        widening=UA0Widening(cfg.tau),
    )


def _mcts_inflated(cfg: PlannerConfig) -> Phases:
    return Phases(
        InflatedModelStep(cfg.w),
        UCTSelection(cfg.c_uct),
        FullExpansion(),
        UniformRollout(),
        SumBackup(),
        widening=PlainWidening(),
    )


def _ua_mcts_1(cfg: PlannerConfig) -> Phases:
    return Phases(
        ModelStep(),
        UncertaintyAwareSelection(cfg.c_uct, cfg.tau),
        SigmoidExpansion(cfg.h),
        UniformRollout(),
        SumBackup(),
        widening=SigmoidWidening(cfg.h),
    )


@dataclass(frozen=True)
class RiskParameters:
    """The hyperparameter UA-risk declares of its own."""

    delta: float = setting(
        0.1,
        help="ua-risk: the accepted probability of overshooting the goal with a pour, in "
        "(0, 1] (1: no constraint)",
        low=0.0,
        high=1.0,
        low_open=True,
        why="a probability; 0 would forbid every pour",
    )


def _ua_risk(cfg: PlannerConfig) -> Phases:
    delta = cfg.own["delta"]
    return replace(_mcts(cfg), view=lambda problem: RiskView(problem, delta))


#: Log-uniform bounds of the tuning study (``uamcts tune``, ``docs/results.md``): wide,
#: a decade or more on each side of the paper's values (c_uct sqrt 2, tau 0.1, h 10, w 2).
C_UCT = (0.05, 10.0)
TAU = (1e-3, 100.0)
H = (0.01, 1000.0)
W = (1e-3, 10.0)
#: The widening parameters every planner reads on a continuous action space.
WIDEN = ("k_action", "alpha_action")

for _spec in (
    PlannerSpec(
        "mcts", "MCTS", _mcts, ("c_uct", *WIDEN),
        "nothing: UCT (eq. 3), full expansion, uniform rollouts", paper=True,
        search_space={"c_uct": C_UCT},
    ),
    PlannerSpec(
        "ua-mcts-0", "UA-MCTS-0", _ua_mcts_0, ("c_uct", "tau", "n_rollouts", "gamma", *WIDEN),
        "all four phases weighted by the MDE (Kohankhaki et al., AAAI 2024)",
        paper=True, search_space={"tau": TAU},
    ),
    PlannerSpec(
        "mcts-inflated", "MCTS-inflated", _mcts_inflated, ("c_uct", "w", *WIDEN),
        "the model step is f(x, u) + w * MDE(x, u)", paper=True,
        search_space={"w": W},
    ),
    PlannerSpec(
        "ua-mcts-1", "UA-MCTS-1", _ua_mcts_1, ("c_uct", "tau", "h", *WIDEN),
        "selection by eq. 4, expansion by Alg. 3 (the paper's)", paper=True,
        search_space={"h": H, "tau": TAU, "c_uct": C_UCT},
    ),
    PlannerSpec(
        "ua-risk", "UA-risk", _ua_risk, ("c_uct", *WIDEN),
        "MCTS on the predicted level's distribution: the chance of landing in the goal, "
        "overshoot at most delta", parameters=RiskParameters, calibrated=True,
        search_space={"delta": (0.01, 1.0), "c_uct": C_UCT},
    ),
):  # fmt: skip
    register_planner(_spec)
