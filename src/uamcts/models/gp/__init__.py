"""The Gaussian-process model of the paper (Sec. IV-B, V-C), registered as ``"gp"``, and
its literal reading without our preprocessing, registered as ``"gp-paper"``.

- :mod:`~uamcts.models.gp.settings`: kernel and noise choices, validation, hyperparameters.
- :mod:`~uamcts.models.gp.predictor`: the batched numpy posterior (the planners' hot path).
- :mod:`~uamcts.models.gp.estimator`: :class:`GPModel`, the scikit-learn estimator.
- :mod:`~uamcts.models.gp.io`: the saved document of a GP.

See ``docs/model.md``.
"""

from __future__ import annotations

from typing import Any

from uamcts.models.fileformat import ModelFileError
from uamcts.models.gp.estimator import GPModel, shared_input_predictor
from uamcts.models.gp.io import FORMAT_NAME, FORMAT_VERSION
from uamcts.models.gp.settings import JITTER, KERNELS, NOISE_MODES, GPHyperparameters
from uamcts.models.registry import ModelSpec

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "GP_NAME",
    "JITTER",
    "KERNELS",
    "NOISE_MODES",
    "PAPER_GP_NAME",
    "GPHyperparameters",
    "GPModel",
    "ModelFileError",
    "shared_input_predictor",
]

GP_NAME = "gp"
"""The registry name of the project's GP."""
PAPER_GP_NAME = "gp-paper"
"""The registry name of the paper's GP read literally."""


def _fit_gp(X: Any, y: Any, seed: int) -> GPModel:
    # The defaults with the seed of the optimizer's restarts; seed 0 is ``GPModel()``.
    return GPModel(random_state=seed).fit(X, y)


def _fit_gp_paper(X: Any, y: Any, seed: int) -> GPModel:
    # scikit-learn's defaults around the paper's kernel: raw features and target, no
    # noise term (only the 1e-10 jitter), no optimizer restarts.
    return GPModel(
        noise="none",
        normalize_y=False,
        scale_features=False,
        n_restarts_optimizer=0,
        random_state=seed,
    ).fit(X, y)


#: The registry entry (declared in :data:`uamcts.models.registry.MODELS`).
MODEL_SPEC = ModelSpec(
    name=GP_NAME,
    help="Gaussian process, DotProduct + RationalQuadratic kernel (the paper's model)",
    fit=_fit_gp,
    from_dict=GPModel.from_dict,
    format=FORMAT_NAME,
)
# Saved as a GP document (its settings are in it), read back by the "gp" spec.
PAPER_MODEL_SPEC = ModelSpec(
    name=PAPER_GP_NAME,
    help="the paper's GP read literally: raw features and target, no noise term, "
    "scikit-learn's defaults",
    fit=_fit_gp_paper,
)
