"""Random pours of the mixing plant and the paper-style data sets (``docs/mixing.md``).

A row is one pour: the measured state before it ``(level, concentration)``, the action
``(bottle, alpha, d)`` and the measured state after it (the 2-d regression target). As for
pouring (:mod:`uamcts.pouring.data`): sequences of uniformly random actions (bottle, then
grid tilt and hold time) from a reset plant until the measured level reaches
``nearly_full_pct``; a bottle that is empty is not chosen, and a sequence ends when both are.
The 40-pour set is collected, the 20, 10 and 5 are nested random subsets of it, and a
separate set of 20 pours is the test set.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from uamcts._validation import check_int, check_real
from uamcts.mixing.plant import MixingPlant, MixingPlantConfig
from uamcts.pouring.data import nested_datasets
from uamcts.pouring.plant import SeedLike, default_alpha_grid, default_d_grid, make_rng

__all__ = [
    "FEATURE_NAMES",
    "PAPER_SIZES",
    "TARGET_NAMES",
    "MixingDatasets",
    "MixingPours",
    "collect_mixing_pours",
    "make_mixing_datasets",
]

#: The training-set sizes of the paper's data sets: nested subsets of the largest.
PAPER_SIZES = (40, 20, 10, 5)
FEATURE_NAMES = ("level_before_pct", "concentration_before", "bottle", "alpha_rad", "duration_s")
TARGET_NAMES = ("level_after_pct", "concentration_after")


@dataclass(frozen=True)
class MixingPours:
    """Pours as arrays: ``features`` ``(n, 5)`` (:data:`FEATURE_NAMES`) and ``targets``
    ``(n, 2)`` (:data:`TARGET_NAMES`)."""

    features: np.ndarray
    targets: np.ndarray

    def __len__(self) -> int:
        return int(self.features.shape[0])

    def subset(self, index: np.ndarray) -> MixingPours:
        return MixingPours(self.features[index].copy(), self.targets[index].copy())


def collect_mixing_pours(
    plant: MixingPlant,
    n: int,
    rng: SeedLike,
    *,
    alpha_grid: Sequence[float] | None = None,
    d_grid: Sequence[float] | None = None,
    nearly_full_pct: float = 90.0,
) -> MixingPours:
    """``n`` random pours from ``plant``; ``rng`` draws the actions, the plant's own
    generator its noise."""
    n = check_int("n", n, low=1)
    nearly_full_pct = check_real("nearly_full_pct", nearly_full_pct, low=0.0, high=200.0)
    gen = make_rng(rng)
    alphas = default_alpha_grid() if alpha_grid is None else np.asarray(alpha_grid, float)
    ds = default_d_grid() if d_grid is None else np.asarray(d_grid, float)
    if alphas.ndim != 1 or alphas.size == 0 or ds.ndim != 1 or ds.size == 0:
        raise ValueError("alpha_grid and d_grid must be non-empty 1-d sequences")
    feats: list[list[float]] = []
    targets: list[list[float]] = []
    while len(feats) < n:
        state = plant.reset()
        if plant.is_empty(0) and plant.is_empty(1):
            raise ValueError("both bottles are empty when full: nothing can be poured")
        while len(feats) < n and state[0] < nearly_full_pct:
            full = [b for b in (0, 1) if not plant.is_empty(b)]
            if not full:
                break
            bottle = full[int(gen.integers(len(full)))]
            alpha = float(alphas[gen.integers(alphas.size)])
            d = float(ds[gen.integers(ds.size)])
            res = plant.pour(bottle, alpha, d)
            nxt = (res.measured_level_pct, res.measured_concentration)
            feats.append([state[0], state[1], float(bottle), alpha, d])
            targets.append(list(nxt))
            state = nxt
    return MixingPours(np.asarray(feats), np.asarray(targets))


@dataclass(frozen=True)
class MixingDatasets:
    """``train[40]`` random pours, ``train[20]``, ``train[10]``, ``train[5]`` nested
    random subsets of it, and an independent ``test`` set."""

    train: dict[int, MixingPours]
    test: MixingPours
    train_indices: dict[int, np.ndarray]
    seed: int


def make_mixing_datasets(
    seed: int,
    plant_config: MixingPlantConfig | None = None,
    *,
    sizes: Sequence[int] = PAPER_SIZES,
    n_test: int = 20,
) -> MixingDatasets:
    """The nested training sets and a separate test set, all from ``seed`` (split into
    independent streams for the plants, the actions and the subsets)."""
    cfg = MixingPlantConfig() if plant_config is None else plant_config

    def collect(n: int, plant_seed: np.random.SeedSequence, action_seed: Any) -> MixingPours:
        return collect_mixing_pours(MixingPlant(cfg, seed=plant_seed), n, action_seed)

    train, test, indices = nested_datasets(seed, sizes, n_test, collect)
    return MixingDatasets(train=train, test=test, train_indices=indices, seed=seed)
