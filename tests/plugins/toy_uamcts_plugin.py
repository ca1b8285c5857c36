"""A plugin as a user would write it, outside the package: planners and a model.

- planner ``ua-select-only``: UA-MCTS-1's selection (eq. 4) with plain MCTS's full
  expansion, an ablation of Alg. 3; its selection and backup bring their compiled
  kernels along, and ``uamcts tune`` can tune its ``tau``.
- planner ``uct-numpy``: plain MCTS with a selection of its own that has no compiled
  kernel (the planner says so).
- planner ``toy-bonus``: UCT whose exploration constant is raised by ``toy_bonus``, a
  hyperparameter it declares of its own (an option ``--toy-bonus`` of ``uamcts
  reproduce``, tunable by ``uamcts tune``).
- model ``toy-knn``: the mean of the k nearest training pours, a variance that grows
  with the distance to them; saved and loaded through the package's file format.

Loaded by ``uamcts --plugin toy_uamcts_plugin ...`` with this folder on ``PYTHONPATH``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

import uamcts
from uamcts.engine.strategies import (
    FullExpansion,
    ModelStep,
    SumBackup,
    UCTSelection,
    UncertaintyAwareSelection,
    UniformRollout,
)
from uamcts.models import ModelSpec, VarianceMDEMixin, register_model
from uamcts.models.fileformat import (
    ModelFileError,
    expect_keys,
    json_array,
    make_document,
    read_header,
)

FORMAT = "toy_uamcts_plugin.KNN"


def _select_only(cfg: uamcts.PlannerConfig) -> uamcts.Phases:
    return uamcts.Phases(
        ModelStep(),
        UncertaintyAwareSelection(cfg.c_uct, cfg.tau),
        FullExpansion(),
        UniformRollout(),
        SumBackup(),
    )


class NumpyUCT(UCTSelection):
    """UCT, with no compiled kernel: a strategy that overrides ``select_child`` (or, as
    here, ``kernel``) runs on numpy."""

    def kernel(self) -> None:
        return None


def _uct(cfg: uamcts.PlannerConfig) -> uamcts.Phases:
    return uamcts.Phases(
        ModelStep(), NumpyUCT(cfg.c_uct), FullExpansion(), UniformRollout(), SumBackup()
    )


@dataclass(frozen=True)
class ToyBonusParameters:
    """The hyperparameter that ``toy-bonus`` declares of its own."""

    toy_bonus: float = uamcts.setting(
        0.5, help="toy-bonus: what it adds to the UCT constant c_uct", low=0.0, high=10.0
    )


def _bonus(cfg: uamcts.PlannerConfig) -> uamcts.Phases:
    selection = UCTSelection(cfg.c_uct + cfg.own["toy_bonus"])
    return uamcts.Phases(ModelStep(), selection, FullExpansion(), UniformRollout(), SumBackup())


class KNN(VarianceMDEMixin):
    """Mean of the ``k`` nearest rows (scaled features); variance = mean squared distance."""

    k = 3

    def __init__(self, X: np.ndarray, y: np.ndarray) -> None:
        self.X = np.asarray(X, dtype=float)
        self.y = np.asarray(y, dtype=float)
        self.scale = self.X.std(axis=0) + 1e-9

    @property
    def n_features(self) -> int:
        return int(self.X.shape[1])

    def predict_mean_var_prior(
        self, Z: Any, *, check_input: bool = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        Z = np.asarray(Z, dtype=float)
        d2 = (((Z[:, None, :] - self.X[None, :, :]) / self.scale) ** 2).sum(axis=2)
        k = min(self.k, self.X.shape[0])
        near = np.argsort(d2, axis=1)[:, :k]
        mean = self.y[near].mean(axis=1)
        var = np.take_along_axis(d2, near, axis=1).mean(axis=1)
        return mean, var, var + 1.0

    def to_dict(self) -> dict[str, Any]:
        return make_document(FORMAT, 1, {"X": self.X.tolist(), "y": self.y.tolist()})

    @classmethod
    def from_dict(cls, doc: Any, source: str = "<dict>") -> KNN:
        def fail(problem: str) -> ModelFileError:
            return ModelFileError(source, problem)

        content = expect_keys(read_header(doc, source, FORMAT, 1), ("X", "y"), "content", fail)
        return cls(json_array(content["X"], "X", 2, fail), json_array(content["y"], "y", 1, fail))


uamcts.register_planner(
    uamcts.PlannerSpec(
        "ua-select-only", "UA-select", _select_only, ("c_uct", "tau"),
        "UA-MCTS-1's selection with full expansion (an ablation of Alg. 3)",
        search_space={"tau": (1e-3, 100.0)},
    )
)  # fmt: skip
uamcts.register_planner(
    uamcts.PlannerSpec("uct-numpy", "UCT (numpy)", _uct, ("c_uct",), "MCTS without a kernel")
)
uamcts.register_planner(
    uamcts.PlannerSpec(
        "toy-bonus", "UCT+bonus", _bonus, ("c_uct",), "UCT with a larger exploration constant",
        parameters=ToyBonusParameters, search_space={"toy_bonus": (0.01, 10.0)},
    )
)  # fmt: skip
register_model(
    ModelSpec(
        "toy-knn",
        "k nearest pours; variance from the distance",
        fit=lambda X, y, seed: KNN(X, y),
        from_dict=KNN.from_dict,
        format=FORMAT,
    )
)
