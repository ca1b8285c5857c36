"""The problem interface the search engine plans on.

The paper (Sec. IV-A) builds MCTS on three problem-dependent functions (the
legal actions of a state, a terminal-state checker and a reward) plus a model
``x_{k+1} = f_hat(x_k, u_k)`` with its model deviation estimate
``MDE(x_k, u_k)``. :class:`Problem` carries exactly those four, batched: every
method takes many states at once, so a search evaluates the model for all the
children of a node, or for all the rollouts of a simulation, in one call.

Actions are rows of a fixed finite table ``actions`` (shape ``(A, action_dim)``);
:meth:`Problem.legal_mask` may forbid some of them in some states. A problem with a
continuous action space sets :attr:`Problem.action_space` to an
:class:`~uamcts.engine.actions.ActionBox` instead: the planners then grow each node's
children by progressive widening, with actions from :attr:`Problem.action_sampler`
(uniform over the box by default; ``docs/planners.md``). Terminal
checks and rewards are functions of a *transition* ``(x_k, u_k, x_{k+1})`` and
of its depth ``k`` (the number of actions taken before it in the plan), because
the pouring task defines both on the predicted next level and on ``k``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from uamcts.engine.actions import ActionBox

__all__ = ["ModelOutputError", "Problem"]


class ModelOutputError(ValueError):
    """A problem's model, reward or terminal function returned unusable output."""


class Problem(ABC):
    """A planning problem: an action table, a batched model, a reward, a terminal check.

    Subclasses set :attr:`actions` (and optionally :attr:`action_names`) and
    implement :meth:`step`, :meth:`is_terminal` and :meth:`reward`; they may
    override :meth:`legal_mask`. States are float vectors of length
    :attr:`state_dim`; batches are 2-d arrays with one row per state.
    """

    #: Finite action table, shape ``(A, action_dim)``; row ``i`` is action ``i``.
    actions: np.ndarray
    #: Length of a state vector.
    state_dim: int = 1
    #: Optional names for the columns of an action (used by tree printers).
    action_names: tuple[str, ...] | None = None
    #: Optional names for the components of a state.
    state_names: tuple[str, ...] | None = None
    #: A continuous action space: every action inside this box is legal, and the planners
    #: search it by progressive widening (``actions`` and ``legal_mask`` are then unused).
    #: ``None`` (the default): the finite table ``actions``.
    action_space: ActionBox | None = None
    #: The sampler of new actions on a continuous action space,
    #: ``sampler(states (B, state_dim), rng) -> actions (B, action_dim)``, every action
    #: inside :attr:`action_space`; ``None``: uniform over the box.
    action_sampler: Any = None
    #: MCTS-inflated's per-component factor: ``None`` (the default) adds ``w * MDE`` to
    #: every state component (the paper's 1-d step); a vector of length ``state_dim``
    #: adds ``w * MDE * direction`` (a sign and a scale per component; the mixing task's).
    inflation_direction: Any = None

    @abstractmethod
    def step(self, states: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Predict the next states and their MDE for a batch of transitions.

        ``states`` has shape ``(B, state_dim)`` and ``actions`` shape
        ``(B, action_dim)``. Returns ``(next_states, mde)`` with shapes
        ``(B, state_dim)`` and ``(B,)``: ``x_{k+1} = f_hat(x_k, u_k)`` and
        ``MDE(x_k, u_k) >= 0`` (Sec. III).
        """

    @abstractmethod
    def is_terminal(
        self, states: np.ndarray, actions: np.ndarray, next_states: np.ndarray, k: int
    ) -> np.ndarray:
        """Boolean array ``(B,)``: whether each transition at depth ``k`` ends the plan."""

    @abstractmethod
    def reward(
        self, states: np.ndarray, actions: np.ndarray, next_states: np.ndarray, k: int
    ) -> np.ndarray:
        """Float array ``(B,)``: the reward ``r(x_k, u_k)`` of each transition at depth ``k``."""

    def reward_and_terminal(
        self, states: np.ndarray, actions: np.ndarray, next_states: np.ndarray, k: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(reward(...), is_terminal(...))`` of a batch; the engine calls only this.

        Override it to compute both in one pass when they share work (the pouring task
        does); the values must equal those of the two methods.
        """
        return (
            self.reward(states, actions, next_states, k),
            self.is_terminal(states, actions, next_states, k),
        )

    def predictive(
        self, states: np.ndarray, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The one-step predictive distribution of a batch of transitions, for planning on
        beliefs (:mod:`uamcts.engine.risk`): ``(loc, var_low, var_high)``, each
        ``(B, state_dim)``: per component a two-piece normal with mode ``loc`` and the
        variances of its spread below and above it (equal for a normal)."""
        raise NotImplementedError(
            f"{type(self).__name__} offers no predictive distribution: planning on beliefs "
            "(the planner ua-risk) needs Problem.predictive and Problem.risk_terms"
        )

    def risk_terms(
        self, loc: np.ndarray, var_low: np.ndarray, var_high: np.ndarray, k: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """For beliefs after a terminal transition at depth ``k`` (``(B, state_dim)`` each):
        ``(value, p_over)``, the expected goal reward and the probability of an excess no
        later action can undo (:func:`uamcts.engine.risk.box_probabilities` computes both
        for a goal box)."""
        raise NotImplementedError(
            f"{type(self).__name__} defines no goal probabilities: planning on beliefs "
            "(the planner ua-risk) needs Problem.predictive and Problem.risk_terms"
        )

    def legal_mask(self, states: np.ndarray) -> np.ndarray | None:
        """Boolean array ``(B, A)`` of the legal actions of each state, or ``None`` when
        every action is legal in every state (the default, and the fast path)."""
        return None

    def describe_state(self, state: np.ndarray) -> str:
        """Short text for a state, used by the tree printer."""
        if self.state_names is not None:
            return ", ".join(f"{n}={v:.4g}" for n, v in zip(self.state_names, state, strict=False))
        return "[" + ", ".join(f"{v:.4g}" for v in state) + "]"

    def describe_action(self, index: int) -> str:
        """Short text for action ``index``, used by the tree printer."""
        return self.describe_action_values(np.asarray(self.actions)[index])

    def describe_action_values(self, row: np.ndarray) -> str:
        """Short text for one action vector (of the table, or sampled from
        :attr:`action_space`), used by the tree printer."""
        if self.action_names is not None:
            return ", ".join(f"{n}={v:.4g}" for n, v in zip(self.action_names, row, strict=False))
        return "[" + ", ".join(f"{v:.4g}" for v in row) + "]"
