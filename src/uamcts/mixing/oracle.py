"""The noise-free mixing plant as a model: the ceiling of the mixing task
(``docs/mixing.md``).

:class:`MixingPlantModel` predicts the next ``(level, concentration)`` with the plant
itself, run without noise from the state that ``(level, concentration)`` implies: the
receiver holds ``V = volume_for_level(x)``, of which ``V y / concentrate`` came from the dye
bottle and the rest from the water bottle (the state is Markov). A bottle's pour depends
on its own fill only (and on the receiver's brim), so it is the pouring oracle's
(:class:`~uamcts.pouring.oracle.NominalPlantModel`) pour from the level that the bottle's
own share of the receiver would have alone. Its variance is zero. Registered as
``"mixing-oracle"`` for the task ``"mixing"``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from uamcts._validation import check_array
from uamcts.mixing.plant import MixingPlantConfig
from uamcts.models.registry import ModelSpec
from uamcts.pouring.oracle import NominalPlantModel
from uamcts.pouring.plant import DEFAULT_ALPHA_GRID, DEFAULT_D_GRID

__all__ = ["MIXING_ORACLE_NAME", "MixingPlantModel"]

MIXING_ORACLE_NAME = "mixing-oracle"


class MixingPlantModel:
    """Noise-free predictions on ``(level, concentration, bottle, alpha, d)``, variance 0.

    Grid actions only (the pouring oracle's table, ``grid_only``). A pour that the
    pouring plant would spill over the brim of a receiver holding the bottle's share
    alone is cut there; the mixing receiver, which holds at least that share, overflows
    first, and its level is then the brim (the spilled mixture keeps its concentration).
    """

    n_features = 5
    n_outputs = 2
    #: Predicts grid actions only.
    grid_only = True

    def __init__(
        self,
        plant_config: MixingPlantConfig | None = None,
        alphas: Sequence[float] = DEFAULT_ALPHA_GRID,
        durations: Sequence[float] = DEFAULT_D_GRID,
    ) -> None:
        pc = MixingPlantConfig() if plant_config is None else plant_config
        if not isinstance(pc, MixingPlantConfig):
            raise TypeError(f"plant_config must be a MixingPlantConfig, got {pc!r}")
        water = NominalPlantModel(pc.water, alphas, durations)
        dye = water if pc.dye == pc.water else NominalPlantModel(pc.dye, alphas, durations)
        self._pours = (water, dye)
        self._receiver = pc.water.receiver
        self._capacity = float(self._receiver.capacity_ml)
        self._brim = float(self._receiver.brim_level_pct)
        self._c = float(pc.concentrate)

    def predict_mean_var(
        self, Z: np.ndarray, *, check_input: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """Noise-free next states ``(B, 2)`` and zero variances ``(B, 2)``."""
        Z = check_array("Z", Z, shape=(None, 5)) if check_input else np.asarray(Z, np.float64)
        x = np.clip(Z[:, 0], 0.0, self._brim)
        y = np.clip(Z[:, 1], 0.0, self._c)
        bottle = Z[:, 2]
        if not np.isin(bottle, (0.0, 1.0)).all():
            raise ValueError(
                f"bottle must be 0 or 1, got {bottle[~np.isin(bottle, (0.0, 1.0))][0]}"
            )
        volume = np.asarray(self._receiver.volume_for_level(x), dtype=np.float64)
        dye = volume * (y / self._c)
        is_dye = bottle == 1.0
        given = np.where(is_dye, dye, volume - dye)
        own_level = np.asarray(self._receiver.level_pct(given), dtype=np.float64)
        poured = np.zeros(Z.shape[0])
        for b, model in enumerate(self._pours):
            rows = is_dye if b == 1 else ~is_dye
            if rows.any():
                q = np.column_stack([own_level[rows], Z[rows, 3], Z[rows, 4]])
                after, _ = model.predict_mean_var(q, check_input=False)
                after_ml = np.asarray(self._receiver.volume_for_level(after), dtype=np.float64)
                poured[rows] = np.maximum(after_ml - given[rows], 0.0)
        total = volume + poured
        new_dye = dye + np.where(is_dye, poured, 0.0)
        conc = np.where(total > 0.0, self._c * new_dye / np.maximum(total, 1e-300), 0.0)
        level = np.asarray(
            self._receiver.level_pct(np.minimum(total, self._capacity)), dtype=np.float64
        )
        return np.column_stack([level, conc]), np.zeros((Z.shape[0], 2))


#: The registry entry (declared in :data:`uamcts.models.registry.MODELS`).
MODEL_SPEC = ModelSpec(
    name=MIXING_ORACLE_NAME,
    help="mixing task: the noise-free simulated plant, variance 0 (the ceiling)",
    make=MixingPlantModel,
    task="mixing",
)
