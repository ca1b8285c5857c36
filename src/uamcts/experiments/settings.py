"""The settings of a reproduction (the seeds of its episodes: :mod:`uamcts.study.seeds`).

:class:`ReproduceSettings` holds everything that determines a reproduction's results, in
three parts: the run's (:class:`RunSettings`: budget, seeds, planners, sizes, models,
the task), the planners' parameters (:class:`PlannerParameters`, with those planners
declare of their own) and the task's own (a :class:`~uamcts.study.tasks.TaskSettings` of
the task's ``TaskSpec.settings``). Its :meth:`~ReproduceSettings.identity_hash` is the
``settings_id`` of every episode record: a hash of the three parts' fields in one flat
dict, in the shape the first result folders had (:func:`~uamcts.study.migrate.first_form`),
so that older folders resume (a planner's own parameter: where its planner runs). The
defaults and the seeding scheme are listed in ``docs/defaults.md`` (section "Experiment").
"""

from __future__ import annotations

import argparse
import hashlib
import json
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from typing import Any

from uamcts._params import applies, check_applies, check_ranges, declarations, setting
from uamcts._validation import check_int
from uamcts.engine.config import (
    MAX_ITERATIONS,
    MAX_SECONDS,
    PlannerConfig,
    check_budget,
)
from uamcts.engine.registry import get_planner_spec, own_parameters, planner_names
from uamcts.experiments.planner_parameters import PlannerParameters, own_part
from uamcts.experiments.sources import BUILTIN_POURS, DATASET_SIZES, NO_DATA_SIZE, check_sources
from uamcts.models import get_model_spec, model_names
from uamcts.study.migrate import first_form, migrate
from uamcts.study.seeds import episode_planner, planner_seed, trial_plant_seed, trial_x_ref
from uamcts.study.tasks import DEFAULT_TASK, TaskSettings, TaskSpec, get_task, task_names

__all__ = [
    "BUILTIN_POURS",
    "LOCATIONS",
    "MEASURES",
    "NO_DATA_SIZE",
    "PlannerParameters",
    "ReproduceSettings",
    "RunSettings",
    "SettingsMismatchError",
    "episode_planner",
    "planner_seed",
    "trial_plant_seed",
    "trial_x_ref",
]

#: Most trials per planner and data size (a larger number is a typo, not a study).
MAX_TRIALS = 100_000

_PLANNER = PlannerConfig()

#: Fields that say where the data or the model file lies: read by the run, never part
#: of the settings' identity or of ``settings.json`` (the content hashes are).
LOCATIONS = ("data_dir", "model_file")


def _tasks() -> list[TaskSpec]:
    return [get_task(n) for n in task_names()]


def _measures() -> tuple[str, ...]:
    """Every measurement some registered task supports (each task's: ``TaskSpec.measures``)."""
    return tuple(dict.fromkeys(m for t in _tasks() for m in t.measures))


#: Every measurement some built-in task supports.
MEASURES = _measures()


class SettingsMismatchError(ValueError):
    """The output folder holds results made with other settings."""


@dataclass(frozen=True)
class RunSettings:
    """The run's part of a reproduction's settings (``docs/defaults.md``).

    ``trials`` is not part of a run's identity: the same folder can be extended with
    more trials, whose episodes get their own seeds.

    A run on the user's own pours has ``data_sha256``, the digest of the data files
    (:func:`~uamcts.pouring.model_fit.data_digest`), and ``data_dir``, the folder; a run
    with a saved model file has ``model_sha256``, the SHA-256 of the file, and
    ``model_file``, its path; ``model`` is then the registered name of the file's format
    and ``sizes`` the one size it is labelled with. The digests are part of the identity,
    the paths are not (a moved folder resumes, a changed file does not).
    """

    task: str = setting(
        DEFAULT_TASK,
        help=lambda: "the task: " + "; ".join(f"{t.name}: {t.help}" for t in _tasks()),
        choices=task_names,
        always=True,  # the other defaults are the task's: written unless the default task
        omit=lambda s: s.task == DEFAULT_TASK,
    )
    trials: int = setting(
        30, help="trials per planner and model", integer=True, low=1, high=MAX_TRIALS, always=True
    )
    seconds: float | None = setting(
        _PLANNER.seconds,
        help=f"planning time per decision (the paper's {_PLANNER.seconds:g} s unless "
        "--iterations is given alone)",
        low=0.0,
        high=MAX_SECONDS,
        low_open=True,
        cli_default=False,
        always=True,
    )
    iterations: int | None = setting(
        None,
        help="iterations per decision (alone: a machine-independent budget; with --seconds: "
        "whichever ends first)",
        integer=True,
        low=1,
        high=MAX_ITERATIONS,
    )
    seed: int = setting(
        0, help="seed of targets, plant, planners", integer=True, low=0, always=True
    )
    data_seed: int = setting(0, help="seed of the GP data", integer=True, low=0, always=True)
    planners: tuple[str, ...] = setting(
        factory=lambda: planner_names(paper=True),
        help=lambda: f"planners to run: any of {', '.join(planner_names())}",
        nargs="+",
        choices=planner_names,
        metavar="NAME",
        always=True,
    )
    sizes: tuple[int, ...] = setting(
        DATASET_SIZES,
        help=f"training-set sizes: any of 2 to {BUILTIN_POURS} (nested subsets of the built-in "
        f"data's {BUILTIN_POURS} pours; default {' '.join(map(str, DATASET_SIZES))}); with "
        "--data, sizes of the folder's train_<n>.csv (default all); with --model FILE, the "
        "one size its runs are labelled with (default the pours it was fitted on); with a "
        "model that needs no data (oracle), the label of its one run (default 0)",
        kind=int,
        nargs="+",
        metavar="N",
        cli_default=False,
        always=True,
    )
    max_actions: int = setting(
        10,
        help="actions per episode at most; an episode that needs more fails",
        integer=True,
        low=1,
    )
    mde: str = setting(
        None,  # the task's default, set on creation
        help=lambda: (
            "what the MDE reports; default the task's first: "
            + "; ".join(f"{t.name}: {', '.join(t.mde_kinds)}" for t in _tasks())
        ),
        choices=lambda: dict.fromkeys(k for t in _tasks() for k in t.mde_kinds),
    )
    measure: str = setting(
        "direct",
        help="camera: the pouring task's level, the mixing task's concentration from a "
        "simulated camera image (needs OpenCV); direct: a noisy direct reading",
        choices=_measures,
    )
    model: str = setting(
        None,  # the task's default, set on creation
        help=lambda: (
            "the planners' model: a saved model file (as uamcts table1 --out writes "
            "them), or one of the task's; default "
            + ", ".join(f"{t.default_model} ({t.name})" for t in _tasks())
            + ": "
            + "; ".join(
                f"{n}: {get_model_spec(n).help} ({get_model_spec(n).task})"
                for n in model_names(task=None)
            )
        ),
        metavar="NAME|FILE",
        omit=lambda s: s.model_sha256 is not None,  # --model FILE (model_file) names it
    )
    mde_rho: float | None = setting(
        None,
        help="replace the model's MDE by one whose rank correlation with the mean's true "
        "error is RHO in [0, 1] (the MDE-quality knob, docs/model.md)",
        kind=float,
        low=0.0,
        high=1.0,
        metavar="RHO",
    )
    actions: str = setting(
        "grid",
        help="the planners' actions: the paper's grid, or any action of the plant's limits "
        "by progressive widening (docs/planners.md)",
        choices=lambda: dict.fromkeys(k for t in _tasks() for k in t.action_kinds),
    )
    data_sha256: str | None = setting(None, flag=None)  # the digest of --data's files
    model_sha256: str | None = setting(None, flag=None)  # the digest of --model's file
    data_dir: str | None = setting(
        None,
        compare=False,
        flag="--data",
        help="fit the models on your own pours: a folder with train_<n>.csv (n pours each) "
        "and test.csv, the CSV format of uamcts table1 --data; the episodes run on the "
        "simulated plant (--task pouring)",
        metavar="DIR",
        shown=lambda s: s.data_dir or ("DIR" if s.data_sha256 is not None else None),
    )
    model_file: str | None = setting(
        None,
        compare=False,
        flag="--model",
        add=False,  # the option of ``model``
        shown=lambda s: s.model_file or ("FILE" if s.model_sha256 is not None else None),
    )

    def __post_init__(self) -> None:
        task = get_task(self.task, "task")
        if self.model is None:
            object.__setattr__(self, "model", task.default_model)
        if self.mde is None:
            object.__setattr__(self, "mde", task.mde_kinds[0])
        check_budget(self.iterations, self.seconds)
        check_ranges(self)
        if not self.planners:
            raise ValueError(f"planners must name at least one of {', '.join(planner_names())}")
        for p in self.planners:
            get_planner_spec(p, what="planners")
        if len(set(self.planners)) != len(self.planners):
            raise ValueError(f"planners must not repeat a name, got {list(self.planners)}")
        models = model_names(task=self.task)
        spec = get_model_spec(self.model) if self.model in models else None
        check_sources(self, spec)
        if spec is not None and spec.fit is not None and self.model_sha256 is None:
            small = [s for s in self.sizes if s < spec.min_rows]
            if small:
                raise ValueError(
                    f"model {self.model!r} needs at least {spec.min_rows} rows of data; "
                    f"sizes {', '.join(map(str, small))} are too small for it"
                )
        if self.mde_rho is not None:
            if not task.knob:
                raise ValueError(
                    f"mde_rho (the MDE-quality knob) is not defined for task {task.name!r}"
                )
            if spec is None or spec.fit is None:
                raise ValueError(
                    f"mde_rho replaces the MDE of a model fitted from data; "
                    f"model {self.model!r} is not"
                )
        of = f" of task {task.name!r}"
        for name, allowed in (
            ("mde", task.mde_kinds),
            ("model", models),
            ("measure", task.measures),
            ("actions", task.action_kinds),
        ):
            value = getattr(self, name)
            if value not in allowed:
                raise ValueError(f"{name} must be one of {', '.join(allowed)}{of}; got {value!r}")
        if self.actions == "continuous":
            if spec is not None and getattr(spec.make, "grid_only", False):
                raise ValueError(
                    f"model {self.model!r} predicts grid actions only; continuous actions "
                    "need a model fitted from data"
                )
            if self.mde_rho is not None:
                raise ValueError(
                    "mde_rho needs the oracle's true error, which it knows for grid actions "
                    "only; it cannot run with continuous actions"
                )


def _names(cls: type) -> tuple[str, ...]:
    """The fields of a part, by name (of the planners': with their own parameters)."""
    own = tuple(own_parameters()) if cls is PlannerParameters else ()
    return (*(f.name for f in fields(cls)), *own)


def _owner(name: str) -> TaskSpec | None:
    """The first registered task whose settings have the field ``name``."""
    return next((t for t in _tasks() if name in _names(t.settings)), None)


def _split(flat: Mapping[str, Any]) -> tuple[RunSettings, PlannerParameters, TaskSettings]:
    """The three parts of settings given by field name (a field of another task's
    settings at its default there is left out; off it, refused)."""
    task = get_task(flat.get("task", DEFAULT_TASK), "task")
    classes: tuple[type[Any], ...] = (RunSettings, PlannerParameters, task.settings)
    kw: list[dict[str, Any]] = [{} for _ in classes]
    for name, value in flat.items():
        index = next((i for i, c in enumerate(classes) if name in _names(c)), None)
        if index is not None:
            kw[index][name] = value
            continue
        owner = _owner(name)
        if owner is None:
            raise TypeError(f"ReproduceSettings got an unknown field {name!r}")
        if value != next(f.default for f in fields(owner.settings) if f.name == name):
            raise ValueError(
                f"{name} is a setting of the {owner.name} task, not of task {task.name!r}"
            )
    return RunSettings(**kw[0]), PlannerParameters.of(**kw[1]), task.settings(**kw[2])


def _own_part() -> type:
    """The planners' own parameters (``own_part``), each a name no other setting has."""
    part = own_part()
    for f in fields(part):
        if f.name in _names(RunSettings) or _owner(f.name) is not None:
            raise ValueError(
                f"planner parameter {f.name!r} is a reproduction setting already; "
                "a planner's own parameter needs a name of its own"
            )
    return part


class _Parts:
    """``ReproduceSettings.declared_parts``: the classes whose fields the options of
    :mod:`uamcts._params` declare: the run's, the planners' (with their own parameters)
    and on the class every registered task's settings (``uamcts reproduce``'s options),
    on an instance its own task's (its ``command_line``)."""

    def __get__(self, obj: Any, owner: type) -> Any:
        tasks = [t.settings for t in _tasks()] if obj is None else [type(obj.task_settings)]
        return lambda: (RunSettings, PlannerParameters, _own_part(), *tasks)


class _Defaults(type):
    """Read on the class, a field is its default (the default task's for a task field)."""

    def __getattr__(cls, name: str) -> Any:
        for part in (RunSettings, PlannerParameters, get_task(DEFAULT_TASK).settings):
            for f in fields(part):
                if f.name == name and not name.startswith("_"):
                    return f.default
        raise AttributeError(f"type object {cls.__name__!r} has no attribute {name!r}")


@dataclass(frozen=True, init=False)
class ReproduceSettings(metaclass=_Defaults):
    """Everything that determines the results of a reproduction (``docs/defaults.md``):
    ``run``, ``planner`` and ``task_settings``, the settings of the run's task (its
    ``TaskSpec.settings``). Each field is declared with its help, ``uamcts reproduce``
    flag and range (:func:`~uamcts._params.setting`): the command's options, the
    range checks and the report's ``command_line`` are made from them.

    Made from the three parts, or from fields by name (``ReproduceSettings(task="mixing",
    trials=4)``: the others those of the parts given, else their defaults; so
    :func:`dataclasses.replace` changes fields by name), and read by field name as well
    (``settings.tolerance``). A field of another task's settings is refused unless it
    holds its default there.
    """

    run: RunSettings
    planner: PlannerParameters
    task_settings: TaskSettings

    declared_parts = _Parts()

    def __init__(
        self,
        run: RunSettings | None = None,
        planner: PlannerParameters | None = None,
        task_settings: TaskSettings | None = None,
        **flat: Any,
    ) -> None:
        if run is None or planner is None or task_settings is None or flat:
            given = [p for p in (run, planner, task_settings) if p is not None]
            base = {f.name: getattr(p, f.name) for p in given for f in fields(p)}
            run, planner, task_settings = _split({**base, **flat})
        if type(task_settings) is not get_task(run.task).settings:
            raise TypeError(
                f"task_settings must be the settings of task {run.task!r}, "
                f"got {type(task_settings).__name__}"
            )
        object.__setattr__(self, "run", run)
        object.__setattr__(self, "planner", planner)
        object.__setattr__(self, "task_settings", task_settings)
        task_settings.check(run)

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__") or name in ("run", "planner", "task_settings"):
            raise AttributeError(name)
        for part in (self.run, self.planner, self.task_settings):
            if name in _names(type(part)):
                return getattr(part, name)
        raise AttributeError(f"{type(self).__name__!r} has no field {name!r}")

    def replace(self, **changes: Any) -> ReproduceSettings:
        """A copy with the fields ``changes`` (by name) changed, checked again."""
        return ReproduceSettings(self.run, self.planner, self.task_settings, **changes)

    def parts(self) -> Iterator[Any]:
        """The three parts, in order."""
        yield from (self.run, self.planner, self.task_settings)

    @property
    def fitted_model(self) -> str:
        """The model fitted on each data set (or read from the model file): ``model``,
        or the task's default model for a model that needs no data."""
        if self.model_sha256 is not None or get_model_spec(self.model).fit is not None:
            return str(self.model)
        return get_task(self.task).default_model

    @property
    def needs_data(self) -> bool:
        """Whether the run has models of data (fitted, or read from a file) and so a
        Table I; the oracle, which needs no data, has neither."""
        spec = get_model_spec(self.model)
        return self.model_sha256 is not None or spec.make is None or spec.fit is not None

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> ReproduceSettings:
        """The settings of a ``settings.json`` document of any version
        (:func:`~uamcts.study.migrate.migrate`) or of :meth:`to_dict`; an unknown field,
        or another task's field off its default, raises :class:`SettingsMismatchError`."""
        kw = migrate(d, "reproduce")
        task = get_task(kw.get("task", DEFAULT_TASK), "task")
        own = {*_names(RunSettings), *_names(PlannerParameters), *_names(task.settings)}
        implied = migrate({}, "reproduce")  # what a document of any task may hold
        for name in set(kw) - own:
            if name in implied and kw[name] == implied[name]:
                del kw[name]
        unknown = {n for n in kw if n not in own and _owner(n) is None}
        if unknown:
            raise SettingsMismatchError(f"unknown settings {sorted(unknown)}")
        for name in ("planners", "sizes"):
            if name in kw:
                kw[name] = tuple(kw[name])
        return cls(**kw)

    @classmethod
    def from_args(cls, args: argparse.Namespace, **overrides: Any) -> ReproduceSettings:
        """The settings named by a command line: every field of the options that ``args``
        has (lists become tuples; ``None``, an option not given, keeps a default that is
        not ``None``), then ``overrides``; the others keep their defaults. An option set
        off its default where its field does not apply is refused
        (:func:`~uamcts._params.check_applies`)."""
        kw = {
            f.name: getattr(args, f.name)
            for part in cls.declared_parts()
            for f in fields(part)
            if hasattr(args, f.name) and (getattr(args, f.name) is not None or f.default is None)
        }
        kw.update(overrides)
        settings = cls.from_dict(kw)
        check_applies(settings, args)
        return settings

    def identity(self) -> dict[str, Any]:
        """The settings that must match for results to be combined (all but ``trials``),
        one flat dict of the three parts' fields; of the planners' own parameters, those
        of the planners that run (at their values, set or default)."""
        d: dict[str, Any] = {}
        for part in self.parts():
            d.update(asdict(part))
        del d["own"]
        own = declarations(own_part())
        d.update((f.name, getattr(self, f.name)) for f, o in own if applies(o, self))
        d.pop("trials")
        for name in LOCATIONS:
            d.pop(name)
        for name, value in d.items():
            if isinstance(value, tuple):
                d[name] = list(value)
        return d

    def identity_hash(self) -> str:
        """The ``settings_id`` of the records: a hash of :meth:`identity` in the first
        result folders' shape (:func:`~uamcts.study.migrate.first_form`: a field added
        since left out at the value older folders had, ``tolerance`` under its old name
        ``c``), so that older folders resume."""
        blob = json.dumps(first_form(self.identity(), "reproduce"), sort_keys=True).encode()
        return hashlib.sha256(blob).hexdigest()[:16]

    def to_dict(self) -> dict[str, Any]:
        """The ``settings.json`` document: :meth:`identity`, the fields the task's
        documents carry (``TaskSettings.carried``) and ``trials``."""
        d = {**type(self.task_settings).carried, **self.identity()}
        d["trials"] = self.trials
        return d


def check_sizes(sizes: Sequence[int]) -> None:
    """Refuse a data-set size the paper's data sets do not have (the studies that run
    the paper's sizes only: bench, tune, knob)."""
    for s in sizes:
        check_int("sizes", s, low=1)
        if s not in DATASET_SIZES:
            raise ValueError(
                f"sizes must be among the paper's data sets, "
                f"{', '.join(str(n) for n in DATASET_SIZES)}; got {s}"
            )
