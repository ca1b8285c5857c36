"""The mixing task as a problem for the search engine (``docs/mixing.md``).

State: ``(level %, concentration g/l)`` of the receiver. Action: ``(bottle, alpha, d)``,
bottle 0 (water) or 1 (dye concentrate) times the pouring grid (2 x 60 = 120 actions).
Model: a 2-output model of the next state on features ``(level, concentration, bottle,
alpha, d)`` (:mod:`uamcts.mixing.model`). Reward (eq. 7-9 on the goal box): a transition
at depth ``k`` is terminal when the predicted level reaches ``x_ref - tolerance`` or
``k > N_max``; a terminal transition earns ``1 + 1/(k+1)`` if the predicted level is at
most ``x_ref + tolerance`` and the predicted concentration lies in ``y_ref +-
tolerance_y``, else 0. Legal actions: a bottle the state says is empty (its fill follows
from the state, :meth:`MixingProblem.empty_bottles`) cannot be chosen.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.special import erf

from uamcts._params import check_fields, setting
from uamcts._validation import check_real
from uamcts.engine.problem import Problem
from uamcts.engine.risk import box_probabilities
from uamcts.mixing.plant import MixingPlantConfig
from uamcts.pouring.containers import retention_table
from uamcts.pouring.plant import DEFAULT_ALPHA_GRID, DEFAULT_D_GRID
from uamcts.pouring.problem import REWARDS, TOLERANCE, action_grid

__all__ = [
    "MIXING_MDE_KINDS",
    "MixingProblem",
    "MixingProblemConfig",
    "check_inflation_signs",
    "mixing_action_table",
    "mixing_mde",
    "reachable_concentrations",
    "reachable_levels",
]

#: The rules that make one MDE of the per-dimension predictive variances (the first is
#: the default): the sum of the variances in units of each tolerance squared, or the
#: probability that the model's error exceeds the tolerance in some dimension.
MIXING_MDE_KINDS = ("normalized-variance", "exceed-tolerance")

#: Slack (ml) of the implied-fill rule: a bottle whose implied fill is within this of its
#: retained volume at ``alpha_max`` counts as empty (the level-volume round trip is exact
#: to about 1e-13 ml; the plant itself allows 1e-9 ml).
EMPTY_SLACK_ML = 1e-6


def mixing_action_table(alphas: Sequence[float], durations: Sequence[float]) -> np.ndarray:
    """Rows ``(bottle, alpha, d)``: bottle 0's pouring grid, then bottle 1's."""
    grid = action_grid(alphas, durations)
    rows = [np.column_stack([np.full(grid.shape[0], float(b)), grid]) for b in (0, 1)]
    return np.vstack(rows)


def mixing_mde(var: np.ndarray, tolerances: np.ndarray, kind: str) -> np.ndarray:
    """One MDE ``(B,)`` from per-dimension variances ``var`` ``(B, 2)``.

    ``"normalized-variance"``: ``sum_i var_i / tol_i^2`` (the tolerance is each
    dimension's unit). ``"exceed-tolerance"``: ``1 - prod_i erf(tol_i / (sigma_i sqrt 2))``,
    the probability (Gaussian, independent outputs) that the true next state lies farther
    than the tolerance from the prediction in some dimension, in ``[0, 1]``."""
    v = np.maximum(np.asarray(var, dtype=np.float64), 0.0)
    tol = np.asarray(tolerances, dtype=np.float64)
    if kind == "normalized-variance":
        return np.asarray((v / tol**2).sum(axis=1))
    if kind == "exceed-tolerance":
        sigma = np.sqrt(v)
        z = np.where(sigma > 0.0, tol / (np.maximum(sigma, 1e-300) * math.sqrt(2.0)), np.inf)
        inside = np.prod(erf(z), axis=1)
        return np.asarray(np.clip(1.0 - inside, 0.0, 1.0))
    raise ValueError(f"mde must be one of {', '.join(MIXING_MDE_KINDS)}; got {kind!r}")


def check_inflation_signs(signs: Any) -> tuple[int, int] | None:
    """``signs`` as ``(s_level, s_concentration)``, each -1, 0 or 1 (``None`` stays
    ``None``); anything else raises :class:`ValueError` naming ``inflation_signs``."""
    if signs is None:
        return None
    try:
        pair = tuple(signs)
    except TypeError:
        pair = ()
    if len(pair) != 2 or any(isinstance(v, bool) or v not in (-1, 0, 1) for v in pair):
        raise ValueError(
            f"inflation_signs must be (s_level, s_concentration), each -1, 0 or 1; got {signs!r}"
        )
    return (int(pair[0]), int(pair[1]))


def _available_ml(plant: MixingPlantConfig, index: int) -> float:
    cfg = plant.bottle(index)
    retained = float(cfg.bottle.retained_volume(cfg.alpha_max))
    return max(cfg.initial_volume_ml - retained, 0.0)


def reachable_levels(plant: MixingPlantConfig) -> tuple[float, float]:
    """``(0, highest level)`` in % the two bottles can fill the receiver to (all their
    pourable liquid, at most the 100 % mark)."""
    rec = plant.water.receiver
    total = min(_available_ml(plant, 0) + _available_ml(plant, 1), rec.max_fill_volume_ml)
    return 0.0, float(rec.level_pct(total))


def reachable_concentrations(plant: MixingPlantConfig, level_pct: float) -> tuple[float, float]:
    """``(lowest, highest)`` concentration in g/l of a receiver filled to ``level_pct``."""
    volume = float(plant.water.receiver.volume_for_level(level_pct))
    if volume <= 0.0:
        return 0.0, 0.0
    water, dye = _available_ml(plant, 0), _available_ml(plant, 1)
    c = plant.concentrate
    return c * max(volume - water, 0.0) / volume, c * min(volume, dye) / volume


@dataclass(frozen=True)
class MixingProblemConfig:
    """Settings of the mixing task.

    Attributes:
        x_ref: target level in %; ``tolerance`` its half width (% level, > 0).
        y_ref: target concentration in g/l; ``tolerance_y`` its half width (g/l, > 0).
        plant: the :class:`MixingPlantConfig` the targets must be reachable on: a level
            above what both bottles can pour, or a concentration the two cannot mix at
            ``x_ref``, is refused here with the reachable range.
        n_max, alphas, durations, reward: as :class:`~uamcts.pouring.problem.PouringProblemConfig`.
        mde: one of :data:`MIXING_MDE_KINDS` (default ``"normalized-variance"``).
        inflation_signs: ``(s_level, s_concentration)``, each -1, 0 or +1, the direction
            MCTS-inflated pushes each component (``f_i + w * MDE * s_i * tol_i``); ``None``
            (the default) makes MCTS-inflated refuse the task until you choose.
    """

    x_ref: float
    y_ref: float
    tolerance: float = setting(TOLERANCE, low=0.0, high=50.0, low_open=True)
    tolerance_y: float = setting(0.25, low=0.0, high=lambda c: c.plant.concentrate, low_open=True)
    plant: MixingPlantConfig = field(default_factory=MixingPlantConfig)
    n_max: int = setting(8, integer=True, low=0)
    alphas: tuple[float, ...] = DEFAULT_ALPHA_GRID
    durations: tuple[float, ...] = DEFAULT_D_GRID
    reward: str = setting("paper", choices=lambda: REWARDS)
    mde: str = setting(MIXING_MDE_KINDS[0], choices=lambda: MIXING_MDE_KINDS)
    inflation_signs: tuple[int, int] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.plant, MixingPlantConfig):
            raise TypeError(f"plant must be a MixingPlantConfig, got {self.plant!r}")
        lo, hi = reachable_levels(self.plant)
        reach = " (what the two bottles can reach)"
        try:
            check_real("x_ref", self.x_ref, low=lo, high=hi, low_open=True)
        except ValueError as exc:
            raise ValueError(f"{exc}{reach}") from None
        c_lo, c_hi = reachable_concentrations(self.plant, self.x_ref)
        try:
            check_real("y_ref", self.y_ref, low=c_lo, high=c_hi)
        except ValueError as exc:
            raise ValueError(f"{exc}{reach} at x_ref={self.x_ref:g} %") from None
        check_fields(self, choices=True)
        action_grid(self.alphas, self.durations)
        object.__setattr__(self, "inflation_signs", check_inflation_signs(self.inflation_signs))

    @property
    def tolerances(self) -> np.ndarray:
        """``(tolerance, tolerance_y)``, the units of the normalised MDE."""
        return np.array([self.tolerance, self.tolerance_y])


_LEVEL_OVER = np.array([True, False])  # which components' excess is irreversible


class MixingProblem(Problem):
    """The mixing MDP on a fitted 2-output model (``predict_mean_var(Z)`` returning
    ``(B, 2)`` means and variances on ``Z = (level, concentration, bottle, alpha, d)``)."""

    state_dim = 2
    state_names = ("level", "concentration")
    action_names = ("bottle", "alpha", "d")

    def __init__(self, model: Any, config: MixingProblemConfig) -> None:
        if getattr(model, "n_features", None) != 5 or getattr(model, "n_outputs", None) != 2:
            raise ValueError(
                "model must take 5 features (level, concentration, bottle, alpha, d) and "
                f"predict 2 outputs; got {type(model).__name__}"
            )
        if not isinstance(config, MixingProblemConfig):
            raise TypeError(f"config must be a MixingProblemConfig, got {config!r}")
        self.model = model
        self.config = config
        self.actions = mixing_action_table(config.alphas, config.durations)
        self.lower = config.x_ref - config.tolerance
        self.upper = config.x_ref + config.tolerance
        self.y_lower = config.y_ref - config.tolerance_y
        self.y_upper = config.y_ref + config.tolerance_y
        self._goal_low = np.array([self.lower, self.y_lower])
        self._goal_high = np.array([self.upper, self.y_upper])
        self._tol = config.tolerances
        # the normalised MDE's units, squared once (mixing_mde's arithmetic, in step)
        self._tol2 = self._tol**2 if config.mde == MIXING_MDE_KINDS[0] else None
        plant = config.plant
        self._receiver = plant.water.receiver
        self._brim = float(self._receiver.brim_level_pct)
        self._concentrate = float(plant.concentrate)
        self._low, self._high = np.zeros(2), np.array([self._brim, self._concentrate])
        self._action_bottle = self.actions[:, 0].astype(np.intp)
        # What each bottle can give before it is empty, with the plant's own (tabulated)
        # retained volume at alpha_max, so that the rule agrees with MixingPlant.is_empty.
        avail = []
        for b in (0, 1):
            cfg = plant.bottle(b)
            retained = retention_table(cfg.bottle).retained(cfg.alpha_max)
            avail.append(cfg.initial_volume_ml - retained - EMPTY_SLACK_ML)
        self._empty_at_ml = np.array(avail)
        # Below this level neither bottle can be empty (1 ml of margin on the round trip
        # level -> volume): legal_mask returns None there without computing the volumes.
        first = float(self._empty_at_ml.min())
        if first > self._receiver.capacity_ml:
            self._x_never = math.inf  # the receiver overflows before a bottle empties
        elif first > 1.0:
            self._x_never = float(self._receiver.level_pct(first - 1.0))
        else:
            self._x_never = -math.inf

    @property
    def inflation_direction(self) -> np.ndarray:
        """Per-component factor of MCTS-inflated's ``w * MDE``: ``s_i * tol_i``."""
        if self.config.inflation_signs is None:
            raise ValueError(
                "MCTS-inflated on the mixing task needs inflation_signs=(s_level, "
                "s_concentration), each -1, 0 or 1 (docs/mixing.md)"
            )
        return np.asarray(self.config.inflation_signs, dtype=np.float64) * self._tol

    def empty_bottles(self, states: np.ndarray) -> np.ndarray:
        """``(B, 2)`` flags: bottle ``b`` is empty in state ``i``, by the fill the state
        implies (``docs/mixing.md``, "The state is Markov"): the receiver holds
        ``V = volume_for_level(x)``, of which ``V y / concentrate`` came from the dye
        bottle and the rest from the water bottle; a bottle is empty when what it gave is
        at least ``initial_volume_ml - V_ret(alpha_max)`` (less :data:`EMPTY_SLACK_ML`).
        A predicted state slightly outside the physical range is clipped first: the level
        to ``[0, brim]``, the concentration to ``[0, concentrate]``."""
        s = np.asarray(states, dtype=np.float64)
        x = np.clip(s[:, 0], 0.0, self._brim)
        y = np.clip(s[:, 1], 0.0, self._concentrate)
        volume = np.asarray(self._receiver.volume_for_level(x), dtype=np.float64)
        dye = volume * (y / self._concentrate)
        given = np.column_stack([volume - dye, dye])
        return np.asarray(given >= self._empty_at_ml)

    def legal_mask(self, states: np.ndarray) -> np.ndarray | None:
        """``(B, 120)``: every action of a bottle that :meth:`empty_bottles` says is empty
        is forbidden; ``None`` (all legal, the engine's fast path) when no state of the
        batch has an empty bottle. A state with both bottles empty has no legal action."""
        x = states[:, 0]
        n = x.shape[0]
        if n == 1:
            if x[0] < self._x_never:
                return None
        elif n == 0 or x.max() < self._x_never:
            return None
        empty = self.empty_bottles(states)
        if not empty.any():
            return None
        return ~empty[:, self._action_bottle]

    def predict(self, states: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Model means ``(B, 2)`` and per-dimension variances ``(B, 2)``. The model is
        evaluated on physical states only: a state outside ``[0, brim] x [0,
        concentrate]`` (an MCTS-inflated state can be) is taken to the nearest physical
        one, and the means are clipped to that range too."""
        Z = np.empty((states.shape[0], 5))
        np.clip(states, self._low, self._high, out=Z[:, :2])
        Z[:, 2:] = actions
        mean, var = self.model.predict_mean_var(Z, check_input=False)
        mean = np.clip(np.asarray(mean, dtype=np.float64), self._low, self._high)
        return mean, np.asarray(var, dtype=np.float64)

    def predictive(
        self, states: np.ndarray, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per output the normal ``N(mean, var)`` of :meth:`predict`."""
        mean, var = self.predict(states, actions)
        return mean, var, var

    def risk_terms(
        self, loc: np.ndarray, var_low: np.ndarray, var_high: np.ndarray, k: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(1 + 1/(k+1)) P(state in the goal box)`` and the probability of a level above
        ``x_ref + tolerance`` (the concentration can still be corrected; the level not)."""
        p_goal, p_over = box_probabilities(
            loc, var_low, var_high, self._goal_low, self._goal_high, _LEVEL_OVER
        )
        return (1.0 + 1.0 / (k + 1.0)) * p_goal, p_over

    def step(self, states: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        mean, var = self.predict(states, actions)
        if self._tol2 is not None:  # mixing_mde's "normalized-variance", the same operations
            return mean, (np.maximum(var, 0.0) / self._tol2).sum(axis=1)
        return mean, mixing_mde(var, self._tol, self.config.mde)

    def reward_and_terminal(
        self, states: np.ndarray, actions: np.ndarray, next_states: np.ndarray, k: int
    ) -> tuple[np.ndarray, np.ndarray]:
        done = k > self.config.n_max
        if next_states.shape[0] == 1:  # a rollout step: the same rule on Python floats
            xs, ys = float(next_states[0, 0]), float(next_states[0, 1])
            end = done or xs >= self.lower
            hit = end and xs <= self.upper and self.y_lower <= ys <= self.y_upper
            if self.config.reward == "goal-only":
                hit = hit and xs >= self.lower
            return np.array([1.0 + 1.0 / (k + 1.0) if hit else 0.0]), np.array([end])
        x, y = next_states[:, 0], next_states[:, 1]
        terminal = np.ones(x.shape[0], dtype=bool) if done else x >= self.lower
        ok = terminal & (x <= self.upper) & (y >= self.y_lower) & (y <= self.y_upper)
        if self.config.reward == "goal-only":
            ok &= x >= self.lower
        return np.where(ok, 1.0 + 1.0 / (k + 1.0), 0.0), terminal

    def is_terminal(
        self, states: np.ndarray, actions: np.ndarray, next_states: np.ndarray, k: int
    ) -> np.ndarray:
        """The level reaches ``x_ref - tolerance``, or ``k > N_max``."""
        return self.reward_and_terminal(states, actions, next_states, k)[1]

    def reward(
        self, states: np.ndarray, actions: np.ndarray, next_states: np.ndarray, k: int
    ) -> np.ndarray:
        """``1 + 1/(k+1)`` at a terminal transition inside the goal box (level at most
        ``x_ref + tolerance``, concentration within ``y_ref +- tolerance_y``), else 0."""
        return self.reward_and_terminal(states, actions, next_states, k)[0]
