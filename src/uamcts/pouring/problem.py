"""The pouring task of Sec. V-A as a problem for the search engine.

State: the level ``x`` of the receiving container, in % of its maximum fill.
Action: ``u = (alpha, d)``, the tool's tilt in rad and the hold time in s, from
a grid with steps of 0.25 rad and 0.1 s, or (``actions="continuous"``) any action of
the box ``alpha_box x d_box``, searched by progressive widening (the paper's Remark 2;
``docs/planners.md``). Model: ``x_{k+1} = f_hat(x_k, u_k)``,
the mean of a model with uncertainty (a GP) on features ``(x, alpha, d)``; the
MDE is a named transform of its prediction (the GP variance by default).

Reward (eq. 7-9): a transition at depth ``k`` is terminal when the predicted
level reaches ``x_ref - tolerance`` or ``k > N_max``; a terminal transition earns
``rho = 1 + 1/(k+1)`` if the predicted level is at most ``x_ref + tolerance``, else 0;
other transitions earn 0.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from uamcts._params import check_fields, setting
from uamcts._validation import check_array
from uamcts.engine.actions import ActionBox
from uamcts.engine.problem import Problem
from uamcts.engine.risk import box_probabilities
from uamcts.models import UncertainRegressor
from uamcts.models.mde import MDE_KINDS
from uamcts.pouring.plant import DEFAULT_ALPHA_GRID, DEFAULT_D_GRID, PlantConfig

__all__ = [
    "ACTION_KINDS",
    "MDE_KINDS",
    "REWARDS",
    "TOLERANCE",
    "X_REF_RANGE",
    "PouringProblem",
    "PouringProblemConfig",
    "action_grid",
]

REWARDS = ("paper", "goal-only")
#: The default tolerance ``c`` of the goal band, in % level (the paper's 2.5 %).
TOLERANCE = 2.5
#: The default range of the targets ``x_ref`` that experiments draw, in % level.
X_REF_RANGE = (20.0, 80.0)
#: The action spaces of the task: the paper's grid, or the continuous box.
ACTION_KINDS = ("grid", "continuous")


_OVER = np.array([True])  # the level's excess is irreversible


def action_grid(alphas: Sequence[float], durations: Sequence[float]) -> np.ndarray:
    """All pairs ``(alpha, d)`` of two 1-d grids, alpha-major, shape ``(A, 2)``."""
    a = check_array("alphas", alphas, ndim=1)
    d = check_array("durations", durations, ndim=1)
    if a.size == 0 or d.size == 0:
        raise ValueError("alphas and durations must each hold at least one value")
    aa, dd = np.meshgrid(a, d, indexing="ij")
    return np.column_stack([aa.ravel(), dd.ravel()])


@dataclass(frozen=True)
class PouringProblemConfig:
    """Settings of the pouring task (Sec. V-A); see ``docs/defaults.md``.

    Attributes:
        x_ref: target level in %, in ``(0, 100)``.
        tolerance: the goal tolerance ``c`` of eq. (8)-(9) in % level, ``> 0`` (paper:
            2.5); ``X_goal = [x_ref - tolerance, x_ref + tolerance]``.
        n_max: ``N_max``, the depth after which every transition is terminal
            (an integer ``>= 0``).
        alphas: tilt grid in rad (steps of 0.25 rad in the paper); default the simulated
            plant's grid, 1.5 to 2.25 rad (``docs/plant.md``).
        durations: hold-time grid in s (steps of 0.1 s in the paper); default 0.1 to 1.5 s.
        reward: ``"paper"`` (eq. 8: positive at any terminal transition at or below
            ``x_ref + tolerance``, including the ``k > N_max`` cut-off) or ``"goal-only"``
            (positive only when the predicted level lies inside ``X_goal``).
        mde: ``"variance"`` (the paper's, (% level)^2), ``"std"`` (% level) or
            ``"normalized"`` (variance / prior variance, in [0, 1]).
        monotone: clip the predicted level at the current one (liquid cannot flow
            back); off by default, keeping the model's raw output.
        actions: ``"grid"`` (``alphas x durations``, the paper's) or ``"continuous"``
            (any action of ``alpha_box x d_box``, by progressive widening).
        alpha_box, d_box: ``(low, high)`` of the continuous actions, in rad and s; default
            the simulated plant's limits (``PlantConfig``: 1.5 to 2.25 rad, 0.1 to 1.5 s).
    """

    x_ref: float = setting(low=0.0, high=100.0, low_open=True, high_open=True)
    tolerance: float = setting(TOLERANCE, low=0.0, high=50.0, low_open=True)
    n_max: int = setting(8, integer=True, low=0)
    alphas: tuple[float, ...] = DEFAULT_ALPHA_GRID
    durations: tuple[float, ...] = DEFAULT_D_GRID
    reward: str = setting("paper", choices=lambda: REWARDS)
    mde: str = setting("variance", choices=lambda: MDE_KINDS)
    monotone: bool = False
    actions: str = setting("grid", choices=lambda: ACTION_KINDS)
    alpha_box: tuple[float, float] = (PlantConfig.alpha_min, PlantConfig.alpha_max)
    d_box: tuple[float, float] = (PlantConfig.d_min, PlantConfig.d_max)

    def __post_init__(self) -> None:
        check_fields(self, choices=True)
        if not self.alphas or not self.durations:
            raise ValueError("alphas and durations must each hold at least one value")
        for name, grid in (("alphas", self.alphas), ("durations", self.durations)):
            arr = check_array(name, grid, ndim=1)
            if np.unique(arr).size != arr.size:
                raise ValueError(f"{name} must hold distinct values, got {list(grid)}")
        if not isinstance(self.monotone, bool):
            raise TypeError(f"monotone must be True or False, got {self.monotone!r}")
        for name in ("alpha_box", "d_box"):
            box = check_array(name, getattr(self, name), shape=(2,))
            if not box[0] < box[1]:
                raise ValueError(f"{name} must be (low, high) with low < high, got {box.tolist()}")
            object.__setattr__(self, name, (float(box[0]), float(box[1])))

    def action_box(self) -> ActionBox:
        """The continuous actions ``alpha_box x d_box`` as an :class:`ActionBox`."""
        return ActionBox(
            (self.alpha_box[0], self.d_box[0]), (self.alpha_box[1], self.d_box[1]), ("alpha", "d")
        )

    @classmethod
    def from_settings(cls, settings: Any, x_ref: float) -> PouringProblemConfig:
        """The task for target ``x_ref`` with every other field that a settings object
        (of an experiment, a node) carries under its own name; the rest at defaults."""
        names = [f.name for f in fields(cls) if f.name != "x_ref"]
        return cls(x_ref=x_ref, **{n: getattr(settings, n) for n in names if hasattr(settings, n)})


class PouringProblem(Problem):
    """The pouring MDP on a fitted model of ``x_{k+1}`` from ``(x_k, alpha_k, d_k)``.

    With ``config.actions == "continuous"`` the task has an ``action_space`` (the box of
    the config) and the planners widen; ``sampler`` then proposes the new actions
    (``sampler(states, rng) -> (B, 2)`` actions inside the box; default uniform)."""

    state_dim = 1
    state_names = ("level",)
    action_names = ("alpha", "d")

    def __init__(
        self, model: UncertainRegressor, config: PouringProblemConfig, sampler: Any = None
    ) -> None:
        if not isinstance(model, UncertainRegressor):
            raise TypeError(
                "model must be a uamcts.models.UncertainRegressor: n_features, mde_kinds, "
                "predict_mean_var(Z) and predict_mean_mde(Z, mde); got "
                f"{type(model).__name__}"
            )
        if model.n_features != 3:
            raise ValueError(
                f"model must take 3 features (level, alpha, d), it takes {model.n_features}"
            )
        self.model = model
        self.config = config
        self.actions = action_grid(config.alphas, config.durations)
        self.action_sampler = sampler
        if config.actions == "continuous":
            if getattr(model, "grid_only", False):
                raise ValueError(
                    f"{type(model).__name__} predicts the actions of its grid only; it cannot "
                    "plan on continuous actions (use actions='grid')"
                )
            self.action_space = self.config.action_box()
        elif sampler is not None:
            raise ValueError("sampler proposes continuous actions: it needs actions='continuous'")
        self.lower = config.x_ref - config.tolerance
        self.upper = config.x_ref + config.tolerance
        self._goal_low, self._goal_high = np.array([self.lower]), np.array([self.upper])
        if config.mde not in model.mde_kinds:
            raise ValueError(
                f"mde={config.mde!r} is not offered by {type(model).__name__}, which reports "
                f"{', '.join(model.mde_kinds)}"
            )

    def predict(self, states: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Raw model mean (% level) and MDE for a batch of transitions."""
        Z = np.empty((states.shape[0], 3))
        Z[:, 0] = states[:, 0]
        Z[:, 1:] = actions
        mean, mde = self.model.predict_mean_mde(Z, self.config.mde, check_input=False)
        return np.asarray(mean, dtype=np.float64), np.asarray(mde, dtype=np.float64)

    def predictive(
        self, states: np.ndarray, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The model's predictive distribution of the next level: a calibrated model's
        two-piece normal (``predict_dist``), else the normal ``N(mean, var)``."""
        Z = np.empty((states.shape[0], 3))
        Z[:, 0] = states[:, 0]
        Z[:, 1:] = actions
        dist = getattr(self.model, "predict_dist", None)
        if dist is not None:
            mean, sd_low, sd_high = dist(Z, check_input=False)
            v_low, v_high = np.square(sd_low), np.square(sd_high)
        else:
            mean, var = self.model.predict_mean_var(Z, check_input=False)
            v_low = v_high = np.asarray(var, dtype=np.float64)
        mean = np.asarray(mean, dtype=np.float64)
        if self.config.monotone:
            mean = np.maximum(mean, states[:, 0])
        return mean[:, None], np.reshape(v_low, (-1, 1)), np.reshape(v_high, (-1, 1))

    def risk_terms(
        self, loc: np.ndarray, var_low: np.ndarray, var_high: np.ndarray, k: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(1 + 1/(k+1)) P(x in X_goal)`` (eq. 8 in expectation) and ``P(x > x_ref +
        tolerance)`` (liquid cannot be taken out)."""
        p_goal, p_over = box_probabilities(
            loc, var_low, var_high, self._goal_low, self._goal_high, _OVER
        )
        return (1.0 + 1.0 / (k + 1.0)) * p_goal, p_over

    def step(self, states: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        mean, mde = self.predict(states, actions)
        if self.config.monotone:
            mean = np.maximum(mean, states[:, 0])
        return mean[:, None], mde

    def is_terminal(
        self, states: np.ndarray, actions: np.ndarray, next_states: np.ndarray, k: int
    ) -> np.ndarray:
        """eq. (9): ``f_hat(x_k, u_k) >= x_ref - tolerance`` or ``k > N_max``."""
        if k > self.config.n_max:
            return np.ones(next_states.shape[0], dtype=bool)
        return next_states[:, 0] >= self.lower

    def reward(
        self, states: np.ndarray, actions: np.ndarray, next_states: np.ndarray, k: int
    ) -> np.ndarray:
        """eq. (7)-(8): ``1 + 1/(k+1)`` at a terminal transition at or below ``x_ref + tolerance``
        (``"goal-only"``: inside ``[x_ref - tolerance, x_ref + tolerance]``), else 0."""
        x = next_states[:, 0]
        ok = self.is_terminal(states, actions, next_states, k) & (x <= self.upper)
        if self.config.reward == "goal-only":
            ok &= x >= self.lower
        return np.where(ok, 1.0 + 1.0 / (k + 1.0), 0.0)

    def reward_and_terminal(
        self, states: np.ndarray, actions: np.ndarray, next_states: np.ndarray, k: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(reward(...), is_terminal(...))`` of a batch in one pass (the search engine's
        fused hook); the same values as the two methods."""
        x = next_states[:, 0]
        if k > self.config.n_max:
            terminal = np.ones(x.shape[0], dtype=bool)
            ok = x <= self.upper
        else:
            terminal = x >= self.lower
            ok = terminal & (x <= self.upper)
        if self.config.reward == "goal-only":
            ok &= x >= self.lower
        return np.where(ok, 1.0 + 1.0 / (k + 1.0), 0.0), terminal

    def with_target(self, x_ref: float) -> PouringProblem:
        """The same task and model with another target level."""
        from dataclasses import replace

        return PouringProblem(self.model, replace(self.config, x_ref=x_ref), self.action_sampler)
