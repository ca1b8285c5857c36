"""A third task as a user would write it, outside the package: fill a 1-d level.

The plant adds ``GAIN * a`` (plus a little noise) to a level for an action ``a`` of
:data:`ACTIONS`; the model ``toy-gain`` is the least-squares gain of the pours of a data
set, its variance the residual variance; the planners plan on the engine's toy problem
(:class:`~uamcts.engine.examples.ToyFillProblem`) of the model's predicted increments, to
end in the settings' goal window. The task brings its settings class (its fields become
``uamcts reproduce`` options), its study object and its record; one line registers it.

Loaded by ``uamcts --plugin toy_task_plugin reproduce --task toy ...`` with this folder
on ``PYTHONPATH``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from uamcts._params import setting
from uamcts.engine.examples import ToyFillProblem
from uamcts.models import ModelSpec, fit_model, model_from_dict, register_model
from uamcts.models.fileformat import expect_keys, make_document, read_header
from uamcts.study.seeds import episode_planner, trial_plant_seed
from uamcts.study.tasks import TaskSettings, TaskSpec, register_task

ACTIONS = (1.0, 2.0, 4.0)
GAIN = 0.8  # the plant's true gain; the data say how well a model knows it
FORMAT = "toy_task_plugin.Gain"


@dataclass(frozen=True)
class ToySettings(TaskSettings):
    """The toy task's settings: its goal window."""

    window_low: float = setting(6.0, help="--task toy: the goal window's lower edge", low=0.0)
    window_high: float = setting(8.0, help="--task toy: the goal window's upper edge")

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.window_high > self.window_low:
            raise ValueError(f"window_high must be above window_low, got {self.window_high}")


class GainModel:
    """``level + gain * a`` with the residual variance of the fit as its MDE."""

    def __init__(self, gain: float, var: float) -> None:
        self.gain, self.var = float(gain), float(var)

    @classmethod
    def fit(cls, X: np.ndarray, y: np.ndarray, seed: int) -> GainModel:
        a = X[:, 0]
        gain = float(a @ y / (a @ a))
        return cls(gain, float(np.mean((y - gain * a) ** 2)))

    def to_dict(self) -> dict[str, Any]:
        return make_document(FORMAT, 1, {"gain": self.gain, "var": self.var})

    @classmethod
    def from_dict(cls, doc: Any, source: str = "<dict>") -> GainModel:
        content = expect_keys(
            read_header(doc, source, FORMAT, 1), ("gain", "var"), "content", ValueError
        )
        return cls(content["gain"], content["var"])


@dataclass(frozen=True)
class ToyStep:
    level: float
    action: float
    iterations: int


@dataclass(frozen=True)
class ToyEpisode:
    success: bool
    success_measured: bool
    n_actions: int
    hit_action_limit: bool
    final_level: float
    steps: tuple[ToyStep, ...] = field(default=())

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["steps"] = [asdict(s) for s in self.steps]
        return d


@dataclass(frozen=True)
class ToyRow:
    size: int
    gain: float
    fit_warnings: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {"dataset_size": self.size, "gain": self.gain}


def _pours(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    a = rng.choice(ACTIONS, size=n)
    return a[:, None], GAIN * a + rng.normal(0.0, 0.2, size=n)


class ToyStudy:
    paper_table2: ClassVar[dict[str, Any]] = {}

    def check(self, settings: Any) -> None:
        pass

    def fit(self, settings: Any) -> tuple[dict[int, Any], dict[int, GainModel]]:
        rng = np.random.default_rng(settings.data_seed)
        data = {s: _pours(s, rng) for s in settings.sizes}
        return data, {s: fit_model(settings.fitted_model, *data[s]) for s in settings.sizes}

    def save_datasets(self, data: dict[int, Any], folder: Path) -> None:
        folder.mkdir(exist_ok=True)
        for s, (X, y) in data.items():
            np.savetxt(folder / f"train_{s}.csv", np.c_[X, y], delimiter=",", header="a,dx")

    def table1(self, models: dict[int, GainModel], data: Any) -> list[ToyRow]:
        return [ToyRow(s, m.gain) for s, m in models.items()]

    def format_table1(self, rows: list[ToyRow]) -> str:
        return "\n".join(["Toy Table I (fitted gain)", *(f"{r.size}: {r.gain:.3f}" for r in rows)])

    def report_table1(self, rows: list[ToyRow]) -> list[str]:
        return ["| size | gain |", "|---|---|", *(f"| {r.size} | {r.gain:.3f} |" for r in rows)]

    def episode(
        self, settings: Any, model_doc: dict[str, Any], planner: str, size: int, trial: int
    ) -> dict[str, Any]:
        model = model_from_dict(model_doc)
        low, high = settings.window_low, settings.window_high
        problem = ToyFillProblem(
            [model.gain * a for a in ACTIONS], [model.var] * len(ACTIONS), low, high
        )
        plan = episode_planner(settings, problem, planner, trial, size)
        noise = np.random.default_rng(trial_plant_seed(settings, trial))
        level, steps = 0.0, []
        while level < low and len(steps) < settings.max_actions:
            action, info = plan.plan(np.array([level]))
            a = ACTIONS[int(np.argmin(np.abs(problem.delta - float(action[0]))))]
            level += GAIN * a + float(noise.normal(0.0, 0.2))
            steps.append(ToyStep(level, a, int(info.iterations)))
        ok = low <= level <= high
        limit = len(steps) >= settings.max_actions and level < low
        return ToyEpisode(ok, ok, len(steps), limit, level, tuple(steps)).to_dict()

    def success_rule(self) -> str:
        return "the final level lies in the goal window."

    def figures(self, outcome: Any, models: Any) -> list[tuple[str, str, str | None]]:
        return []


TOY = ToyStudy()

register_model(
    ModelSpec(
        "toy-gain",
        "least-squares gain of the pours",
        fit=GainModel.fit,
        from_dict=GainModel.from_dict,
        format=FORMAT,
        task="toy",
    )
)
register_task(
    TaskSpec(
        name="toy",
        help="a 1-d level to a goal window (a plugin)",
        default_model="toy-gain",
        mde_kinds=("variance",),
        action_kinds=("grid",),
        measures=("direct",),
        knob=False,
        runner="toy_task_plugin:TOY",
        settings=ToySettings,
        record="toy_task_plugin:ToyEpisode",
    )
)
