"""The settings of a reproduction and the seeds of its episodes.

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
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np

from uamcts._validation import check_int, check_real
from uamcts.engine.config import MAX_K_ACTION, PlannerConfig, check_budget
from uamcts.engine.planner import Planner, make_planner
from uamcts.engine.registry import get_planner_spec, planner_names, planner_seed_key
from uamcts.experiments.paper import DATASET_SIZES
from uamcts.experiments.tasks import DEFAULT_TASK, get_task, task_names
from uamcts.mixing.plant import MixingPlantConfig
from uamcts.mixing.task import MixingTaskConfig, check_inflation_signs
from uamcts.models import get_model_spec, model_names
from uamcts.pouring.plants import DEFAULT_PLANT, get_plant
from uamcts.pouring.task import REWARDS, X_REF_RANGE, PouringTaskConfig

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
}

#: Fields that say where the data or the model file lies: read by the run, never part
#: of the settings' identity or of ``settings.json`` (the content hashes are).
LOCATIONS = ("data_dir", "model_file")

#: The pours of the built-in data's largest training set: every size from 2 up to it is
#: a nested random subset of it (:func:`~uamcts.pouring.data.make_paper_datasets`).
BUILTIN_POURS = max(DATASET_SIZES)

#: The ``dataset_size`` of the one run of a model that needs no data (the oracle) unless
#: the run names another.
NO_DATA_SIZE = 0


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
    """

    trials: int = 30
    seconds: float | None = _PLANNER.seconds
    iterations: int | None = None
    seed: int = 0
    data_seed: int = 0
    planners: tuple[str, ...] = field(default_factory=lambda: planner_names(paper=True))
    sizes: tuple[int, ...] = DATASET_SIZES
    h: float = _PLANNER.h
    tau: float = _PLANNER.tau
    w: float = _PLANNER.w
    c_uct: float = _PLANNER.c_uct
    tolerance: float = PouringTaskConfig.tolerance
    n_max: int = PouringTaskConfig.n_max
    x_ref_low: float = X_REF_RANGE[0]
    x_ref_high: float = X_REF_RANGE[1]
    max_actions: int = 10
    mde: str = None  # type: ignore[assignment]  # the task's default, set on creation
    reward: str = PouringTaskConfig.reward
    measure: str = "direct"
    model: str = None  # type: ignore[assignment]  # the task's default, set on creation
    plant: str = DEFAULT_PLANT
    mde_rho: float | None = None
    actions: str = PouringTaskConfig.actions
    k_action: float = _PLANNER.k_action
    alpha_action: float = _PLANNER.alpha_action
    task: str = DEFAULT_TASK
    tolerance_y: float = MixingTaskConfig.tolerance_y
    inflation_signs: tuple[int, int] | None = None
    data_sha256: str | None = None
    model_sha256: str | None = None
    data_dir: str | None = field(default=None, compare=False)
    model_file: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        task = get_task(self.task, "task")
        if self.model is None:
            object.__setattr__(self, "model", task.default_model)
        if self.mde is None:
            object.__setattr__(self, "mde", task.mde_kinds[0])
        check_int("trials", self.trials, low=1, high=MAX_TRIALS)
        check_budget(self.iterations, self.seconds)
        check_int("seed", self.seed, low=0)
        check_int("data_seed", self.data_seed, low=0)
        if not self.planners:
            raise ValueError(f"planners must name at least one of {', '.join(planner_names())}")
        for p in self.planners:
            get_planner_spec(p, what="planners")
        if len(set(self.planners)) != len(self.planners):
            raise ValueError(f"planners must not repeat a name, got {list(self.planners)}")
        models = model_names(task=self.task)
        spec = get_model_spec(self.model) if self.model in models else None
        self._check_sources(spec)
        if spec is not None and spec.fit is not None and self.model_sha256 is None:
            small = [s for s in self.sizes if s < spec.min_rows]
            if small:
                raise ValueError(
                    f"model {self.model!r} needs at least {spec.min_rows} rows of data; "
                    f"sizes {', '.join(map(str, small))} are too small for it"
                )
        check_real("h", self.h, low=0.0)
        check_real("tau", self.tau, low=0.0, low_open=True)
        check_real("w", self.w, low=0.0)
        check_real("c_uct", self.c_uct, low=0.0, low_open=True)
        check_real("tolerance", self.tolerance, low=0.0, high=50.0, low_open=True)
        check_int("n_max", self.n_max, low=0)
        check_real("x_ref_low", self.x_ref_low, low=0.0, high=100.0, low_open=True)
        check_real("x_ref_high", self.x_ref_high, low=self.x_ref_low, high=100.0, high_open=True)
        check_int("max_actions", self.max_actions, low=1)
        get_plant(self.plant, "plant")
        if self.mde_rho is not None:
            check_real("mde_rho", self.mde_rho, low=0.0, high=1.0)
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
        check_real("k_action", self.k_action, low=0.0, high=MAX_K_ACTION, low_open=True)
        check_real(
            "alpha_action", self.alpha_action, low=0.0, high=1.0, low_open=True, high_open=True
        )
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

    def _check_sources(self, spec: Any) -> None:
        """Check ``sizes`` against where the models come from: the built-in data (any
        size from 2 to :data:`BUILTIN_POURS`), the user's data (``data_sha256``), a
        model file (``model_sha256``, one size) or no data at all (the oracle: one size,
        by default :data:`NO_DATA_SIZE`, or the paper's sizes of a folder from before)."""
        for name in ("data_sha256", "model_sha256"):
            value = getattr(self, name)
            if value is not None and not _is_sha256(value):
                raise ValueError(f"{name} must be 64 lowercase hex digits, got {value!r}")
        for where, digest in (("data_dir", "data_sha256"), ("model_file", "model_sha256")):
            if getattr(self, where) is not None and getattr(self, digest) is None:
                raise ValueError(f"{where} needs {digest}, the digest of its content")
        if self.data_sha256 is not None and self.model_sha256 is not None:
            raise ValueError(
                "data_sha256 and model_sha256 exclude each other: a model file is fitted "
                "already, on its own data"
            )
        if not self.sizes:
            raise ValueError("sizes must name at least one data-set size")
        for s in self.sizes:
            check_int("sizes", s, low=0)
        if len(set(self.sizes)) != len(self.sizes):
            raise ValueError(f"sizes must not repeat a size, got {list(self.sizes)}")
        if self.model_sha256 is not None:
            if spec is not None and spec.from_dict is None:
                raise ValueError(f"model {self.model!r} has no file format to read")
            if len(self.sizes) != 1:
                raise ValueError(
                    f"sizes must be one size with a model file (its label), got {list(self.sizes)}"
                )
            return
        if spec is not None and spec.make is not None and spec.fit is None:
            if self.data_sha256 is not None:
                raise ValueError(f"data_sha256: model {self.model!r} needs no data")
            # one size, the label of its one run; or the paper's sizes, one run each, of
            # a folder written before
            if len(self.sizes) > 1 and not set(self.sizes) <= set(DATASET_SIZES):
                raise ValueError(
                    f"sizes must be one size with model {self.model!r} (it needs no data and "
                    f"runs once, labelled with it; {NO_DATA_SIZE} by default); "
                    f"got {list(self.sizes)}"
                )
            return
        if self.data_sha256 is not None:
            for s in self.sizes:
                check_int("sizes", s, low=1)
            return
        for s in self.sizes:
            if not 2 <= s <= BUILTIN_POURS:
                raise ValueError(
                    f"sizes must be in [2, {BUILTIN_POURS}] (nested subsets of the built-in "
                    f"data's {BUILTIN_POURS} training pours), got {s}"
                )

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


def _is_sha256(value: Any) -> bool:
    return (
        isinstance(value, str) and len(value) == 64 and all(c in "0123456789abcdef" for c in value)
    )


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


# ------------------------------------------------------------------ seeds
def trial_x_ref(settings: ReproduceSettings, trial: int) -> float:
    """The target of a trial, the same for every planner and model."""
    rng = np.random.default_rng(np.random.SeedSequence([settings.seed, trial, 1]))
    return float(rng.uniform(settings.x_ref_low, settings.x_ref_high))


def trial_plant_seed(settings: ReproduceSettings, trial: int) -> np.random.SeedSequence:
    """The plant's noise stream of a trial, the same for every planner and model."""
    return np.random.SeedSequence([settings.seed, trial, 2])


def planner_seed(
    settings: ReproduceSettings, trial: int, size: int, planner: str
) -> np.random.SeedSequence:
    """The planner's generator of one episode."""
    return np.random.SeedSequence([settings.seed, trial, 3, size, planner_seed_key(planner)])


def episode_planner(
    settings: ReproduceSettings, problem: Any, planner: str, trial: int, size: int
) -> Planner:
    """The planner ``planner`` of one episode on ``problem``: the settings' planner
    parameters, its generator seeded by :func:`planner_seed`."""
    rng = np.random.default_rng(planner_seed(settings, trial, size, planner))
    return make_planner(planner, problem, rng=rng, **PlannerConfig.params_of(settings))
