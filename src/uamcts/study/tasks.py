"""The task protocol of a reproduction (``uamcts reproduce --task``) and its registry.

A :class:`TaskSpec` names what the settings check (the models of the task, its MDE rules,
action spaces and measurements, whether the MDE-quality knob applies), the frozen
:class:`TaskSettings` class of the settings only the task reads, and where its study
code lives: ``runner``, ``"module:attribute"`` of an object with the :class:`StudyTask`
methods, imported on first use so that checking settings stays light. Every list of task
names derives from this registry (``--task`` choices, the settings' check). The built-in
tasks are declared in :data:`TASKS`, one line each, a plugin's with one
:func:`register_task` line; how to add one: ``docs/architecture.md``.

The reproduction's settings (``Any``) and its outcome are typed ``Any``
here: this layer lies below the experiments that define them.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Protocol

from uamcts._params import check_ranges
from uamcts._registry import Registry

__all__ = [
    "DEFAULT_TASK",
    "TASKS",
    "StudyTask",
    "TaskSettings",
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
    ``n_actions``, ``hit_action_limit`` and ``steps``; the rest is the task's, described
    by ``TaskSpec.record``); ``success_rule`` says in one sentence what success means;
    ``figures`` draws the report's figures into the outcome's folder and returns
    ``(title, file name, caption or None)`` each; ``paper_table2`` holds the paper's
    Table II numbers of the task, ``{planner: {size: (success, actions mean, std)}}``,
    empty when the paper has none. Optionally ``check_data_file(path)`` raises
    :class:`ValueError` for a data-set file that ``save_datasets`` would not have written
    (``uamcts check`` reads the data sets with it).
    """

    paper_table2: Mapping[str, Mapping[int, tuple[float, float, float]]]

    def check(self, settings: Any) -> None:
        """Refuse settings the task cannot run (before anything is written)."""

    def fit(self, settings: Any) -> tuple[Any, dict[int, Any]]: ...

    def save_datasets(self, data: Any, folder: Path) -> None: ...

    def table1(self, models: Mapping[int, Any], data: Any) -> list[Any]: ...

    def format_table1(self, rows: Sequence[Any]) -> str: ...

    def report_table1(self, rows: Sequence[Any]) -> list[str]: ...

    def episode(
        self,
        settings: Any,
        model_doc: dict[str, Any],
        planner: str,
        size: int,
        trial: int,
    ) -> dict[str, Any]: ...

    def success_rule(self) -> str: ...

    def figures(
        self, outcome: Any, models: Mapping[int, Any]
    ) -> list[tuple[str, str, str | None]]: ...


@dataclass(frozen=True)
class TaskSettings:
    """The settings of a reproduction that only its task reads: each task subclasses it
    as a frozen dataclass whose fields are declared with
    :func:`~uamcts._params.setting` (their help, ``uamcts reproduce`` flag and
    range), so that the command's options, the range checks and the task's part of the
    settings id come from the fields. :meth:`check` adds the checks that need the run's
    other settings (``run``: the ``RunSettings`` part of the reproduction).

    ``carried``: fields a ``settings.json`` of the task holds although the task does not
    read them, with the one value they have there (the built-in tasks' documents hold
    every built-in task's fields, as before each task had its own settings).
    """

    carried: ClassVar[Mapping[str, Any]] = {}

    def __post_init__(self) -> None:
        check_ranges(self)

    def check(self, run: Any) -> None:
        """Refuse these settings with the run's settings ``run`` (nothing by default)."""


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
        settings: the :class:`TaskSettings` subclass of the settings only this task
            reads.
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
    settings: type[TaskSettings] = TaskSettings
    record: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name or self.name != self.name.strip():
            raise ValueError(f"task name must be a non-empty, unpadded string, got {self.name!r}")
        if ":" not in self.runner:
            raise ValueError(f"task {self.name!r}: runner must be 'module:attribute'")
        if self.record and ":" not in self.record:
            raise ValueError(f"task {self.name!r}: record must be 'module:attribute'")
        if not (isinstance(self.settings, type) and issubclass(self.settings, TaskSettings)):
            raise ValueError(f"task {self.name!r}: settings must be a TaskSettings class")
        for attr in ("mde_kinds", "action_kinds", "measures"):
            if not getattr(self, attr):
                raise ValueError(f"task {self.name!r}: {attr} must name at least one")

    def study(self) -> StudyTask:
        """The task's study code (imported on first use)."""
        module, attr = self.runner.split(":")
        study: StudyTask = getattr(importlib.import_module(module), attr)
        return study


#: The tasks: the built-in ones, one line each (their specs, imported on first use),
#: then those registered by plugins.
TASKS: Registry[TaskSpec] = Registry(
    "task",
    TaskSpec,
    builtin={
        DEFAULT_TASK: "uamcts.pouring.settings:POURING_TASK",
        "mixing": "uamcts.mixing.settings:MIXING_TASK",
    },
)
#: Add a task (registering the same spec again does nothing).
register_task = TASKS.register
#: Remove a task and return its spec.
unregister_task = TASKS.unregister
#: The task names: the built-in ones, then the others in registration order.
task_names = TASKS.names
#: The task ``name``; an unknown name raises :class:`ValueError` naming ``what``.
get_task = TASKS.get
