"""The planners' part of a reproduction's settings (:class:`PlannerParameters`)."""

from __future__ import annotations

from dataclasses import dataclass

from uamcts._params import check_ranges, setting
from uamcts.engine.config import MAX_K_ACTION, PlannerConfig

__all__ = ["PlannerParameters"]

_PLANNER = PlannerConfig()


@dataclass(frozen=True)
class PlannerParameters:
    """The planners' part of a reproduction's settings: the parameters of
    :class:`~uamcts.engine.config.PlannerConfig` besides the budget (the run's)."""

    h: float = setting(_PLANNER.h, help="sigmoid steepness of Alg. 3", low=0.0)
    tau: float = setting(_PLANNER.tau, help="softmax temperature (eq. 4)", low=0.0, low_open=True)
    w: float = setting(_PLANNER.w, help="MCTS-inflated's inflation factor", low=0.0)
    c_uct: float = setting(
        _PLANNER.c_uct, help="UCT exploration constant c of eq. 3, > 0", low=0.0, low_open=True
    )
    k_action: float = setting(
        _PLANNER.k_action,
        help="with --actions continuous: a node visited N times has at most "
        f"ceil(k N^alpha) actions; k > 0 (default {_PLANNER.k_action:g})",
        low=0.0,
        high=MAX_K_ACTION,
        low_open=True,
        cli_default=False,
        omit=lambda s: s.actions != "continuous",  # the grid's actions are fixed
    )
    alpha_action: float = setting(
        _PLANNER.alpha_action,
        help="with --actions continuous: the widening exponent alpha, in (0, 1) (default "
        f"{_PLANNER.alpha_action:g})",
        low=0.0,
        high=1.0,
        low_open=True,
        high_open=True,
        cli_default=False,
        omit=lambda s: s.actions != "continuous",
    )
    max_depth: int = setting(
        _PLANNER.max_depth,
        help="depth limit of the tree and the rollouts, >= 1",
        integer=True,
        low=1,
    )
    n_rollouts: int = setting(
        _PLANNER.n_rollouts, help="UA-MCTS-0's rollouts per simulation, >= 1", integer=True, low=1
    )
    gamma: float = setting(
        _PLANNER.gamma,
        help="UA-MCTS-0's discount of the rollout uncertainty and of the backup, in (0, 1]",
        low=0.0,
        high=1.0,
        low_open=True,
    )

    def __post_init__(self) -> None:
        check_ranges(self)
