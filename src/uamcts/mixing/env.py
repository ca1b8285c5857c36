"""A Gymnasium environment over the simulated mixing plant, id ``uamcts/Mixing-v0``.

* Observation: ``(measured level %, measured concentration g/l, x_ref, y_ref)``, float32.
* Action: ``(bottle, (alpha, d))``, a ``Tuple(Discrete(2), Box)`` with the plant's limits.
* Reset: full bottles, empty receiver; ``x_ref`` uniform on ``x_ref_range``, then ``y_ref``
  uniform on the concentrations the two bottles can mix at that level (or
  ``options={"x_ref": ..., "y_ref": ...}``, checked for reachability as
  :class:`~uamcts.mixing.problem.MixingProblemConfig` does).
* Termination on the measured level reaching ``x_ref - tolerance``; reward 1 when the
  measured state is then inside the goal box, else 0. Truncation after ``max_actions``.
* A pour from an empty bottle ends the episode (``terminated``, reward 0,
  ``info["empty_bottle"] = True``): it is never silently a no-op.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from uamcts._validation import check_int, check_real
from uamcts.mixing.plant import BOTTLES, MixingPlant, MixingPlantConfig
from uamcts.mixing.problem import MixingProblemConfig, reachable_concentrations, reachable_levels
from uamcts.pouring.problem import TOLERANCE, X_REF_RANGE

__all__ = ["MIXING_ENV_ID", "MixingEnv", "register_mixing_env"]

MIXING_ENV_ID = "uamcts/Mixing-v0"


class MixingEnv(gym.Env[np.ndarray, Any]):
    """Mix water and dye concentrate to a target level and concentration.

    Parameters: ``plant_config`` (a :class:`MixingPlantConfig`), ``x_ref_range`` (``(low,
    high)`` in % level, within what the bottles reach; default ``(20, 80)``),
    ``tolerance`` (% level, default 2.5), ``tolerance_y`` (g/l, default 0.25),
    ``max_actions`` (in ``[1, 1000]``, default 10).
    """

    metadata = {"render_modes": [], "render_fps": 1}  # noqa: RUF012 (gymnasium convention)
    observation_space: spaces.Box
    action_space: spaces.Tuple

    def __init__(
        self,
        plant_config: MixingPlantConfig | None = None,
        x_ref_range: tuple[float, float] = X_REF_RANGE,
        tolerance: float = TOLERANCE,
        tolerance_y: float = 0.25,
        max_actions: int = 10,
    ) -> None:
        super().__init__()
        cfg = MixingPlantConfig() if plant_config is None else plant_config
        if not isinstance(cfg, MixingPlantConfig):
            raise TypeError(f"plant_config must be a MixingPlantConfig, got {cfg!r}")
        if not isinstance(x_ref_range, tuple | list) or len(x_ref_range) != 2:
            raise TypeError(f"x_ref_range must be a pair (low, high), got {x_ref_range!r}")
        _, top = reachable_levels(cfg)
        lo = check_real("x_ref_range[0]", x_ref_range[0], low=0.0, high=top, low_open=True)
        hi = check_real("x_ref_range[1]", x_ref_range[1], low=lo, high=top)
        self.x_ref_range = (lo, hi)
        self.tolerance = check_real("tolerance", tolerance, low=0.0, high=50.0, low_open=True)
        self.tolerance_y = check_real(
            "tolerance_y", tolerance_y, low=0.0, high=cfg.concentrate, low_open=True
        )
        self.max_actions = check_int("max_actions", max_actions, low=1, high=1000)
        self.plant = MixingPlant(cfg, seed=0)
        brim = cfg.water.receiver.brim_level_pct
        c = cfg.concentrate
        self.observation_space = spaces.Box(
            low=np.zeros(4, dtype=np.float32),
            high=np.array([brim, c, 100.0, c], dtype=np.float32),
            dtype=np.float32,
        )
        w = cfg.water
        self._box = spaces.Box(
            low=np.array([w.alpha_min, w.d_min], dtype=np.float32),
            high=np.array([w.alpha_max, w.d_max], dtype=np.float32),
            dtype=np.float32,
        )
        self.action_space = spaces.Tuple((spaces.Discrete(2), self._box))
        self.x_ref, self.y_ref = lo, 0.0
        self._state = (0.0, 0.0)
        self._k = 0
        self._done = True

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        opts = options or {}
        cfg = self.plant.config
        lo, hi = self.x_ref_range
        x_ref = opts.get("x_ref", float(self.np_random.uniform(lo, hi)) if hi > lo else lo)
        if "y_ref" in opts:
            y_ref = opts["y_ref"]
        else:
            c_lo, c_hi = reachable_concentrations(cfg, float(x_ref))
            y_ref = float(self.np_random.uniform(c_lo, c_hi))
        task = MixingProblemConfig(
            x_ref=x_ref,
            y_ref=y_ref,
            tolerance=self.tolerance,
            tolerance_y=self.tolerance_y,
            plant=cfg,
        )
        self.x_ref, self.y_ref = task.x_ref, task.y_ref
        self._state = self.plant.reset(seed=int(self.np_random.integers(0, 2**63 - 1)))
        self._k = 0
        self._done = False
        return self._obs(), {"x_ref": self.x_ref, "y_ref": self.y_ref, "k": 0}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Pour ``(bottle, (alpha, d))`` and measure; a bad action raises before anything
        moves."""
        if self._done:
            raise RuntimeError("step() called on a finished episode; call reset() first")
        if not isinstance(action, tuple | list) or len(action) != 2:
            raise ValueError(f"action must be (bottle, (alpha, d)), got {action!r}")
        bottle = check_int("bottle", action[0], low=0, high=1)
        ad = np.asarray(action[1], dtype=np.float64)
        if ad.shape != (2,):
            raise ValueError(f"action[1] must be (alpha, d), got shape {ad.shape}")
        # float32 round-off at the limits is clipped; anything farther out is refused by
        # the plant's action check (naming alpha or d) before anything moves
        lo, hi = self._box.low.astype(np.float64), self._box.high.astype(np.float64)
        near = (ad >= lo - 1e-6 * np.maximum(1.0, abs(lo))) & (
            ad <= hi + 1e-6 * np.maximum(1.0, hi)
        )
        ad = np.where(near, np.clip(ad, lo, hi), ad)
        bcfg = self.plant.config.bottle(bottle)
        check_real("alpha", float(ad[0]), low=bcfg.alpha_min, high=bcfg.alpha_max)
        check_real("d", float(ad[1]), low=bcfg.d_min, high=bcfg.d_max)
        self._k += 1
        info: dict[str, Any] = {"x_ref": self.x_ref, "y_ref": self.y_ref, "k": self._k}
        if self.plant.is_empty(bottle):
            self._done = True
            info.update(empty_bottle=True, success=False, bottle=BOTTLES[bottle])
            return self._obs(), 0.0, True, False, info
        res = self.plant.pour(bottle, float(ad[0]), float(ad[1]))
        self._state = (res.measured_level_pct, res.measured_concentration)
        level, conc = self._state
        terminated = level >= self.x_ref - self.tolerance
        success = bool(
            terminated
            and level <= self.x_ref + self.tolerance
            and abs(conc - self.y_ref) <= self.tolerance_y
        )
        truncated = (not terminated) and self._k >= self.max_actions
        self._done = terminated or truncated
        info.update(
            empty_bottle=False,
            success=success,
            poured_ml=res.poured_ml,
            spilled_ml=res.spilled_ml,
            true_level_pct=res.true_level_pct,
            true_concentration=res.true_concentration,
        )
        return self._obs(), 1.0 if success else 0.0, bool(terminated), bool(truncated), info

    def _obs(self) -> np.ndarray:
        high = self.observation_space.high
        obs = np.array([*self._state, self.x_ref, self.y_ref], dtype=np.float32)
        return np.clip(obs, self.observation_space.low, high)


def register_mixing_env() -> None:
    """Register :data:`MIXING_ENV_ID` with Gymnasium; idempotent."""
    if MIXING_ENV_ID not in gym.registry:
        gym.register(id=MIXING_ENV_ID, entry_point="uamcts.mixing.env:MixingEnv")


register_mixing_env()
