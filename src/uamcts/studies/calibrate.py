"""``uamcts calibrate``: how well each model's MDE tracks its error on held-out pours.

Every model that can be fitted is fitted on the paper's training sets and scored on
pours it has not seen: the test MSE, the Spearman correlation and the AUROC of its MDE
against the absolute error, and a Gaussian negative log likelihood where the model is
probabilistic. The metrics, the held-out pours and the measured table:
``docs/model.md``, "How well each MDE tracks the error".
"""

from __future__ import annotations

import argparse
import math
import textwrap
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, fields
from functools import partial
from typing import Any, cast

import numpy as np

from uamcts._params import check_fields, setting
from uamcts._validation import check_int
from uamcts.experiments.settings import ReproduceSettings
from uamcts.models import fit_model, get_model_spec, model_names
from uamcts.models.calibrated import (
    CalibratedModel,
    loo_residuals,
    observation_variance,
    predictive_variance,
)
from uamcts.pouring.data import PourDataset, collect_pours, make_paper_datasets
from uamcts.pouring.model_fit import load_datasets
from uamcts.pouring.oracle import NominalPlantModel
from uamcts.pouring.paper import DATASET_SIZES
from uamcts.pouring.plant import PlantConfig, PlantState, PouringPlant
from uamcts.pouring.plants import DEFAULT_PLANT, get_plant, plant_config
from uamcts.pouring.problem import TOLERANCE

__all__ = [
    "EVAL_SPAWN_KEY",
    "INTERVAL_LEVELS",
    "CalibrateSettings",
    "Calibration",
    "CalibrationRow",
    "RepeatedPours",
    "auroc",
    "calibrate",
    "evaluation_pours",
    "fittable_models",
    "format_calibration",
    "gaussian_nll",
    "interval_scores",
    "observation_variance",
    "repeated_pours",
    "score",
    "spearman",
]

EVAL_SPAWN_KEY = 101
"""Spawn key of the held-out pours' seed, ``SeedSequence(data_seed, spawn_key=(101,))``:
:func:`~uamcts.pouring.data.make_paper_datasets` draws the training and test pours of a
data seed from its spawn keys 0-4, so the held-out pours share no stream with them."""

EVAL_LEVEL_PCT = ReproduceSettings.x_ref_high
"""A held-out sequence of pours ends once the level passes this (the reproduction's
highest target, 80 %)."""

VAR_FLOOR = 1e-12
"""Smallest variance the negative log likelihood uses (a variance of 0 would make it
infinite)."""

NOISE_REPEATS = 20
"""Repeats of each held-out pour from its hidden state (:func:`repeated_pours`)."""

INTERVAL_LEVELS = (80, 90, 95)
"""The central intervals scored, in % (the keys ``coverage90``, ``width90``, ...)."""


def fittable_models() -> tuple[str, ...]:
    """The registered models that can be fitted from data, in registration order."""
    return tuple(n for n in model_names() if get_model_spec(n).fit is not None)


@dataclass(frozen=True)
class CalibrateSettings:
    """What ``uamcts calibrate`` fits and where it scores (``docs/model.md``)."""

    models: tuple[str, ...] = field(default_factory=fittable_models)
    sizes: tuple[int, ...] = DATASET_SIZES
    data_seed: int = setting(0, integer=True, low=0)
    n_eval: int = setting(500, integer=True, low=20, high=100_000)
    tolerance: float = setting(TOLERANCE, low=0.0, high=50.0, low_open=True)
    seed: int = setting(0, integer=True, low=0, high=2**32 - 1)
    data: str | None = None
    plant: str = DEFAULT_PLANT

    def __post_init__(self) -> None:
        get_plant(self.plant, "plant")
        for name, allowed in (("models", fittable_models()), ("sizes", DATASET_SIZES)):
            values = getattr(self, name)
            among = ", ".join(str(a) for a in allowed)
            if not values:
                raise ValueError(f"{name} must name at least one of {among}")
            for v in values:
                if v not in allowed:
                    raise ValueError(f"{name} must be among {among}; got {v!r}")
            if len(set(values)) != len(values):
                raise ValueError(f"{name} must not repeat a value, got {list(values)}")
        check_fields(self)

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> CalibrateSettings:
        """The settings of a command line: every field that ``args`` has and is not
        ``None`` (lists become tuples); the others keep their defaults."""
        kw: dict[str, Any] = {}
        for f in fields(cls):
            v = getattr(args, f.name, None)
            if v is not None:
                kw[f.name] = tuple(v) if isinstance(v, list) else v
        return cls(**kw)


# ----------------------------------------------------------------- data


class _StateRecorder:
    """A plant that records its hidden state before each pour (for :func:`repeated_pours`)."""

    def __init__(self, plant: PouringPlant) -> None:
        self.plant = plant
        self.states: list[PlantState] = []

    def __getattr__(self, name: str) -> Any:
        return getattr(self.plant, name)

    def pour(self, alpha: float, d: float) -> Any:
        self.states.append(self.plant.state)
        return self.plant.pour(alpha, d)


def _evaluation_run(
    data_seed: int, n: int, plant_config: PlantConfig | None
) -> tuple[PourDataset, list[PlantState], np.random.SeedSequence]:
    plant_seed, action_seed, repeat_seed = np.random.SeedSequence(
        check_int("data_seed", data_seed, low=0), spawn_key=(EVAL_SPAWN_KEY,)
    ).spawn(3)
    plant = _StateRecorder(PouringPlant(plant_config or PlantConfig(), seed=plant_seed))
    pours = collect_pours(cast(PouringPlant, plant), n, action_seed, nearly_full_pct=EVAL_LEVEL_PCT)
    return pours, plant.states, repeat_seed


def evaluation_pours(
    data_seed: int, n: int = 500, plant_config: PlantConfig | None = None
) -> PourDataset:
    """``n`` held-out pours from the states the planners visit: sequences of random grid
    pours from a full bottle until the measured level passes :data:`EVAL_LEVEL_PCT`,
    recorded as ``(level before, alpha, d) -> level after`` (measured levels, as in
    the training data), from a seed the training data of ``data_seed`` never use
    (:data:`EVAL_SPAWN_KEY`)."""
    return _evaluation_run(data_seed, n, plant_config)[0]


@dataclass(frozen=True)
class RepeatedPours:
    """The pours of :func:`evaluation_pours` and, for each, ``after[i]``: the measured
    level after the same pour repeated from the same hidden state (a twin plant with
    its own seed), which shows what the plant's noise alone allows."""

    pours: PourDataset
    after: np.ndarray

    def floor(self) -> dict[str, float | None]:
        """``"mse"``: the MSE of a model that knew the plant's mean ``mu`` of each pour;
        ``"spearman"``: that of an MDE that knew each pour's noise std with ``|y - mu|``."""
        mu = self.after.mean(axis=1)
        deviation = np.abs(self.pours.x_next - mu)
        sigma = self.after.std(axis=1, ddof=1)
        return {"mse": float(np.mean(deviation**2)), "spearman": spearman(sigma, deviation)}

    def oracle_spearman(self, mean: np.ndarray) -> float | None:
        """The Spearman correlation with a model's absolute errors ``|y - mean|`` of an
        oracle MDE of that model: its expected absolute error on each pour, ``mean_k
        |after[i, k] - mean[i]|``."""
        expected = np.abs(self.after - mean[:, None]).mean(axis=1)
        return spearman(expected, np.abs(self.pours.x_next - mean))


def repeated_pours(
    data_seed: int, n: int = 500, repeats: int = 20, plant_config: PlantConfig | None = None
) -> RepeatedPours:
    """The pours of :func:`evaluation_pours`, each repeated ``repeats`` times."""
    pours, states, repeat_seed = _evaluation_run(data_seed, n, plant_config)
    check_int("repeats", repeats, low=2)
    twin = PouringPlant(plant_config or PlantConfig(), seed=repeat_seed)
    after = np.empty((len(pours), repeats))
    for i, st in enumerate(states):
        for k in range(repeats):
            twin.restore(st.bottle_ml, st.received_ml, st.spilled_ml)
            after[i, k] = twin.pour(float(pours.alpha[i]), float(pours.d[i])).measured_level_pct
    return RepeatedPours(pours, after)


# -------------------------------------------------------------- metrics


def spearman(mde: Any, abs_error: Any) -> float | None:
    """Spearman's rank correlation of an MDE with the absolute error: the Pearson
    correlation of their ranks (:func:`scipy.stats.rankdata`, ties sharing their mean
    rank); ``None`` if either is constant (the correlation is undefined)."""
    from scipy.stats import rankdata

    a, b = np.asarray(mde, dtype=float).ravel(), np.asarray(abs_error, dtype=float).ravel()
    if a.size < 2 or np.ptp(a) == 0.0 or np.ptp(b) == 0.0:
        return None
    ra, rb = rankdata(a) - (a.size + 1) / 2.0, rankdata(b) - (b.size + 1) / 2.0
    return float(ra @ rb / math.sqrt(float(ra @ ra) * float(rb @ rb)))


def auroc(mde: Any, is_large: Any) -> float | None:
    """Area under the ROC curve of the MDE as a score for ``is_large`` (an error above the
    tolerance): the chance that a large-error row has the larger MDE, ties counting one
    half (a constant MDE gives 0.5), i.e. the Mann-Whitney statistic
    (:func:`scipy.stats.mannwhitneyu`) over both counts; ``None`` if all rows are of one
    class."""
    from scipy.stats import mannwhitneyu

    labels = np.asarray(is_large, dtype=bool).ravel()
    if labels.all() or not labels.any():
        return None
    x = np.asarray(mde, dtype=float).ravel()
    u = mannwhitneyu(x[labels], x[~labels]).statistic
    return float(u / (labels.sum() * (~labels).sum()))


def gaussian_nll(y: Any, mean: Any, var: Any, *, median: bool = False) -> float:
    """Mean (``median``: median) negative log likelihood of ``y`` under Gaussians
    ``N(mean, var)``, the variance floored at :data:`VAR_FLOOR`."""
    v = np.maximum(np.asarray(var, dtype=float), VAR_FLOOR)
    r = np.asarray(y, dtype=float) - np.asarray(mean, dtype=float)
    nll = 0.5 * np.log(2.0 * math.pi * v) + 0.5 * r * r / v
    return float(np.median(nll) if median else np.mean(nll))


def interval_scores(prefix: str, y: np.ndarray, intervals: Callable[[float], Any]) -> dict:
    """``{prefix + "coverage80": ..., prefix + "width80": ..., ...}``: for each level of
    :data:`INTERVAL_LEVELS`, the share of ``y`` inside ``intervals(level) -> (lo, hi)``
    (ends included) and the intervals' mean width."""
    out: dict[str, float] = {}
    for pct in INTERVAL_LEVELS:
        lo, hi = intervals(pct / 100.0)
        out[f"{prefix}coverage{pct}"] = float(np.mean((lo <= y) & (y <= hi)))
        out[f"{prefix}width{pct}"] = float(np.mean(hi - lo))
    return out


# -------------------------------------------------------------- scoring


@dataclass(frozen=True)
class CalibrationRow:
    """The scores of one model fitted on one training set: those of :func:`score` and,
    where the model could be calibrated, its calibrated distribution's coverage and mean
    width of the central intervals (:func:`interval_scores`)."""

    model: str
    dataset_size: int
    mse: float
    spearman: float | None
    auroc: float | None
    nll: float | None
    nll_median: float | None = None
    raw_coverage80: float | None = None
    raw_coverage90: float | None = None
    raw_coverage95: float | None = None
    raw_width80: float | None = None
    raw_width90: float | None = None
    raw_width95: float | None = None
    coverage80: float | None = None
    coverage90: float | None = None
    coverage95: float | None = None
    width80: float | None = None
    width90: float | None = None
    width95: float | None = None


@dataclass(frozen=True)
class Calibration:
    """The rows, the (model, size) pairs that could not be fitted with the reason, a
    description of the held-out pours and, on the plant, what its noise allows
    (:meth:`RepeatedPours.floor`, and :meth:`RepeatedPours.oracle_spearman` per row) and
    ``true_rho`` per row: the Spearman of the MDE with the mean's true error against
    the noise-free plant, the ``rho`` of the MDE-quality knob (``uamcts knob``)."""

    rows: list[CalibrationRow]
    skipped: list[tuple[str, int, str]]
    source: str
    n_test: int
    floor: dict[str, float | None] | None = None
    oracle: list[float | None] | None = None
    true_rho: list[float | None] | None = None
    #: The (model, size) pairs fitted but not calibrated, with the reason.
    not_calibrated: list[tuple[str, int, str]] = field(default_factory=list)


def score(model: Any, test: PourDataset, tolerance: float) -> dict[str, Any]:
    """Test MSE, Spearman and AUROC of the ``"variance"`` MDE, the mean and median NLL
    (or ``None``), and the raw Gaussian's intervals (:func:`interval_scores`, prefix
    ``raw_``): ``N(mean, var)``, ``var`` the variance a calibration scales
    (:func:`~uamcts.models.calibrated.predictive_variance`)."""
    from scipy.special import ndtri

    Z, y = test.features(), test.targets()
    mean, mde = model.predict_mean_mde(Z, "variance")
    abs_error = np.abs(mean - y)
    obs_var = observation_variance(model, Z)
    sd = np.sqrt(predictive_variance(model, Z)[1])

    def gaussian(level: float) -> tuple[np.ndarray, np.ndarray]:
        half = float(ndtri(0.5 + 0.5 * level)) * sd
        return mean - half, mean + half

    return {
        "mse": float(np.mean(abs_error**2)),
        "spearman": spearman(mde, abs_error),
        "auroc": auroc(mde, abs_error > tolerance),
        "nll": None if obs_var is None else gaussian_nll(y, mean, obs_var),
        "nll_median": None if obs_var is None else gaussian_nll(y, mean, obs_var, median=True),
        **interval_scores("raw_", y, gaussian),
    }


def _datasets(
    settings: CalibrateSettings,
) -> tuple[Mapping[int, PourDataset], PourDataset, str, RepeatedPours | None]:
    if settings.data is not None:
        train, test = load_datasets(settings.data, settings.sizes)
        return train, test, f"the {len(test)} pours of {settings.data}/test.csv", None
    cfg = plant_config(settings.plant)
    data = make_paper_datasets(settings.data_seed, cfg, sizes=DATASET_SIZES)
    rep = repeated_pours(settings.data_seed, settings.n_eval, NOISE_REPEATS, cfg)
    source = (
        f"{len(rep.pours)} held-out pours of the simulated plant {settings.plant!r} (random grid "
        f"pours from a full bottle until the level passes {EVAL_LEVEL_PCT:g} %, seed SeedSequence("
        f"{settings.data_seed}, spawn_key=({EVAL_SPAWN_KEY},)), never used by the training "
        f"data of data seed {settings.data_seed})"
    )
    return data.train, rep.pours, source, rep


def calibrate(
    settings: CalibrateSettings, progress: Callable[[int, int, str], None] | None = None
) -> Calibration:
    """Fit every model of ``settings`` on each training set and score it on the held-out
    pours. A fit that refuses its data (too few rows) is listed in ``skipped``.
    ``progress(done, total, what)`` is called after each fit."""
    train, test, source, rep = _datasets(settings)
    rows: list[CalibrationRow] = []
    oracle: list[float | None] = []
    true_rho: list[float | None] = []
    truth = NominalPlantModel(plant_config(settings.plant)) if rep is not None else None
    skipped: list[tuple[str, int, str]] = []
    uncalibrated: list[tuple[str, int, str]] = []
    pairs = [(m, s) for m in settings.models for s in sorted(settings.sizes, reverse=True)]
    for i, (name, size) in enumerate(pairs):
        ds = train[size]
        try:
            model = fit_model(name, ds.features(), ds.targets(), seed=settings.seed)
        except ValueError as exc:
            skipped.append((name, size, str(exc)))
        else:
            scores = score(model, test, settings.tolerance)
            try:
                z = loo_residuals(name, ds.features(), ds.targets(), seed=settings.seed)
            except ValueError as exc:
                uncalibrated.append((name, size, str(exc)))
            else:  # the calibrated distribution's intervals, without a prefix
                cal = partial(CalibratedModel(model, z).interval, test.features())
                scores.update(interval_scores("", test.targets(), cal))
            rows.append(CalibrationRow(name, size, **scores))
            if rep is not None and truth is not None:
                Z = test.features()
                mean, mde = model.predict_mean_mde(Z, "variance")
                oracle.append(rep.oracle_spearman(mean))
                true_rho.append(spearman(mde, np.abs(mean - truth.predict_mean_var(Z)[0])))
        if progress is not None:
            progress(i + 1, len(pairs), f"{name} on {size} pours")
    if rep is None:
        return Calibration(rows, skipped, source, len(test), not_calibrated=uncalibrated)
    return Calibration(
        rows, skipped, source, len(test), rep.floor(), oracle, true_rho, uncalibrated
    )


# --------------------------------------------------------------- output


def _cell(v: float | None, digits: int = 2) -> str:
    if v is None:
        return "-"
    return f"{v:.{digits}f}" if abs(v) < 1e4 else f"{v:.1e}"


def format_calibration(result: Calibration, tolerance: float) -> str:
    """A plain-text table, one line per model and training size, and the skipped fits."""
    oracle = result.oracle
    notes = [
        f"Scored on {result.source}. Test MSE in (% level)^2; Spearman: rank correlation "
        f'of the "variance" MDE with |error|; AUROC: the MDE as a detector of |error| > '
        f"{tolerance:g} % level; NLL, NLL med: mean and median Gaussian negative log "
        "likelihood per pour (- where the model has no predictive distribution)."
    ]
    head = (
        f"{'model':<14}{'size':>5}{'test MSE':>10}{'Spearman':>10}{'AUROC':>8}{'NLL':>10}"
        f"{'NLL med':>9}"
    )
    if oracle is not None and result.floor is not None:
        head += f"{'oracle':>8}{'true rho':>10}"
        notes.append(
            "oracle: the Spearman of an MDE that knew each pour's expected |error| of the "
            f"same mean ({NOISE_REPEATS} repeats of the pour from its hidden state). The "
            f"plant's noise alone: MSE {result.floor['mse']:.1f} for a model that knew the "
            f"plant's mean of each pour, Spearman {_cell(result.floor['spearman'])} for an "
            "MDE that knew each pour's noise std. true rho: the Spearman of the MDE with the "
            "mean's error against the noise-free plant, the scale of uamcts knob's rho."
        )
    lines = [textwrap.fill(n, 100) for n in notes] + ["", head, "-" * len(head)]
    for i, r in enumerate(result.rows):
        lines.append(
            f"{r.model:<14}{r.dataset_size:>5d}{r.mse:>10.1f}{_cell(r.spearman):>10}"
            f"{_cell(r.auroc):>8}{_cell(r.nll):>10}{_cell(r.nll_median):>9}"
            + (f"{_cell(oracle[i]):>8}" if oracle is not None else "")
            + (f"{_cell(result.true_rho[i]):>10}" if result.true_rho is not None else "")
        )
    lines += ["", *_interval_table(result)]
    for title, pairs in (("not fitted", result.skipped), ("not calibrated", result.not_calibrated)):
        if pairs:
            lines += ["", f"{title}:"]
            lines += [f"  {name} on {size} pours: {why}" for name, size, why in pairs]
    return "\n".join(lines)


def _interval_table(result: Calibration) -> list[str]:
    note = (
        "Central intervals on the same pours: coverage (the share of pours inside) and mean "
        "width (% level) of the 80, 90 and 95 % intervals; raw: the model's Gaussian N(mean, "
        "var), var the variance of a new measurement where the model has one, else its "
        "predictive variance; cal: the distribution calibrated on the model's leave-one-out "
        "residuals, uamcts.models.calibrated (- where the model cannot be refitted on one "
        "pour less)."
    )
    levels = "".join(f"{f'{p} %':>11}" for p in INTERVAL_LEVELS)
    wide = "".join(f"{f'{p} %':>15}" for p in INTERVAL_LEVELS)
    head = f"{'model':<14}{'size':>5}{levels}{wide}"
    over = f"{'':<19}{'coverage (raw, cal)':>33}{'mean width, % level (raw, cal)':>45}"
    lines = [textwrap.fill(note, 100), "", over, head, "-" * len(head)]
    for r in result.rows:
        cells = [f"{r.model:<14}{r.dataset_size:>5d}"]
        for kind, digits, width in (("coverage", 2, 4), ("width", 1, 6)):
            for p in INTERVAL_LEVELS:
                raw, cal = (_cell(getattr(r, f"{k}{p}"), digits) for k in (f"raw_{kind}", kind))
                cells.append(f"  {raw:>{width}} {cal:>{width}}")
        lines.append("".join(cells))
    return lines


def calibration_json(settings: CalibrateSettings, result: Calibration) -> dict[str, Any]:
    """``{"settings": ..., "rows": [...], "skipped": [...], "not_calibrated": [...],
    "noise_floor": ...}`` for ``--json``; a row holds the fields of
    :class:`CalibrationRow`; ``noise_floor`` (``None`` with ``--data``) holds the plant's
    floor and the best possible Spearman of each row (``oracle_spearman``, in the rows'
    order)."""
    return {
        "settings": {
            **asdict(settings),
            "models": list(settings.models),
            "sizes": list(settings.sizes),
            "scored_on": result.source,
            "n_test": result.n_test,
            "mde": "variance",
        },
        "rows": [asdict(r) for r in result.rows],
        "skipped": [{"model": m, "dataset_size": s, "reason": why} for m, s, why in result.skipped],
        "not_calibrated": [
            {"model": m, "dataset_size": s, "reason": why} for m, s, why in result.not_calibrated
        ],
        "noise_floor": None
        if result.floor is None
        else {**result.floor, "oracle_spearman": result.oracle, "true_rho": result.true_rho},
    }
