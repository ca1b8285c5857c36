"""The mixing task's column of the benchmark matrix (``uamcts bench --task mixing``,
``docs/performance.md``, "Mixing task"): its decisions, its GPs and its timed task.

Benchmark decision ``i`` of the mixing task pairs with pouring decision ``i``: the
``mixing-gp`` of each size fitted on :func:`uamcts.mixing.data.make_mixing_datasets` of
the data seed, targets drawn with :func:`uamcts.mixing.episode.draw_mixing_targets`,
MCTS-inflated with ``inflation_signs`` :data:`MIXING_INFLATION_SIGNS`.
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from uamcts.bench.timed import timed_class

__all__ = ["MIXING_INFLATION_SIGNS", "fit_mixing_models", "mixing_decisions", "mixing_task"]

#: MCTS-inflated's directions on the mixing task in the benchmark: the level pushed up
#: (the paper's conservative choice), the concentration left at the mean.
MIXING_INFLATION_SIGNS = (1, 0)

#: The generators of the mixing targets: independent of the pouring ones.
_TARGET_STREAM = 13


def mixing_decisions(seed: int, targets: int) -> list[tuple[float, float, float, float]]:
    """``targets`` mixing targets ``(x_ref, y_ref)`` drawn with
    :func:`~uamcts.mixing.episode.draw_mixing_targets` (seed ``seed``), two decisions each
    as for pouring: from the empty receiver, and from half-way to the goal level at the
    target concentration. Rows ``(x_ref, y_ref, level, concentration)``."""
    from uamcts.mixing.episode import draw_mixing_targets
    from uamcts.mixing.plant import MixingPlantConfig
    from uamcts.mixing.problem import MixingProblemConfig, reachable_concentrations

    plant = MixingPlantConfig()
    tol = MixingProblemConfig.tolerance
    rng = np.random.default_rng(np.random.SeedSequence([seed, _TARGET_STREAM]))
    out = []
    for _ in range(targets):
        x_ref, y_ref = draw_mixing_targets(rng, plant)
        half = round(0.5 * (x_ref - tol), 2)
        lo, hi = reachable_concentrations(plant, half)
        out += [(x_ref, y_ref, 0.0, 0.0), (x_ref, y_ref, half, float(np.clip(y_ref, lo, hi)))]
    return out


def fit_mixing_models(data_seed: int, sizes: Sequence[int]) -> dict[int, Any]:
    """The ``mixing-gp`` of each size, fitted on the nested training sets of
    ``make_mixing_datasets(data_seed)`` (randomness seed ``data_seed``)."""
    from uamcts.mixing.data import make_mixing_datasets
    from uamcts.mixing.model import MIXING_GP_NAME
    from uamcts.models import fit_model

    data = make_mixing_datasets(data_seed)
    logging.getLogger("uamcts").setLevel(logging.ERROR)
    out = {}
    for size in sizes:
        train = data.train[size]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # few-point GP fits warn at their bounds
            out[size] = fit_model(MIXING_GP_NAME, train.features, train.targets, seed=data_seed)
    return out


def mixing_task(model: Any, x_ref: float, y_ref: float) -> Any:
    """The mixing task (target ``(x_ref, y_ref)``) with a stopwatch on its model call."""
    from uamcts.mixing.problem import MixingProblem, MixingProblemConfig

    cfg = MixingProblemConfig(x_ref=x_ref, y_ref=y_ref, inflation_signs=MIXING_INFLATION_SIGNS)
    return timed_class(MixingProblem)(model, cfg)
