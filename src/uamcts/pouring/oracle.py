"""The noise-free plant as a model: the ceiling any learned model could reach.

:class:`NominalPlantModel` predicts the level after a pour with the plant itself,
run without noise from the state that the level implies (a full bottle minus
what the container holds, nothing spilled). Its MDE is zero. Planning on it
measures what the plant's own pour-to-pour variability and the camera noise
leave of the success rate when the model is as good as it can be; the gap
between that ceiling and a GP's result is what the model costs.

Pours are tabulated once on a level grid for every action of the grid and
interpolated linearly in the level, so a prediction is as cheap as a GP's. The model
is registered as ``"oracle"`` (``load_model("oracle")`` of :mod:`uamcts.models`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from uamcts._validation import check_array, check_real
from uamcts.models.mde import MDE_KINDS, check_mde_name
from uamcts.models.registry import ModelSpec
from uamcts.pouring.plant import (
    DEFAULT_ALPHA_GRID,
    DEFAULT_D_GRID,
    PlantConfig,
    PouringPlant,
)

__all__ = ["NominalPlantModel"]


class NominalPlantModel:
    """Noise-free plant predictions on features ``(level %, alpha rad, d s)``, variance 0.

    Only actions of the grid ``alphas x durations`` can be predicted; another action
    raises :class:`ValueError`, and a continuous pouring task refuses the model
    (``grid_only``): a table fine enough to interpolate the plant's pours in the tilt would
    take tens of seconds to build in every process, so no interpolation is offered. Implements
    :class:`uamcts.models.UncertainRegressor`; every MDE of an exact model is 0.
    """

    n_features = 3
    mde_kinds: tuple[str, ...] = MDE_KINDS
    #: Predicts grid actions only: a continuous pouring task refuses it.
    grid_only = True

    def __init__(
        self,
        plant_config: PlantConfig | None = None,
        alphas: Sequence[float] = DEFAULT_ALPHA_GRID,
        durations: Sequence[float] = DEFAULT_D_GRID,
        level_step: float = 1.0,
    ) -> None:
        base = plant_config if plant_config is not None else PlantConfig()
        from dataclasses import replace

        cfg = replace(base, noise=False)
        self.alphas = check_array("alphas", alphas, ndim=1)
        self.durations = check_array("durations", durations, ndim=1)
        step = check_real("level_step", level_step, low=0.01, high=10.0)
        plant = PouringPlant(cfg)
        receiver = cfg.receiver
        top = min(100.0 * cfg.initial_volume_ml / receiver.max_fill_volume_ml, 115.0)
        self.levels = np.arange(0.0, top + step, step)
        self.levels[-1] = min(self.levels[-1], top)
        table = np.empty((self.alphas.size, self.durations.size, self.levels.size))
        for k, level in enumerate(self.levels):
            received = float(receiver.volume_for_level(float(level)))
            bottle = max(float(cfg.initial_volume_ml) - received, 0.0)
            for i, a in enumerate(self.alphas):
                for j, d in enumerate(self.durations):
                    plant.restore(bottle, received)
                    table[i, j, k] = plant.pour(float(a), float(d)).true_level_pct
        self._table = table

    def _index(self, values: np.ndarray, grid: np.ndarray, name: str) -> np.ndarray:
        idx = np.abs(values[:, None] - grid[None, :]).argmin(axis=1)
        off = np.abs(grid[idx] - values) > 1e-9
        if off.any():
            bad = values[off][0]
            raise ValueError(f"{name}={bad:g} is not on the model's grid {grid.tolist()}")
        return idx

    def predict_mean_var(
        self, Z: np.ndarray, *, check_input: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """Noise-free next levels (interpolated in the level) and zero variances.

        ``check_input=False`` skips the shape and finiteness checks of ``Z``; the
        actions are checked against the grid either way.
        """
        Z = check_array("Z", Z, shape=(None, 3)) if check_input else np.asarray(Z, np.float64)
        i = self._index(Z[:, 1], self.alphas, "alpha")
        j = self._index(Z[:, 2], self.durations, "d")
        x = np.clip(Z[:, 0], self.levels[0], self.levels[-1])
        pos = np.interp(x, self.levels, np.arange(self.levels.size))
        k0 = np.minimum(pos.astype(np.int64), self.levels.size - 2)
        frac = pos - k0
        lo = self._table[i, j, k0]
        hi = self._table[i, j, k0 + 1]
        # Below the tabulated range (a noisy measurement under 0 %) the pour adds the same.
        mean = lo + frac * (hi - lo) + (Z[:, 0] - x)
        return mean, np.zeros(Z.shape[0])

    def predict_mean_mde(
        self, Z: np.ndarray, mde: str = "variance", *, check_input: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """As :meth:`predict_mean_var`: every MDE of an exact model is zero."""
        if mde not in self.mde_kinds:
            check_mde_name(mde, self.mde_kinds)
        return self.predict_mean_var(Z, check_input=check_input)


#: The registry entry (declared in :data:`uamcts.models.registry.MODELS`).
MODEL_SPEC = ModelSpec(
    name="oracle",
    help="the noise-free simulated plant, MDE 0 (the best a model could do)",
    make=NominalPlantModel,
)
