"""What the phases of one search share: the problem and its checked, counted model calls.

:class:`SearchContext` is the only place where the engine calls a problem's ``step``,
``reward``, ``is_terminal`` and ``legal_mask``; it checks every output's shape and
values and counts the model calls and rows that ``PlanInfo`` reports. What an action is
belongs to its two kinds: :class:`TableContext`, an index into the problem's action
table, and :class:`BoxContext` on a continuous action space, a vector drawn from the
problem's sampler (checked by :func:`~uamcts.engine.actions.check_sampled`). The
rollouts of :mod:`~uamcts.engine.strategies` run on either.
"""

from __future__ import annotations

import math

import numpy as np

from uamcts._validation import non_finite_text
from uamcts.engine.actions import ActionBox, UniformBoxSampler, check_sampled
from uamcts.engine.problem import ModelOutputError, Problem
from uamcts.engine.strategies import ModelStep

__all__ = ["BoxContext", "SearchContext", "TableContext"]


class SearchContext:
    """What the phases share during one search: the problem, checked model calls and
    the depth limit. A subclass says what an action is (:meth:`vectors`) and how a
    rollout draws one (:meth:`draw`)."""

    def __init__(self, problem: Problem, model_step: ModelStep, max_depth: int) -> None:
        self.problem = problem
        self.model_step = model_step.for_problem(problem)
        self.max_depth = max_depth
        self.state_dim = int(problem.state_dim)
        self.model_calls = 0
        self.model_rows = 0

    def vectors(self, actions: np.ndarray) -> np.ndarray:
        """The action vectors of a batch of this context's actions."""
        raise NotImplementedError

    def draw(self, states: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, bool]:
        """A rollout step's actions, one per state, and whether a state has none
        (its action is then ``-1``)."""
        raise NotImplementedError

    def transition(
        self, states: np.ndarray, actions: np.ndarray, k: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One batched, checked model call and the outcome of its transitions at depth
        ``k``: ``(next_states after the model-step strategy, mde, reward, terminal)``."""
        acts = self.vectors(actions)
        nxt, mde = self._step(states, acts)
        r, t = self._outcome(states, acts, nxt, k)
        return nxt, mde, r, t

    def _step(self, states: np.ndarray, acts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        out = self.problem.step(states, acts)
        self.model_calls += 1
        b = states.shape[0]
        self.model_rows += b
        if not (isinstance(out, tuple) and len(out) == 2):
            raise ModelOutputError("problem.step must return a tuple (next_states, mde)")
        nxt = np.asarray(out[0], dtype=np.float64)
        mde = np.asarray(out[1], dtype=np.float64)
        if nxt.shape != (b, self.state_dim):
            raise ModelOutputError(
                f"problem.step returned next_states of shape {nxt.shape}; "
                f"expected ({b}, {self.state_dim}) for a batch of {b}"
            )
        if mde.shape != (b,):
            raise ModelOutputError(
                f"problem.step returned mde of shape {mde.shape}; expected ({b},)"
            )
        # A finite sum means every value is finite; only an infinite or NaN sum (or an
        # overflow) needs the element-wise checks.
        if not math.isfinite(float(nxt.sum()) + float(mde.sum())):
            if not np.isfinite(nxt).all():
                raise ModelOutputError(
                    non_finite_text("problem.step returned non-finite next_states", nxt)
                )
            if not np.isfinite(mde).all():
                raise ModelOutputError(
                    "problem.step returned an mde outside [0, inf) (negative, NaN or inf)"
                )
        if b and not float(mde.min()) >= 0.0:
            raise ModelOutputError(
                "problem.step returned an mde outside [0, inf) (negative, NaN or inf)"
            )
        return self.model_step.next_states(nxt, mde), mde

    def _outcome(
        self, states: np.ndarray, acts: np.ndarray, next_states: np.ndarray, k: int
    ) -> tuple[np.ndarray, np.ndarray]:
        b = states.shape[0]
        r_raw, t_raw = self.problem.reward_and_terminal(states, acts, next_states, k)
        r = np.asarray(r_raw, dtype=np.float64)
        t = np.asarray(t_raw, dtype=bool)
        if r.shape != (b,):
            raise ModelOutputError(
                f"problem.reward must return {b} finite values, got shape {r.shape}"
            )
        if not math.isfinite(float(r.sum())) and not np.isfinite(r).all():
            raise ModelOutputError(
                non_finite_text("problem.reward returned a non-finite reward", r)
            )
        if t.shape != (b,):
            raise ModelOutputError(
                f"problem.is_terminal must return {b} flags, got shape {t.shape}"
            )
        return r, t


class TableContext(SearchContext):
    """The context of a search over the problem's action table: an action is a row
    index, and ``legal_mask`` says which are legal."""

    def __init__(self, problem: Problem, model_step: ModelStep, max_depth: int) -> None:
        super().__init__(problem, model_step, max_depth)
        self.actions = np.asarray(problem.actions, dtype=np.float64)
        self.n_actions = int(self.actions.shape[0])
        self.all_actions = np.arange(self.n_actions)

    def vectors(self, actions: np.ndarray) -> np.ndarray:
        return self.actions[actions]

    def legal_mask(self, states: np.ndarray) -> np.ndarray | None:
        """The problem's checked ``legal_mask`` of a batch of states (``None``: all legal)."""
        mask = self.problem.legal_mask(states)
        if mask is None:
            return None
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != (states.shape[0], self.n_actions):
            raise ModelOutputError(
                f"problem.legal_mask returned shape {mask.shape}; "
                f"expected ({states.shape[0]}, {self.n_actions})"
            )
        return mask

    def legal_actions(self, state: np.ndarray) -> np.ndarray:
        """Indices of the legal actions of one state."""
        mask = self.legal_mask(state[None, :])
        return self.all_actions if mask is None else np.flatnonzero(mask[0])

    def draw(self, states: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, bool]:
        """One uniformly random legal action per state (``-1`` where none is legal) and
        whether any state has none."""
        mask = self.legal_mask(states)
        if mask is None:
            if states.shape[0] == 1:  # the same draw as size=1, without the array overhead
                return np.array([rng.integers(self.n_actions)]), False
            return np.asarray(rng.integers(0, self.n_actions, size=states.shape[0])), False
        keys = np.where(mask, rng.random(mask.shape), -1.0)
        choice = keys.argmax(axis=1)
        some = mask.any(axis=1)
        if some.all():
            return choice, False
        return np.where(some, choice, -1), True


class BoxContext(SearchContext):
    """The context of a search on a continuous action space
    (:attr:`Problem.action_space`): an action is a vector, every action in the box is
    legal, and new actions come from the problem's sampler (uniform over the box when
    it sets none). The planner has checked both (``Planner``)."""

    def __init__(self, problem: Problem, model_step: ModelStep, max_depth: int) -> None:
        super().__init__(problem, model_step, max_depth)
        box = problem.action_space
        assert isinstance(box, ActionBox)
        self.box = box
        self.action_dim = box.dim
        sampler = problem.action_sampler
        self.sampler = UniformBoxSampler(box) if sampler is None else sampler

    def sample(self, states: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """One new action per row of ``states`` from the sampler, checked."""
        out = self.sampler(states, rng)
        return check_sampled(self.sampler, out, self.box, states.shape[0])

    def vectors(self, actions: np.ndarray) -> np.ndarray:
        return actions

    def draw(self, states: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, bool]:
        """One sampled action per state (none is ever missing)."""
        return self.sample(states, rng), False
