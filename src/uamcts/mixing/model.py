"""A model of the mixing task's 2-d next state: one GP per output (``docs/mixing.md``).

:class:`PerOutputGP` fits a :class:`uamcts.models.GPModel` to each target column (level,
concentration) on the features ``(level, concentration, bottle, alpha, d)`` and reports
``(B, 2)`` means and variances; the outputs are modelled as independent. It is saved as
one checksummed JSON document holding the two GPs' documents (``docs/model.md``,
"Writing a model"), and registered as ``mixing-gp`` for the task ``"mixing"``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from uamcts._validation import check_array
from uamcts.models import GPModel
from uamcts.models.fileformat import (
    ModelFileError,
    expect_keys,
    make_document,
    read_document,
    read_header,
    write_document,
)
from uamcts.models.gp import shared_input_predictor
from uamcts.models.registry import ModelSpec

__all__ = ["FORMAT_NAME", "FORMAT_VERSION", "MIXING_GP_NAME", "PerOutputGP"]

FORMAT_NAME = "uamcts.mixing.PerOutputGP"
FORMAT_VERSION = 1
MIXING_GP_NAME = "mixing-gp"
#: Measurement-noise variance each output's GP starts from: the level's (1 % level)^2
#: and the concentration's (0.1 g/l)^2, the plant's defaults.
_NOISE = ((1.0, (1e-2, 1e4)), (0.01, (1e-4, 1e2)))


class PerOutputGP:
    """Independent GPs, one per output, behind the mixing task's model interface:
    ``n_features`` (5), ``n_outputs`` (2), ``predict_mean_var(Z) -> ((B, 2), (B, 2))``."""

    n_features = 5
    n_outputs = 2

    def __init__(self, outputs: list[GPModel]) -> None:
        if len(outputs) != self.n_outputs or not all(isinstance(g, GPModel) for g in outputs):
            raise TypeError(f"outputs must be {self.n_outputs} GPModel instances")
        for g in outputs:
            if g.n_features != self.n_features:
                raise ValueError(f"each output's GP must take 5 features, got {g.n_features}")
        self.outputs = list(outputs)
        # The GPs share their features: one call computes the terms that depend on Z
        # only once (the same values as one call per GP, docs/performance.md).
        self._joint = shared_input_predictor(self.outputs)

    @classmethod
    def fit(cls, X: Any, y: Any, seed: int = 0) -> PerOutputGP:
        """One GP per column of ``y`` ``(n, 2)`` on ``X`` ``(n, 5)``, restarts seeded."""
        Xa = check_array("X", X, shape=(None, cls.n_features))
        ya = check_array("y", y, shape=(Xa.shape[0], cls.n_outputs))
        gps = [
            GPModel(noise_level=lvl, noise_bounds=bounds, random_state=seed).fit(Xa, ya[:, i])
            for i, (lvl, bounds) in enumerate(_NOISE)
        ]
        return cls(gps)

    def predict_mean_var_prior(
        self, Z: Any, *, check_input: bool = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Means, variances and prior variances, each ``(B, 2)``."""
        if self._joint is not None:
            if check_input:
                Z = check_array("Z", Z, shape=(None, self.n_features))
            return self._joint(Z)
        parts = [g.predict_mean_var_prior(Z, check_input=check_input) for g in self.outputs]
        return tuple(np.column_stack([p[j] for p in parts]) for j in range(3))  # type: ignore[return-value]

    def predict_mean_var(
        self, Z: Any, *, check_input: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        mean, var, _ = self.predict_mean_var_prior(Z, check_input=check_input)
        return mean, var

    def to_dict(self) -> dict[str, Any]:
        """The checksummed document of the model."""
        return make_document(
            FORMAT_NAME, FORMAT_VERSION, {"outputs": [g.to_dict() for g in self.outputs]}
        )

    @classmethod
    def from_dict(cls, doc: Any, source: str = "<dict>") -> PerOutputGP:
        """The model of a document; :class:`ModelFileError` naming ``source`` if invalid."""

        def fail(problem: str) -> ModelFileError:
            return ModelFileError(source, problem)

        content = expect_keys(
            read_header(doc, source, FORMAT_NAME, FORMAT_VERSION), ["outputs"], "content", fail
        )
        outs = content["outputs"]
        if not isinstance(outs, list) or len(outs) != cls.n_outputs:
            raise fail(f"content.outputs must be a list of {cls.n_outputs} GP documents")
        return cls([GPModel.from_dict(d, f"{source} outputs[{i}]") for i, d in enumerate(outs)])

    def save(self, path: str | os.PathLike[str]) -> Path:
        return write_document(path, self.to_dict())

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> PerOutputGP:
        return cls.from_dict(read_document(path), os.fspath(path))


#: The registry entry (declared in :data:`uamcts.models.registry.MODELS`).
MODEL_SPEC = ModelSpec(
    name=MIXING_GP_NAME,
    help="mixing task: one GP per output (level, concentration), independent",
    fit=PerOutputGP.fit,
    from_dict=PerOutputGP.from_dict,
    format=FORMAT_NAME,
    task="mixing",
)
