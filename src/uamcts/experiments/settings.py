"""The settings of a reproduction (the seeds of its episodes: :mod:`.seeds`).

:class:`ReproduceSettings` holds everything that determines a reproduction's results;
its :meth:`~ReproduceSettings.identity_hash` is the ``settings_id`` of every episode
record. Field names renamed since result folders were first written are read under
their old names too (:data:`RENAMED`). The defaults and the seeding scheme are listed in
``docs/defaults.md`` (section "Experiment").
"""

from __future__ import annotations

import argparse
import hashlib
import json
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from typing import Any

from uamcts._validation import check_int, check_real
from uamcts.engine.config import (
    MAX_ITERATIONS,
    MAX_K_ACTION,
    MAX_SECONDS,
    PlannerConfig,
    check_budget,
)
from uamcts.engine.registry import get_planner_spec, planner_names
from uamcts.experiments.options import check_ranges, setting
from uamcts.experiments.paper import DATASET_SIZES
from uamcts.experiments.seeds import episode_planner, planner_seed, trial_plant_seed, trial_x_ref
from uamcts.experiments.sources import BUILTIN_POURS, NO_DATA_SIZE, check_sources
from uamcts.experiments.tasks import DEFAULT_TASK, TaskSpec, get_task, task_names
from uamcts.mixing.plant import MixingPlantConfig
from uamcts.mixing.task import MixingTaskConfig, check_inflation_signs
from uamcts.models import get_model_spec, model_names
from uamcts.pouring.plants import DEFAULT_PLANT, get_plant, plant_names
from uamcts.pouring.task import ACTION_KINDS, REWARDS, X_REF_RANGE, PouringTaskConfig

__all__ = [
    "ADDED",
    "BUILTIN_POURS",
    "LOCATIONS",
    "MEASURES",
    "NO_DATA_SIZE",
    "RENAMED",
    "ReproduceSettings",
    "SettingsMismatchError",
    "episode_planner",
    "planner_seed",
    "trial_plant_seed",
    "trial_x_ref",
    "upgrade_record",
]

#: Every measurement some built-in task supports (each task's own: ``TaskSpec.measures``).
MEASURES = tuple(dict.fromkeys(m for name in task_names() for m in get_task(name).measures))
#: Most trials per planner and data size (a larger number is a typo, not a study).
MAX_TRIALS = 100_000

#: Fields renamed since result folders were first written: old name -> new name.
RENAMED = {"c": "tolerance"}

_PLANNER = PlannerConfig()

#: Fields added since result folders were first written, with the value every older
#: folder had: a field at that value is left out of the settings id, so they resume.
ADDED: dict[str, Any] = {
    "plant": DEFAULT_PLANT,
    "mde_rho": None,
    "actions": "grid",
    "k_action": _PLANNER.k_action,
    "alpha_action": _PLANNER.alpha_action,
    "task": DEFAULT_TASK,
    "tolerance_y": MixingTaskConfig.tolerance_y,
    "inflation_signs": None,
    "data_sha256": None,
    "model_sha256": None,
    "max_depth": _PLANNER.max_depth,
    "n_rollouts": _PLANNER.n_rollouts,
    "gamma": _PLANNER.gamma,
}

#: Fields that say where the data or the model file lies: read by the run, never part
#: of the settings' identity or of ``settings.json`` (the content hashes are).
LOCATIONS = ("data_dir", "model_file")


def _tasks() -> list[TaskSpec]:
    return [get_task(n) for n in task_names()]


class SettingsMismatchError(ValueError):
    """The output folder holds results made with other settings."""


def upgrade_record(d: Mapping[str, Any]) -> dict[str, Any]:
    """A copy of a settings dict or an episode record with renamed fields under their
    current names (:data:`RENAMED`)."""
    out = dict(d)
    for old, new in RENAMED.items():
        if old in out and new not in out:
            out[new] = out.pop(old)
    return out


@dataclass(frozen=True)
class ReproduceSettings:
    """Everything that determines the results of a reproduction (``docs/defaults.md``).

    ``trials`` is not part of a run's identity: the same folder can be extended with
    more trials, whose episodes get their own seeds. The planner and task parameters
    default to :class:`~uamcts.engine.config.PlannerConfig`'s and
    :class:`~uamcts.pouring.task.PouringTaskConfig`'s.

    A run on the user's own pours has ``data_sha256``, the digest of the data files
    (:func:`~uamcts.experiments.table1.data_digest`), and ``data_dir``, the folder; a run
    with a saved model file has ``model_sha256``, the SHA-256 of the file, and
    ``model_file``, its path; ``model`` is then the registered name of the file's format
    and ``sizes`` the one size it is labelled with. The digests are part of the identity,
    the paths are not (a moved folder resumes, a changed file does not).

    Each field is declared with its help, ``uamcts reproduce`` flag and range
    (:func:`~uamcts.experiments.options.setting`): the command's options, the range
    checks and the report's ``command_line`` are made from them.
    """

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
    h: float = setting(_PLANNER.h, help="sigmoid steepness of Alg. 3", low=0.0)
    tau: float = setting(_PLANNER.tau, help="softmax temperature (eq. 4)", low=0.0, low_open=True)
    w: float = setting(_PLANNER.w, help="MCTS-inflated's inflation factor", low=0.0)
    c_uct: float = setting(
        _PLANNER.c_uct, help="UCT exploration constant c of eq. 3, > 0", low=0.0, low_open=True
    )
    tolerance: float = setting(
        PouringTaskConfig.tolerance,
        help="the goal tolerance c of eq. 8-9: half width of the level's goal, %% level",
        low=0.0,
        high=50.0,
        low_open=True,
    )
    n_max: int = setting(
        PouringTaskConfig.n_max,
        help="N_max of eq. 9: the depth after which every transition is terminal",
        integer=True,
        low=0,
    )
    x_ref_low: float = setting(
        X_REF_RANGE[0],
        help="the lowest target level, %% (targets are uniform in [low, high))",
        low=0.0,
        high=100.0,
        low_open=True,
    )
    x_ref_high: float = setting(
        X_REF_RANGE[1], help="the highest target level, %% (above --x-ref-low, below 100)"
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
    reward: str = setting(PouringTaskConfig.reward, help="reward of eq. 8", choices=lambda: REWARDS)
    measure: str = setting(
        "direct",
        help="camera: the pouring task's level, the mixing task's concentration from a "
        "simulated camera image (needs OpenCV); direct: a noisy direct reading",
        choices=lambda: MEASURES,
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
    plant: str = setting(
        DEFAULT_PLANT,
        help=lambda: (
            "the simulated plant: "
            + "; ".join(f"{n}: {get_plant(n).help}" for n in plant_names()).replace("%", "%%")
        ),
        choices=plant_names,
        metavar="NAME",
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
        PouringTaskConfig.actions,
        help="the planners' actions: the paper's grid, or any action of the plant's limits "
        "by progressive widening (docs/planners.md)",
        choices=lambda: ACTION_KINDS,
    )
    k_action: float = setting(
        _PLANNER.k_action,
        help="with --actions continuous: a node visited N times has at most "
        f"ceil(k N^alpha) actions; k > 0 (default {_PLANNER.k_action:g})",
        low=0.0,
        high=MAX_K_ACTION,
        low_open=True,
        cli_default=False,
        omit=lambda s: s.actions != "continuous",  # the grid's actions are fixed
    )
    alpha_action: float = setting(
        _PLANNER.alpha_action,
        help="with --actions continuous: the widening exponent alpha, in (0, 1) (default "
        f"{_PLANNER.alpha_action:g})",
        low=0.0,
        high=1.0,
        low_open=True,
        high_open=True,
        cli_default=False,
        omit=lambda s: s.actions != "continuous",
    )
    task: str = setting(
        DEFAULT_TASK,
        help=lambda: "the task: " + "; ".join(f"{t.name}: {t.help}" for t in _tasks()),
        choices=task_names,
        always=True,  # the other defaults are the task's: written unless the default task
        omit=lambda s: s.task == DEFAULT_TASK,
    )
    tolerance_y: float = setting(
        MixingTaskConfig.tolerance_y,
        help="--task mixing: half width of the concentration's goal, g/l",
    )
    inflation_signs: tuple[int, int] | None = setting(
        None,
        help="--task mixing: the direction MCTS-inflated pushes the level and the "
        "concentration, each -1, 0 or 1 (docs/mixing.md); required with mcts-inflated",
        kind=int,
        nargs=2,
        metavar=("S_LEVEL", "S_CONC"),
    )
    max_depth: int = setting(
        _PLANNER.max_depth,
        help="depth limit of the tree and the rollouts, >= 1",
        integer=True,
        low=1,
    )
    n_rollouts: int = setting(
        _PLANNER.n_rollouts, help="UA-MCTS-0's rollouts per simulation, >= 1", integer=True, low=1
    )
    gamma: float = setting(
        _PLANNER.gamma,
        help="UA-MCTS-0's discount of the rollout uncertainty and of the backup, in (0, 1]",
        low=0.0,
        high=1.0,
        low_open=True,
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
        check_real("x_ref_high", self.x_ref_high, low=self.x_ref_low, high=100.0, high_open=True)
        get_plant(self.plant, "plant")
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
            ("reward", REWARDS),
            ("model", models),
            ("measure", task.measures),
            ("actions", task.action_kinds),
        ):
            value = getattr(self, name)
            if value not in allowed:
                raise ValueError(f"{name} must be one of {', '.join(allowed)}{of}; got {value!r}")
        self._check_task_fields(task.name, task.settings)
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

    @property
    def fitted_model(self) -> str:
        """The model fitted on each data set (or read from the model file): ``model``,
        or the task's default model for a model that needs no data."""
        if self.model_sha256 is not None or get_model_spec(self.model).fit is not None:
            return self.model
        return get_task(self.task).default_model

    @property
    def needs_data(self) -> bool:
        """Whether the run has models of data (fitted, or read from a file) and so a
        Table I; the oracle, which needs no data, has neither."""
        spec = get_model_spec(self.model)
        return self.model_sha256 is not None or spec.make is None or spec.fit is not None

    def _check_task_fields(self, task: str, own: Sequence[str]) -> None:
        """Refuse a setting of another task away from its default; check the task's own."""
        for name in ("tolerance_y", "inflation_signs"):
            if name not in own and getattr(self, name) != ADDED[name]:
                raise ValueError(f"{name} is a setting of the mixing task, not of task {task!r}")
        if "tolerance_y" in own:
            top = MixingPlantConfig.concentrate  # the concentrate of the study's plant
            check_real("tolerance_y", self.tolerance_y, low=0.0, high=top, low_open=True)
        object.__setattr__(self, "inflation_signs", check_inflation_signs(self.inflation_signs))
        inflated = [p for p in self.planners if "w" in get_planner_spec(p).reads]
        if "inflation_signs" in own and inflated and self.inflation_signs is None:
            raise ValueError(
                f"inflation_signs must be given for planner {inflated[0]} on task {task!r}: "
                "(s_level, s_concentration), each -1, 0 or 1, the direction it inflates each "
                f"component (docs/mixing.md); or leave {inflated[0]} out of planners"
            )

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> ReproduceSettings:
        """The settings of a ``settings.json`` document or of :meth:`to_dict` (old field
        names accepted); an unknown field raises :class:`SettingsMismatchError`."""
        kw = upgrade_record(d)
        unknown = set(kw) - {f.name for f in fields(cls)}
        if unknown:
            raise SettingsMismatchError(f"unknown settings {sorted(unknown)}")
        for name in ("planners", "sizes"):
            if name in kw:
                kw[name] = tuple(kw[name])
        return cls(**kw)

    @classmethod
    def from_args(cls, args: argparse.Namespace, **overrides: Any) -> ReproduceSettings:
        """The settings named by a command line: every field that ``args`` has (lists
        become tuples; ``None``, an option not given, keeps a default that is not
        ``None``), then ``overrides``; the others keep their defaults."""
        kw = {
            f.name: getattr(args, f.name)
            for f in fields(cls)
            if hasattr(args, f.name) and (getattr(args, f.name) is not None or f.default is None)
        }
        kw.update(overrides)
        return cls.from_dict(kw)

    def identity(self) -> dict[str, Any]:
        """The settings that must match for results to be combined (all but ``trials``)."""
        d = asdict(self)
        d.pop("trials")
        for name in LOCATIONS:
            d.pop(name)
        d["planners"] = list(self.planners)
        d["sizes"] = list(self.sizes)
        if self.inflation_signs is not None:
            d["inflation_signs"] = list(self.inflation_signs)
        return d

    def identity_hash(self) -> str:
        """The ``settings_id`` of the records: a hash of :meth:`identity` with every field
        under the name it had when result folders were first written (``tolerance`` was
        ``c``), so that older folders resume."""
        ident = self.identity()
        for name, legacy in ADDED.items():
            if ident[name] == legacy:
                del ident[name]
        for old, new in RENAMED.items():
            ident[old] = ident.pop(new)
        blob = json.dumps(ident, sort_keys=True).encode()
        return hashlib.sha256(blob).hexdigest()[:16]

    def to_dict(self) -> dict[str, Any]:
        """The ``settings.json`` document: :meth:`identity` and ``trials``."""
        d = self.identity()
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
