"""The Gaussian-process model of the paper (Sec. IV-B, V-C), registered as ``"gp"``.

- :mod:`~uamcts.models.gp.settings`: kernel and noise choices, validation, hyperparameters.
- :mod:`~uamcts.models.gp.predictor`: the batched numpy posterior (the planners' hot path).
- :mod:`~uamcts.models.gp.estimator`: :class:`GPModel`, the scikit-learn estimator.
- :mod:`~uamcts.models.gp.io`: the saved document of a GP.

See ``docs/model.md``.
"""

from __future__ import annotations

from typing import Any

from uamcts.models.fileformat import ModelFileError
from uamcts.models.gp.estimator import GPModel
from uamcts.models.gp.io import FORMAT_NAME, FORMAT_VERSION
from uamcts.models.gp.settings import JITTER, KERNELS, NOISE_MODES, GPHyperparameters
from uamcts.models.registry import ModelSpec, register_model

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "JITTER",
    "KERNELS",
    "NOISE_MODES",
    "GPHyperparameters",
    "GPModel",
    "ModelFileError",
]


def _fit_gp(X: Any, y: Any, seed: int) -> GPModel:
    # The defaults with the seed of the optimizer's restarts; seed 0 is ``GPModel()``.
    return GPModel(random_state=seed).fit(X, y)


register_model(
    ModelSpec(
        name="gp",
        help="Gaussian process, DotProduct + RationalQuadratic kernel (the paper's model)",
        fit=_fit_gp,
        from_dict=GPModel.from_dict,
        format=FORMAT_NAME,
    )
)
