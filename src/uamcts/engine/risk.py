"""Planning on belief states: the risk-aware planner's view of a problem.

The planner ``ua-risk`` (``docs/planners.md``) plans plain MCTS on :class:`RiskView`, a
problem whose state is the predictive distribution of the domain state after the pours
of a path rather than its point prediction. A belief is the location ``m`` of each state
component with the variance of its spread below and above it,
``(m, v_low, v_high)``, a state vector of length ``3 * d``. A transition predicts the
next location from the location and adds the step's variances to the path's (mean and
variance propagation with unit sensitivity of the next state to the current one):

    m' = f_hat(m, u),   v_low' = v_low + s_low(m, u)^2,   v_high' = v_high + s_high(m, u)^2

where ``(f_hat, s_low, s_high)`` is the domain's one-step predictive distribution
(:meth:`~uamcts.engine.problem.Problem.predictive`), a two-piece normal per component.
A transition is terminal when the domain's rule says so on the locations, or when the
probability of overshooting the goal irrecoverably exceeds ``delta`` (the chance
constraint: such a pour ends the plan with reward 0, which prunes it from the
search's preferred paths). A terminal transition within the constraint earns the
domain's goal reward times the probability that the state lands in the goal
(:meth:`~uamcts.engine.problem.Problem.risk_terms`).
"""

from __future__ import annotations

import numpy as np

from uamcts._two_piece import two_piece_cdf
from uamcts._validation import check_real
from uamcts.engine.problem import ModelOutputError, Problem

__all__ = ["RiskView", "box_probabilities"]


def box_probabilities(
    loc: np.ndarray,
    var_low: np.ndarray,
    var_high: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
    irreversible: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """``(p_goal, p_over)`` of a batch of beliefs ``(B, d)``, the components independent:
    ``p_goal`` the probability that every component lies in ``[low_i, high_i]``,
    ``p_over`` the probability that some component flagged ``irreversible`` lies above
    ``high_i`` (an excess that no later action can undo)."""
    sd_lo = np.sqrt(np.maximum(var_low, 1e-300))
    sd_hi = np.sqrt(np.maximum(var_high, 1e-300))
    f_low, f_high = two_piece_cdf(np.stack([low, high])[:, None, :], loc, sd_lo, sd_hi)
    p_goal = np.prod(np.clip(f_high - f_low, 0.0, 1.0), axis=1)
    p_over = 1.0 - np.prod(np.where(irreversible, f_high, 1.0), axis=1)
    return p_goal, np.clip(p_over, 0.0, 1.0)


class RiskView(Problem):
    """``problem`` on beliefs ``(m, v_low, v_high)`` (module docstring), for ``ua-risk``.

    ``delta`` in ``(0, 1]`` is the accepted probability of overshoot per pour (1: no
    constraint). The actions, the action space and the legality of actions are the
    problem's, read at the belief's location."""

    def __init__(self, problem: Problem, delta: float) -> None:
        self.base = problem
        self.delta = check_real("delta", delta, low=0.0, high=1.0, low_open=True)
        d = problem.state_dim
        self.d = d
        self.state_dim = 3 * d
        self.actions = problem.actions
        self.action_names = problem.action_names
        self.action_space = problem.action_space
        base_sampler = problem.action_sampler
        if base_sampler is not None:
            self.action_sampler = lambda states, rng: base_sampler(states[:, :d], rng)
        if problem.state_names is not None:
            names = tuple(problem.state_names)
            self.state_names = (
                names + tuple(f"v_low({n})" for n in names) + tuple(f"v_high({n})" for n in names)
            )

    def lift(self, state: np.ndarray) -> np.ndarray:
        """The belief of a measured state: its value, with no spread yet."""
        return np.concatenate([np.asarray(state, dtype=np.float64), np.zeros(2 * self.d)])

    def step(self, states: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The next beliefs, and as their MDE the total predictive variance of the step."""
        d = self.d
        mean, v_low, v_high = self.base.predictive(states[:, :d], actions)
        mean = np.asarray(mean, dtype=np.float64).reshape(states.shape[0], d)
        v_low = np.asarray(v_low, dtype=np.float64).reshape(mean.shape)
        v_high = np.asarray(v_high, dtype=np.float64).reshape(mean.shape)
        if not (np.isfinite(v_low).all() and np.isfinite(v_high).all()):
            raise ModelOutputError("the predictive variances must be finite")
        if (v_low < 0.0).any() or (v_high < 0.0).any():
            raise ModelOutputError("the predictive variances must be >= 0")
        nxt = np.concatenate([mean, states[:, d : 2 * d] + v_low, states[:, 2 * d :] + v_high], 1)
        return nxt, (v_low + v_high).sum(axis=1) / 2.0

    def reward_and_terminal(
        self, states: np.ndarray, actions: np.ndarray, next_states: np.ndarray, k: int
    ) -> tuple[np.ndarray, np.ndarray]:
        d = self.d
        loc = next_states[:, :d]
        _, terminal = self.base.reward_and_terminal(states[:, :d], actions, loc, k)
        value, p_over = self.base.risk_terms(
            loc, next_states[:, d : 2 * d], next_states[:, 2 * d :], k
        )
        cut = p_over > self.delta
        terminal = np.asarray(terminal, dtype=bool) | cut
        return np.where(terminal & ~cut, value, 0.0), terminal

    def is_terminal(
        self, states: np.ndarray, actions: np.ndarray, next_states: np.ndarray, k: int
    ) -> np.ndarray:
        return self.reward_and_terminal(states, actions, next_states, k)[1]

    def reward(
        self, states: np.ndarray, actions: np.ndarray, next_states: np.ndarray, k: int
    ) -> np.ndarray:
        return self.reward_and_terminal(states, actions, next_states, k)[0]

    def legal_mask(self, states: np.ndarray) -> np.ndarray | None:
        return self.base.legal_mask(states[:, : self.d])

    def describe_action(self, index: int) -> str:
        return self.base.describe_action(index)

    def describe_action_values(self, row: np.ndarray) -> str:
        return self.base.describe_action_values(row)
