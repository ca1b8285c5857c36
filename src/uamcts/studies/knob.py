"""``uamcts knob``: how good must the MDE be? The planners on a model's mean with an MDE
of known quality ``rho`` (:class:`~uamcts.pouring.ranked_mde.KnobMDE`), across plants.

For each plant of :attr:`KnobSettings.plants` and each ``rho`` the study runs one
reproduction (``reproduce --plant P --mde-rho RHO``, iteration budget) into
``out/<plant>/rho-<rho>/``; every folder resumes on its own, so the study does. Trials
are paired across planners, ``rho`` and plants of the same seed (the same targets and
plant noise streams). :func:`knob_summary` compares every planner with plain MCTS trial
by trial (paired bootstrap interval, exact McNemar) and checks that MCTS, which never
reads the MDE, ran the very same episodes at every ``rho``. What it found:
``docs/results.md``, "How good must the MDE be?".
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uamcts._params import check_fields, setting
from uamcts._validation import check_real
from uamcts.engine.registry import get_planner_spec, planner_names
from uamcts.experiments.backend import Backend
from uamcts.experiments.folders import claim_folder, make_folder
from uamcts.experiments.paired import paired_difference, paired_successes
from uamcts.experiments.reproduce import ReproduceSettings
from uamcts.experiments.settings import MAX_TRIALS, check_sizes
from uamcts.experiments.stats import counted_episodes
from uamcts.experiments.store import (
    RESULTS,
    SETTINGS,
    check_study_folder,
    folder_lock,
    load_results,
)
from uamcts.pouring.paper import DATASET_SIZES
from uamcts.pouring.plants import get_plant
from uamcts.studies.cells import run_cells

__all__ = ["BASELINE", "KnobSettings", "knob_summary", "run_knob"]

#: The planner every other is compared with: it never reads the MDE.
BASELINE = "mcts"
SUMMARY = "knob_summary.json"


@dataclass(frozen=True)
class KnobSettings:
    """The study's grid and budget (``docs/defaults.md``, "Experiment")."""

    plants: tuple[str, ...] = ("table1-steady", "table1-low", "table1")
    rhos: tuple[float, ...] = (0.0, 0.25, 0.5, 0.75, 1.0)
    trials: int = setting(100, integer=True, low=1, high=MAX_TRIALS)
    iterations: int = setting(1000, integer=True, low=1, high=10**9)
    sizes: tuple[int, ...] = DATASET_SIZES
    planners: tuple[str, ...] = field(default_factory=lambda: planner_names(paper=True))
    seed: int = setting(0, integer=True, low=0)
    data_seed: int = setting(0, integer=True, low=0)
    model: str = "gp"

    def __post_init__(self) -> None:
        for name in ("plants", "rhos", "sizes", "planners"):
            values = getattr(self, name)
            if not values:
                raise ValueError(f"{name} must name at least one value")
            if len(set(values)) != len(values):
                raise ValueError(f"{name} must not repeat a value, got {list(values)}")
        for p in self.plants:
            get_plant(p, "plants")
        for r in self.rhos:
            check_real("rhos", r, low=0.0, high=1.0)
        check_sizes(self.sizes)
        for p in self.planners:
            get_planner_spec(p, what="planners")
        if BASELINE not in self.planners:
            raise ValueError(f"planners must include {BASELINE!r}, the baseline of every pair")
        check_fields(self)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        for k in ("plants", "rhos", "sizes", "planners"):
            d[k] = list(d[k])
        return d

    def reproduction(self, plant: str, rho: float) -> ReproduceSettings:
        """The reproduction of one plant and ``rho``."""
        return ReproduceSettings(
            trials=self.trials,
            seconds=None,
            iterations=self.iterations,
            seed=self.seed,
            data_seed=self.data_seed,
            planners=self.planners,
            sizes=self.sizes,
            model=self.model,
            plant=plant,
            mde_rho=float(rho),
        )


def folder(out: Path, plant: str, rho: float) -> Path:
    """The reproduction folder of one plant and ``rho``."""
    return out / plant / f"rho-{rho:g}"


def run_knob(
    settings: KnobSettings,
    out: str | Path,
    *,
    jobs: int = 1,
    backend: Backend | None = None,
    plugins: Sequence[str] = (),
    progress: bool = True,
    say: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run (or resume) the study into ``out``; return :func:`knob_summary`'s result (also
    written to ``out/knob_summary.json``, with ``out/knob.md`` and ``out/knob.png``)."""
    tell = say or (lambda m: print(m, file=sys.stderr))
    out = Path(out)
    claim_folder(out, "knob")
    check_study_folder(out, SETTINGS, settings.to_dict(), ignore=("trials",))
    make_folder(out, "knob")
    with folder_lock(out):
        (out / SETTINGS).write_text(json.dumps(settings.to_dict(), indent=2) + "\n")
        cells = [
            (f"plant {p}, rho {r:g}", settings.reproduction(p, r), folder(out, p, r))
            for p in settings.plants
            for r in settings.rhos
        ]
        run_cells(
            cells, say=tell, jobs=jobs, backend=backend, plugins=plugins, progress=progress,
            report=False,
        )  # fmt: skip
        summary = knob_summary(settings, out)
        (out / SUMMARY).write_text(json.dumps(summary, indent=2) + "\n")
        from uamcts.studies.knob_report import write_knob_report

        write_knob_report(summary, out)
    return summary


def _records(settings: KnobSettings, out: Path, plant: str, rho: float) -> list[dict[str, Any]]:
    s = settings.reproduction(plant, rho)
    recs = load_results(folder(out, plant, rho) / RESULTS, s.identity_hash(), s.task)
    return counted_episodes(recs, settings.trials)[0]


def _episode_key(r: dict[str, Any]) -> tuple[Any, ...]:
    steps = tuple((s["alpha"], s["d"], s["true_level"]) for s in r.get("steps", ()))
    return (r["success"], r["n_actions"], r["final_true_level"], steps)


def measured_rho(settings: KnobSettings, plant: str, size: int, rho: float) -> dict[str, float]:
    """The Spearman correlation the knob reaches with the true error on the reference set
    and on the held-out pours of ``uamcts calibrate`` (the states the planners visit)."""
    from uamcts.pouring.model_fit import fit_paper_models
    from uamcts.pouring.oracle import NominalPlantModel
    from uamcts.pouring.ranked_mde import KnobMDE, knob_spearman
    from uamcts.pouring.study import knob_seed
    from uamcts.studies.calibrate import evaluation_pours

    cfg = get_plant(plant).config
    key = (plant, size, settings.model, settings.data_seed)
    if key not in _TRUTH_CACHE:
        model = fit_paper_models(settings.data_seed, (size,), settings.model, cfg)[1][size]
        _TRUTH_CACHE[key] = (
            model,
            NominalPlantModel(cfg),
            evaluation_pours(settings.data_seed, 500, cfg),
        )
    model, truth, pours = _TRUTH_CACHE[key]
    knob = KnobMDE(model, rho, seed=knob_seed(settings.data_seed, size), truth=truth)
    return {
        "reference": knob_spearman(knob),
        "held_out": knob_spearman(knob, pours.features()),
    }


_TRUTH_CACHE: dict[tuple[Any, ...], Any] = {}


def model_placements(settings: KnobSettings) -> list[dict[str, Any]]:
    """Where each practical model sits on the ``rho`` axis: the Spearman correlation of
    its ``"variance"`` MDE with its mean's true error (against the noise-free plant) on
    the 500 held-out pours, per plant and size (the ``true rho`` of ``uamcts
    calibrate``). Models that cannot be fitted on a size are left out."""
    from uamcts.models import fit_model
    from uamcts.pouring.data import make_paper_datasets
    from uamcts.pouring.oracle import NominalPlantModel
    from uamcts.studies.calibrate import evaluation_pours, fittable_models, spearman

    out: list[dict[str, Any]] = []
    for plant in settings.plants:
        cfg = get_plant(plant).config
        data = make_paper_datasets(settings.data_seed, cfg, sizes=DATASET_SIZES)
        pours = evaluation_pours(settings.data_seed, 500, cfg)
        Z = pours.features()
        truth = NominalPlantModel(cfg).predict_mean_var(Z)[0]
        for size in settings.sizes:
            ds = data.train[size]
            for name in fittable_models():
                try:
                    model = fit_model(name, ds.features(), ds.targets(), seed=0)
                except ValueError:
                    continue  # too few rows for this model
                mean, mde = model.predict_mean_mde(Z, "variance")
                rho = spearman(mde, np.abs(mean - truth))
                out.append({"plant": plant, "dataset_size": size, "model": name, "rho": rho})
    return out


def knob_summary(settings: KnobSettings, out: str | Path) -> dict[str, Any]:
    """Success of every planner and its paired difference to MCTS per plant, size and
    ``rho``, the ``rho`` measured, and whether MCTS's episodes are the same at every
    ``rho`` (``mcts_identical``). Reads only."""
    out = Path(out)
    rows: list[dict[str, Any]] = []
    checks: list[dict[str, Any]] = []
    for plant in settings.plants:
        by_rho = {r: _records(settings, out, plant, r) for r in settings.rhos}
        for size in settings.sizes:
            mcts_runs = [
                {
                    int(r["trial"]): _episode_key(r)
                    for r in recs
                    if r["planner"] == BASELINE and int(r["dataset_size"]) == size
                }
                for recs in by_rho.values()
            ]
            common = set.intersection(*(set(m) for m in mcts_runs))
            same = all(m[t] == mcts_runs[0][t] for m in mcts_runs for t in common)
            checks.append(  # no trial in common: nothing checked (None), not "identical"
                {
                    "plant": plant,
                    "dataset_size": size,
                    "trials": len(common),
                    "identical": same if common else None,
                }
            )
            for rho, recs in by_rho.items():
                row: dict[str, Any] = {
                    "plant": plant,
                    "dataset_size": size,
                    "rho": rho,
                    "measured_rho": measured_rho(settings, plant, size, rho),
                    "success": {},
                    "vs_mcts": {},
                }
                for p in settings.planners:
                    xs = [
                        bool(r["success"])
                        for r in recs
                        if r["planner"] == p and int(r["dataset_size"]) == size
                    ]
                    row["success"][p] = {"n": len(xs), "rate": float(np.mean(xs)) if xs else None}
                    if p != BASELINE:
                        a, b = paired_successes(recs, p, BASELINE, size)
                        if a:
                            row["vs_mcts"][p] = paired_difference(a, b).to_dict()
                rows.append(row)
    return {
        "settings": settings.to_dict(),
        "rows": rows,
        "placements": model_placements(settings),
        "mcts_identical": checks,
        "all_mcts_identical": all(c["identical"] is True for c in checks),
    }


def settings_from_args(args: Any, **overrides: Any) -> KnobSettings:
    """The study named by a command line (fields that ``args`` has; lists become tuples)."""
    kw: dict[str, Any] = {}
    for f in KnobSettings.__dataclass_fields__:
        if hasattr(args, f):
            v = getattr(args, f)
            kw[f] = tuple(v) if isinstance(v, list) else v
    kw.update(overrides)
    return KnobSettings(**kw)
