"""Models with uncertainty behind one small interface (``docs/model.md``).

- :mod:`~uamcts.models.protocol`: :class:`UncertainRegressor`, the interface, and
  :class:`VarianceMDEMixin`, which implements most of it.
- :mod:`~uamcts.models.mde`: the MDE names and transforms.
- :mod:`~uamcts.models.registry`: models by name and by file format.
- :mod:`~uamcts.models.fileformat`: the JSON file format of saved models.
- :mod:`~uamcts.models.gp`: the Gaussian process, registered as ``"gp"`` (and ``"gp-paper"``).
- :mod:`~uamcts.models.ensemble`, :mod:`~uamcts.models.gbr`,
  :mod:`~uamcts.models.error_model`, :mod:`~uamcts.models.heteroscedastic`: other MDEs,
  registered as ``"gp-ensemble"``, ``"gbr-ensemble"``, ``"gp-error"``, ``"gp-hetero"``.
- :mod:`~uamcts.models.calibrated`: :class:`CalibratedModel`, any of them with a
  predictive distribution calibrated on its leave-one-out residuals (:func:`fit_calibrated`).
"""

from uamcts.models.calibrated import CalibratedModel, fit_calibrated
from uamcts.models.ensemble import GPEnsemble
from uamcts.models.error_model import GPErrorModel
from uamcts.models.fileformat import ModelFileError
from uamcts.models.gbr import GBREnsemble
from uamcts.models.gp import GPModel
from uamcts.models.heteroscedastic import HeteroscedasticGP
from uamcts.models.mde import (
    MDE_KINDS,
    MDEFunction,
    check_mde_name,
    mde_description,
    mde_function,
)
from uamcts.models.protocol import UncertainRegressor, VarianceMDEMixin
from uamcts.models.registry import (
    ModelSpec,
    fit_model,
    get_model_spec,
    load_model,
    model_from_dict,
    model_names,
    register_model,
    unregister_model,
)

__all__ = [
    "MDE_KINDS",
    "CalibratedModel",
    "GBREnsemble",
    "GPEnsemble",
    "GPErrorModel",
    "GPModel",
    "HeteroscedasticGP",
    "MDEFunction",
    "ModelFileError",
    "ModelSpec",
    "UncertainRegressor",
    "VarianceMDEMixin",
    "check_mde_name",
    "fit_calibrated",
    "fit_model",
    "get_model_spec",
    "load_model",
    "mde_description",
    "mde_function",
    "model_from_dict",
    "model_names",
    "register_model",
    "unregister_model",
]
