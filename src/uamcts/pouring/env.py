"""A Gymnasium environment over the simulated pouring plant.

It plays the paper's execution loop (Sec. V-A and Sec. VI): from a full bottle and an
empty receiving container, one action ``u = (alpha, d)`` at a time, open loop, the level
measured after each action. See ``docs/plant.md`` for the defaults and their reasons.

* Observation: ``(measured level, x_ref)`` in % of the max-fill level, ``float32``
  :class:`gymnasium.spaces.Box` with bounds ``[0, brim level] x [0, 100]``.
* Action: ``(alpha, d)``, ``float32`` Box with the plant's limits
  (:attr:`PouringPlant.alpha_range`, :attr:`PouringPlant.d_range`). The planners of the
  package use the grid :func:`~uamcts.pouring.plant.default_action_grid` inside that box.
* Reset: ``x_ref`` is drawn uniformly from ``x_ref_range`` (default ``[20, 80]`` %, the
  band that 1-4 pours from a full bottle reach) unless ``options={"x_ref": value}``.
* Termination as in the paper's ``isTerminal``, on the *measured* level: the episode ends
  when ``measured level >= x_ref - tolerance`` (default ``tolerance = 2.5`` %). It is
  truncated after ``max_actions`` actions (default 10) without termination.
* Reward: 1 at a termination whose measured level lies in
  ``[x_ref - tolerance, x_ref + tolerance]`` (the paper's success criterion), 0 otherwise
  (overshoot, every non-terminal step, truncation). The planners' own shaped reward
  ``1 + 1/(k+1)`` lives in the planning problem, not here.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from uamcts._validation import check_int, check_real
from uamcts.pouring.plant import PlantConfig, PouringPlant
from uamcts.pouring.problem import TOLERANCE, X_REF_RANGE

__all__ = ["ENV_ID", "PouringEnv", "register_envs"]

ENV_ID = "uamcts/Pouring-v0"
"""Gymnasium id registered by :func:`register_envs`."""

_F32_TOL = 1e-6


class PouringEnv(gym.Env[np.ndarray, np.ndarray]):
    """Pour into the receiving container until the level reaches ``x_ref`` within ``tolerance``.

    Parameters
    ----------
    plant_config:
        Configuration of the underlying :class:`PouringPlant` (default ``PlantConfig()``).
    x_ref_range:
        ``(low, high)`` in % level, ``0 <= low <= high <= 100``, from which ``x_ref`` is
        drawn uniformly at reset; default ``(20, 80)``.
    tolerance:
        Tolerance (% level), in ``(0, 50]``; default 2.5 (paper).
    max_actions:
        Actions after which an unfinished episode is truncated, in ``[1, 1000]``; default 10.
    render_mode:
        ``None`` or ``"ansi"`` (a one-line text summary).
    """

    metadata = {"render_modes": ["ansi"], "render_fps": 1}  # noqa: RUF012 (gymnasium convention)
    observation_space: spaces.Box
    action_space: spaces.Box

    def __init__(
        self,
        plant_config: PlantConfig | None = None,
        x_ref_range: tuple[float, float] = X_REF_RANGE,
        tolerance: float = TOLERANCE,
        max_actions: int = 10,
        render_mode: str | None = None,
    ) -> None:
        super().__init__()
        if plant_config is not None and not isinstance(plant_config, PlantConfig):
            raise TypeError(f"plant_config must be a PlantConfig, got {plant_config!r}")
        if not isinstance(x_ref_range, tuple | list) or len(x_ref_range) != 2:
            raise TypeError(f"x_ref_range must be a pair (low, high), got {x_ref_range!r}")
        low = check_real("x_ref_range[0]", x_ref_range[0], low=0.0, high=100.0)
        high = check_real("x_ref_range[1]", x_ref_range[1], low=low, high=100.0)
        self.x_ref_range = (low, high)
        self.tolerance = check_real("tolerance", tolerance, low=0.0, high=50.0, low_open=True)
        self.max_actions = check_int("max_actions", max_actions, low=1, high=1000)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'ansi', got {render_mode!r}")
        self.render_mode = render_mode
        self.plant = PouringPlant(plant_config, seed=0)
        cfg = self.plant.config
        level_max = cfg.receiver.brim_level_pct
        self._level_max = float(np.float32(level_max))
        self.observation_space = spaces.Box(
            low=np.array([0.0, 0.0], dtype=np.float32),
            high=np.array([level_max, 100.0], dtype=np.float32),
            dtype=np.float32,
        )
        self.action_space = spaces.Box(
            low=np.array([cfg.alpha_min, cfg.d_min], dtype=np.float32),
            high=np.array([cfg.alpha_max, cfg.d_max], dtype=np.float32),
            dtype=np.float32,
        )
        self.x_ref = 0.5 * (low + high)
        self._level = 0.0
        self._k = 0
        self._done = True

    # -- gymnasium API ------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Full bottle, empty container, new ``x_ref`` (or ``options["x_ref"]``)."""
        super().reset(seed=seed)
        if options is not None and "x_ref" in options:
            self.x_ref = check_real("x_ref", options["x_ref"], low=0.0, high=100.0)
        else:
            lo, hi = self.x_ref_range
            self.x_ref = float(self.np_random.uniform(lo, hi)) if hi > lo else lo
        plant_seed = int(self.np_random.integers(0, 2**63 - 1))
        self._level = self.plant.reset(seed=plant_seed)
        self._k = 0
        self._done = False
        return self._obs(), self._info(None)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Pour ``action = (alpha, d)`` and measure. An action outside the action space (by
        more than float32 round-off), of the wrong shape or not finite raises
        :class:`ValueError` before the plant moves."""
        if self._done:
            raise RuntimeError("step() called on a finished episode; call reset() first")
        alpha, d = self._check_action(action)
        result = self.plant.pour(alpha, d)
        self._k += 1
        self._level = result.measured_level_pct
        terminated = self._level >= self.x_ref - self.tolerance
        success = terminated and self._level <= self.x_ref + self.tolerance
        truncated = (not terminated) and self._k >= self.max_actions
        self._done = terminated or truncated
        reward = 1.0 if success else 0.0
        info = self._info(result)
        info["success"] = bool(success)
        return self._obs(), reward, bool(terminated), bool(truncated), info

    def render(self) -> str | None:
        """With ``render_mode="ansi"``: a one-line summary of the episode so far."""
        if self.render_mode != "ansi":
            return None
        return (
            f"k={self._k} level={self._level:.1f}% x_ref={self.x_ref:.1f}% "
            f"(+-{self.tolerance:g}) bottle={self.plant.state.bottle_ml:.0f} ml"
        )

    # -- helpers ------------------------------------------------------------------------------
    def _check_action(self, action: Any) -> tuple[float, float]:
        try:
            arr = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(
                f"action must be a pair (alpha, d) of numbers, got {action!r}"
            ) from exc
        if arr.shape != (2,):
            raise ValueError(f"action must have shape (2,) = (alpha, d), got shape {arr.shape}")
        names = ("alpha", "d")
        lows = self.plant.alpha_range[0], self.plant.d_range[0]
        highs = self.plant.alpha_range[1], self.plant.d_range[1]
        out = []
        for name, v, lo, hi in zip(names, arr, lows, highs, strict=True):
            if not math.isfinite(float(v)):
                raise ValueError(f"action {name} must be finite, got {float(v)!r}")
            tol = _F32_TOL * max(1.0, abs(hi))
            if not lo - tol <= v <= hi + tol:
                raise ValueError(f"action {name} must be in [{lo:g}, {hi:g}], got {float(v)!r}")
            out.append(min(max(float(v), lo), hi))
        return out[0], out[1]

    def _obs(self) -> np.ndarray:
        lv = min(max(self._level, 0.0), self._level_max)
        return np.array([lv, self.x_ref], dtype=np.float32)

    def _info(self, result: Any) -> dict[str, Any]:
        state = self.plant.state
        info: dict[str, Any] = {
            "x_ref": self.x_ref,
            "tolerance": self.tolerance,
            "k": self._k,
            "true_level_pct": state.true_level_pct,
        }
        if result is not None:
            info["poured_ml"] = result.poured_ml
            info["spilled_ml"] = result.spilled_ml
            info["duration_s"] = result.duration_s
        return info


def register_envs() -> None:
    """Register :data:`ENV_ID` (``"uamcts/Pouring-v0"``) with Gymnasium; idempotent.

    Keyword arguments of :class:`PouringEnv` can be passed to ``gymnasium.make``. No
    ``TimeLimit`` wrapper is added: the environment truncates after ``max_actions`` itself.
    """
    if ENV_ID in gym.registry:
        return
    gym.register(id=ENV_ID, entry_point="uamcts.pouring.env:PouringEnv")


register_envs()  # importing this module registers the id, so "uamcts.pouring.env:..." works
