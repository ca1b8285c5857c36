"""Small problems for demonstrations, tests and the README.

:class:`ToyFillProblem` is a one-dimensional "fill to a window" problem with the
same sparse reward shape as the pouring task: each action adds a fixed amount to
the level, the plan ends when the predicted level reaches the lower edge of the
window (or the depth exceeds ``n_max``), and it earns ``1 + 1/(k+1)`` if it ends
at or below the upper edge. Each action has its own, state-independent MDE, so a
problem can make an attractive action untrustworthy. :class:`ToyFillBox` is the same
problem on a continuous action ``delta`` in an interval (progressive widening).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from uamcts._validation import check_array, check_int, check_real
from uamcts.engine.actions import ActionBox
from uamcts.engine.problem import Problem

__all__ = ["ToyFillBox", "ToyFillProblem", "trap_problem"]


class ToyFillProblem(Problem):
    """Level ``x``; action ``i`` predicts ``x + delta[i]`` with MDE ``mde[i]``.

    Terminal at depth ``k`` when ``x_next >= low`` or ``k > n_max``; the reward of a
    terminal transition is ``1 + 1/(k+1)`` if ``x_next <= high``, else 0.
    """

    state_names = ("x",)
    action_names = ("delta",)

    def __init__(
        self,
        delta: Sequence[float],
        mde: Sequence[float],
        low: float,
        high: float,
        n_max: int = 10,
    ) -> None:
        self.delta = check_array("delta", delta, ndim=1)
        self.mde_values = check_array("mde", mde, shape=(self.delta.size,))
        if self.delta.size == 0:
            raise ValueError("delta must hold at least one action")
        if (self.mde_values < 0).any():
            raise ValueError("mde must be >= 0 for every action")
        self.low = check_real("low", low)
        self.high = check_real("high", high, low=self.low)
        self.n_max = check_int("n_max", n_max, low=0)
        if np.unique(self.delta).size != self.delta.size:
            raise ValueError("delta must hold distinct values (one action per amount)")
        self.actions = self.delta[:, None].copy()
        order = np.argsort(self.delta)
        self._sorted_delta = self.delta[order]
        self._sorted_mde = self.mde_values[order]

    def step(self, states: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # Actions arrive as rows of the table, so each one's MDE is looked up by value.
        idx = np.searchsorted(self._sorted_delta, actions[:, 0])
        return states + actions, self._sorted_mde[idx]

    def is_terminal(
        self, states: np.ndarray, actions: np.ndarray, next_states: np.ndarray, k: int
    ) -> np.ndarray:
        return (next_states[:, 0] >= self.low) | (k > self.n_max)

    def reward(
        self, states: np.ndarray, actions: np.ndarray, next_states: np.ndarray, k: int
    ) -> np.ndarray:
        done = self.is_terminal(states, actions, next_states, k)
        ok = next_states[:, 0] <= self.high
        return np.where(done & ok, 1.0 + 1.0 / (k + 1.0), 0.0)


def trap_problem() -> ToyFillProblem:
    """The uncertainty trap: reach ``[8, 12]`` from 0.

    ``+10`` lands in the window in one action (reward 2) but its model is untrusted
    (MDE 5); ``+5`` is modelled exactly (MDE 0) and needs two actions (reward 1.5);
    ``+1`` is exact but slow. Plain MCTS takes ``+10``; the uncertainty-aware
    planners take ``+5`` (MCTS-inflated because ``10 + w * 5`` overshoots).
    """
    return ToyFillProblem(delta=[1.0, 5.0, 10.0], mde=[0.0, 0.0, 5.0], low=8.0, high=12.0)


class ToyFillBox(ToyFillProblem):
    """:class:`ToyFillProblem` with a continuous action ``delta`` in ``[delta_low,
    delta_high]``: the model predicts ``x + delta`` with MDE
    ``mde_slope * max(delta - trusted, 0)`` (large amounts are untrusted)."""

    def __init__(
        self,
        delta_low: float,
        delta_high: float,
        low: float,
        high: float,
        n_max: int = 10,
        trusted: float = 0.0,
        mde_slope: float = 0.0,
        sampler: object = None,
    ) -> None:
        lo = check_real("delta_low", delta_low)
        hi = check_real("delta_high", delta_high, low=lo, low_open=True)
        super().__init__([lo, hi], [0.0, 0.0], low, high, n_max)
        self.trusted = check_real("trusted", trusted)
        self.mde_slope = check_real("mde_slope", mde_slope, low=0.0)
        self.action_space = ActionBox((lo,), (hi,), names=("delta",))
        self.action_sampler = sampler

    def step(self, states: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        mde = self.mde_slope * np.maximum(actions[:, 0] - self.trusted, 0.0)
        return states + actions, mde
