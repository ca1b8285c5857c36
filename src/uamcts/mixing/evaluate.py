"""The mixing task's Table I: the test MSE of each output for each training size.

:func:`mixing_table1` fits the model named ``model`` (default ``mixing-gp``) on each
nested training set of :func:`~uamcts.mixing.data.make_mixing_datasets` and scores it on
the test set, per output (level in (% level)^2, concentration in (g/l)^2).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from uamcts.mixing.data import MixingDatasets
from uamcts.mixing.model import MIXING_GP_NAME
from uamcts.models import fit_model, get_model_spec

__all__ = ["MixingTable1Row", "mixing_table1"]


@dataclass(frozen=True)
class MixingTable1Row:
    """One training size: its test MSE of the level and of the concentration."""

    size: int
    mse_level: float
    mse_concentration: float


def mixing_table1(
    data: MixingDatasets, model: str = MIXING_GP_NAME, *, seed: int = 0
) -> list[MixingTable1Row]:
    """The test MSE per output of ``model`` fitted on each training set, largest first."""
    spec = get_model_spec(model)
    if spec.task != "mixing":
        raise ValueError(f"model {model!r} is a model of the {spec.task} task, not of mixing")
    rows = []
    for size in sorted(data.train, reverse=True):
        train = data.train[size]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # few-point GP fits warn at their bounds
            fitted = fit_model(model, train.features, train.targets, seed=seed)
        mean, _ = fitted.predict_mean_var(data.test.features)
        mse = ((np.asarray(mean) - data.test.targets) ** 2).mean(axis=0)
        rows.append(MixingTable1Row(size, float(mse[0]), float(mse[1])))
    return rows
