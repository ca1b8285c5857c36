"""The tasks a reproduction can run (``uamcts reproduce --task``), registered once.

A :class:`TaskSpec` names what the settings check (the models of the task, its MDE rules,
action spaces and measurements, whether the MDE-quality knob applies) and where its study
code lives: ``runner``, ``"module:attribute"`` of an object with the
:class:`StudyTask` methods, imported on first use so that checking settings stays light.
Every list of task names derives from this registry (``--task`` choices, the settings'
check). The built-in tasks:

- ``pouring``: the paper's task (:mod:`uamcts.experiments.pouring_study`);
- ``mixing``: two bottles, water and a dye concentrate, to a target level and
  concentration (:mod:`uamcts.experiments.mixing_study`, ``docs/mixing.md``).

How to add one: ``docs/architecture.md``.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from uamcts._registry import Registry
from uamcts.mixing.task import MIXING_MDE_KINDS
from uamcts.pouring.task import ACTION_KINDS, MDE_KINDS

if TYPE_CHECKING:
    from uamcts.experiments.outcome import ReproductionOutcome
    from uamcts.experiments.settings import ReproduceSettings

__all__ = [
    "DEFAULT_TASK",
    "TASKS",
    "StudyTask",
    "TaskSpec",
    "get_task",
    "register_task",
    "task_names",
    "unregister_task",
]

DEFAULT_TASK = "pouring"
"""The task of a reproduction without ``--task`` (every folder written before tasks)."""


class StudyTask(Protocol):
    """What a task's study code provides to the reproduction (one object per task).

    ``check`` refuses settings that the task cannot run, with a message naming the
    setting (called before anything is written); ``fit`` makes the data sets of the
    settings' data seed and fits one model per size; ``save_datasets`` writes the data
    sets into a folder; ``table1`` scores the models on the test set (rows with
    ``to_dict()``), ``format_table1`` prints them and
    ``report_table1`` gives them as Markdown lines; ``episode`` runs one episode and
    returns its record (every record has ``success``, ``success_measured``,
    ``n_actions``, ``hit_action_limit``, ``x_ref``, ``tolerance``, ``final_true_level``
    and ``steps``); ``success_rule`` says in one sentence what success means;
    ``figures`` draws the report's figures into the outcome's folder and returns
    ``(title, file name, caption or None)`` each; ``paper_table2`` holds the paper's
    Table II numbers of the task, ``{planner: {size: (success, actions mean, std)}}``,
    empty when the paper has none.
    """

    paper_table2: Mapping[str, Mapping[int, tuple[float, float, float]]]

    def check(self, settings: ReproduceSettings) -> None:
        """Refuse settings the task cannot run (before anything is written)."""

    def fit(self, settings: ReproduceSettings) -> tuple[Any, dict[int, Any]]: ...

    def save_datasets(self, data: Any, folder: Path) -> None: ...

    def table1(self, models: Mapping[int, Any], data: Any) -> list[Any]: ...

    def format_table1(self, rows: Sequence[Any]) -> str: ...

    def report_table1(self, rows: Sequence[Any]) -> list[str]: ...

    def episode(
        self,
        settings: ReproduceSettings,
        model_doc: dict[str, Any],
        planner: str,
        size: int,
        trial: int,
    ) -> dict[str, Any]: ...

    def success_rule(self) -> str: ...

    def figures(
        self, outcome: ReproductionOutcome, models: Mapping[int, Any]
    ) -> list[tuple[str, str, str | None]]: ...


@dataclass(frozen=True)
class TaskSpec:
    """A task of the reproduction.

    Attributes:
        name: the name ``--task`` takes.
        help: one line for ``--help``.
        default_model: the model of a run that names none.
        mde_kinds: the task's MDE rules; the first is the default.
        action_kinds: the action spaces the task supports.
        measures: how its state can be measured; the first is the default.
        knob: whether ``mde_rho`` (the MDE-quality knob) applies.
        settings: the names of the settings fields that only this task reads.
        runner: ``"module:attribute"`` of its :class:`StudyTask`.
        record: ``"module:attribute"`` of the dataclass whose ``to_dict()`` an episode
            record holds (its ``steps`` typed ``tuple[StepClass, ...]``); the records of
            ``results.jsonl`` are checked against its fields when read
            (:mod:`uamcts.experiments.records`). Empty: only the fields every task's
            records have are checked.
    """

    name: str
    help: str
    default_model: str
    mde_kinds: tuple[str, ...]
    action_kinds: tuple[str, ...]
    measures: tuple[str, ...]
    knob: bool
    runner: str
    settings: tuple[str, ...] = field(default=())
    record: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name or self.name != self.name.strip():
            raise ValueError(f"task name must be a non-empty, unpadded string, got {self.name!r}")
        if ":" not in self.runner:
            raise ValueError(f"task {self.name!r}: runner must be 'module:attribute'")
        if self.record and ":" not in self.record:
            raise ValueError(f"task {self.name!r}: record must be 'module:attribute'")
        for attr in ("mde_kinds", "action_kinds", "measures"):
            if not getattr(self, attr):
                raise ValueError(f"task {self.name!r}: {attr} must name at least one")

    def study(self) -> StudyTask:
        """The task's study code (imported on first use)."""
        module, attr = self.runner.split(":")
        study: StudyTask = getattr(importlib.import_module(module), attr)
        return study


#: The tasks; the built-in ones are registered below.
TASKS: Registry[TaskSpec] = Registry("task", TaskSpec)
#: Add a task (registering the same spec again does nothing).
register_task = TASKS.register
#: Remove a task and return its spec.
unregister_task = TASKS.unregister
#: The task names: the built-in ones, then the others in registration order.
task_names = TASKS.names
#: The task ``name``; an unknown name raises :class:`ValueError` naming ``what``.
get_task = TASKS.get


register_task(
    TaskSpec(
        name=DEFAULT_TASK,
        help="the paper's task: one bottle, a target level",
        default_model="gp",
        mde_kinds=MDE_KINDS,
        action_kinds=ACTION_KINDS,
        measures=("direct", "camera"),
        knob=True,
        runner="uamcts.experiments.pouring_study:POURING",
        record="uamcts.experiments.episode:EpisodeResult",
    )
)
register_task(
    TaskSpec(
        name="mixing",
        help="two bottles (water, dye concentrate), a target level and concentration",
        default_model="mixing-gp",
        mde_kinds=MIXING_MDE_KINDS,
        action_kinds=("grid",),
        measures=("direct", "camera"),
        knob=False,
        runner="uamcts.experiments.mixing_study:MIXING",
        settings=("tolerance_y", "inflation_signs"),
        record="uamcts.mixing.episode:MixingEpisodeResult",
    )
)
