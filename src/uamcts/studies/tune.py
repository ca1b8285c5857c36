"""The hyperparameter study the paper leaves for future work (``uamcts tune``).

Per planner and model size, Optuna's TPE sampler proposes values of the planner's
``search_space`` (its registry entry); each candidate runs the reproduction on the
*tuning* trials (seed ``seed``) and scores its success rate. The best candidate and the
paper's values then run on *held-out* trials of a seed the study never saw, paired, and
the report compares them. Every run is an ordinary, resumable reproduction folder
under ``out``; the Optuna studies live in ``out/studies.journal``, so a stopped study
resumes. How to read the results: ``docs/results.md``.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from uamcts._params import check_fields, setting
from uamcts.engine.config import check_budget
from uamcts.engine.registry import get_planner_spec, planner_names
from uamcts.experiments.backend import Backend
from uamcts.experiments.folders import claim_folder, make_folder
from uamcts.experiments.paired import paired_difference, paired_successes
from uamcts.experiments.reproduce import run_reproduction
from uamcts.experiments.settings import ReproduceSettings, check_sizes
from uamcts.experiments.store import check_study_folder, folder_lock
from uamcts.plugins import record_plugins
from uamcts.pouring.plants import DEFAULT_PLANT, get_plant

__all__ = ["TuneSettings", "run_tune", "tunable_planners"]

SETTINGS = "tune.json"
JOURNAL = "studies.journal"


def tunable_planners() -> tuple[str, ...]:
    """The registered planners with a search space, in registration order."""
    return tuple(n for n in planner_names() if get_planner_spec(n).search_space)


@dataclass(frozen=True)
class TuneSettings:
    """What a study tunes and how (every field is part of the study's identity).

    ``candidates`` proposals per planner and size, each scored on ``tuning_trials``
    trials of seed ``seed``; the best and the paper's values then run on
    ``held_out_trials`` trials of seed ``held_out_seed``. The budget per decision is
    ``iterations`` and/or ``seconds``; ``sampler_seed`` seeds TPE.
    """

    planners: tuple[str, ...] = field(default_factory=tunable_planners)
    sizes: tuple[int, ...] = (40, 20, 10, 5)
    candidates: int = setting(16, integer=True, low=1, high=10_000)
    tuning_trials: int = setting(30, integer=True, low=1, high=100_000)
    held_out_trials: int = setting(120, integer=True, low=1, high=100_000)
    iterations: int | None = 1000
    seconds: float | None = None
    seed: int = setting(1, integer=True, low=0)
    held_out_seed: int = setting(2, integer=True, low=0)
    data_seed: int = setting(0, integer=True, low=0)
    sampler_seed: int = setting(0, integer=True, low=0)
    plant: str = DEFAULT_PLANT

    def __post_init__(self) -> None:
        get_plant(self.plant, "plant")
        if not self.planners:
            raise ValueError("planners must name at least one planner")
        for p in self.planners:
            if not get_planner_spec(p, what="planners").search_space:
                raise ValueError(
                    f"planners {p!r} has no search space to tune (a planner declares one "
                    "with PlannerSpec(search_space=...)); tunable: "
                    f"{', '.join(tunable_planners())}"
                )
        check_sizes(self.sizes)
        check_budget(self.iterations, self.seconds)
        check_fields(self)
        if self.held_out_seed == self.seed:
            raise ValueError(
                f"held_out_seed must differ from seed ({self.seed}): held-out trials must be "
                "trials the study never saw"
            )

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["planners"], d["sizes"] = list(self.planners), list(self.sizes)
        return d

    def base(self, seed: int, trials: int, planner: str, size: int) -> ReproduceSettings:
        """The reproduction settings of one planner and size (the paper's values)."""
        return ReproduceSettings(
            trials=trials,
            seconds=self.seconds,
            iterations=self.iterations,
            seed=seed,
            data_seed=self.data_seed,
            planners=(planner,),
            sizes=(size,),
            plant=self.plant,
        )


def _check_folder(out: Path, settings: TuneSettings) -> None:
    check_study_folder(out, SETTINGS, settings.to_dict(), kind="tune")


def _study(storage: Any, planner: str, size: int, sampler_seed: int) -> Any:
    import optuna

    sampler = optuna.samplers.TPESampler(seed=sampler_seed)
    return optuna.create_study(
        study_name=f"{planner}/{size}",
        storage=storage,
        sampler=sampler,
        direction="maximize",
        load_if_exists=True,
    )


def _success(outcome: Any) -> float:
    row = outcome.table2[0]
    return float(row["success_rate"])


def run_tune(
    settings: TuneSettings,
    out: str | Path,
    *,
    jobs: int = 1,
    backend: Backend | None = None,
    plugins: Sequence[str] = (),
    say: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run (or resume) the study into folder ``out`` and return its summary (also written
    to ``out/tune_summary.json``, with ``out/tune.md`` and the figures)."""
    try:
        import optuna
        from optuna.storages import JournalStorage
        from optuna.storages.journal import JournalFileBackend
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise ValueError("uamcts tune needs Optuna: pip install uamcts[tune]") from exc
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    tell = say or (lambda m: print(m, file=sys.stderr))
    out = Path(out)
    claim_folder(out, "tune")
    _check_folder(out, settings)
    make_folder(out, "tune")
    with folder_lock(out):
        (out / SETTINGS).write_text(json.dumps(settings.to_dict(), indent=2) + "\n")
        record_plugins(out, plugins)
        storage = JournalStorage(JournalFileBackend(str(out / JOURNAL)))
        common: dict[str, Any] = dict(
            jobs=jobs, backend=backend, plugins=plugins, progress=False, report=False
        )
        cells = []
        for planner in settings.planners:
            space = get_planner_spec(planner).search_space
            for size in settings.sizes:
                study = _study(storage, planner, size, settings.sampler_seed)
                for t in study.get_trials(deepcopy=False):
                    if t.state == optuna.trial.TrialState.RUNNING:  # a run that was stopped
                        study.tell(t.number, state=optuna.trial.TrialState.FAIL)
                done = [
                    t for t in study.get_trials() if t.state == optuna.trial.TrialState.COMPLETE
                ]
                base = settings.base(settings.seed, settings.tuning_trials, planner, size)
                for k in range(len(done), settings.candidates):
                    trial = study.ask()
                    params = {
                        name: trial.suggest_float(name, lo, hi, log=True)
                        for name, (lo, hi) in space.items()
                    }
                    folder = out / "candidates" / f"{planner}_{size}" / f"{trial.number:04d}"
                    outcome = run_reproduction(replace(base, **params), folder, **common)
                    if outcome.interrupted:
                        study.tell(trial.number, state=optuna.trial.TrialState.FAIL)
                        raise KeyboardInterrupt
                    value = _success(outcome)
                    study.tell(trial.number, value)
                    tell(
                        f"{planner} {size} pt: candidate {k + 1}/{settings.candidates} "
                        f"{_fmt(params)} -> {100 * value:.0f} % on {settings.tuning_trials} trials"
                    )
                best = study.best_trial
                cells.append((planner, size, study, dict(best.params), best.value))
        summary = _held_out(settings, out, cells, common, tell)
        summary["settings"] = settings.to_dict()
        (out / "tune_summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        from uamcts.studies.tune_report import write_tune_report

        write_tune_report(summary, {(p, s): st for p, s, st, _, _ in cells}, out)
    return summary


def _fmt(params: dict[str, float]) -> str:
    return ", ".join(f"{k}={v:.3g}" for k, v in params.items())


def _held_out(
    settings: TuneSettings,
    out: Path,
    cells: list[tuple[str, int, Any, dict[str, float], float]],
    common: dict[str, Any],
    tell: Callable[[str], None],
) -> dict[str, Any]:
    """The best candidate and the paper's values of every cell on the held-out trials."""
    rows = []
    held: dict[tuple[str, int, str], list[dict[str, Any]]] = {}
    for planner, size, _study, best, tuning_value in cells:
        base = settings.base(settings.held_out_seed, settings.held_out_trials, planner, size)
        runs = {}
        variants: tuple[tuple[str, dict[str, Any]], ...] = (("paper", {}), ("tuned", best))
        for variant, params in variants:
            folder = out / "held_out" / f"{planner}_{size}_{variant}"
            outcome = run_reproduction(replace(base, **params), folder, **common)
            if outcome.interrupted:
                raise KeyboardInterrupt
            runs[variant] = held[(planner, size, variant)] = outcome.records
        tuned, paper = (
            [bool(r["success"]) for r in sorted(runs[v], key=lambda r: int(r["trial"]))]
            for v in ("tuned", "paper")
        )
        diff = paired_difference(tuned, paper)
        rows.append(
            {
                "planner": planner,
                "dataset_size": size,
                "tuned": best,
                "paper": {k: getattr(base, k) for k in best},
                "tuning_success": tuning_value,
                "held_out_tuned": diff.rate_a,
                "held_out_paper": diff.rate_b,
                "tuned_minus_paper": diff.to_dict(),
            }
        )
        tell(
            f"{planner} {size} pt held out: tuned {100 * diff.rate_a:.0f} %, paper's values "
            f"{100 * diff.rate_b:.0f} %, difference {diff.text()}"
        )
    return {"rows": rows, "ranking": _ranking(settings, held)}


def _ranking(
    settings: TuneSettings, held: dict[tuple[str, int, str], list[dict[str, Any]]]
) -> list[dict[str, Any]]:
    """Per size, the planners ordered by held-out success, with the paper's values and
    tuned, and the paired difference of each pair of planners in both variants."""
    ranks = []
    for size in settings.sizes:
        records: dict[str, dict[str, list[dict[str, Any]]]] = {}
        for planner in settings.planners:
            for variant in ("paper", "tuned"):
                records.setdefault(variant, {})[planner] = held[(planner, size, variant)]
        entry: dict[str, Any] = {"dataset_size": size}
        for variant, by_planner in records.items():
            rates = {
                p: sum(bool(r["success"]) for r in recs) / max(len(recs), 1)
                for p, recs in by_planner.items()
            }
            entry[variant] = sorted(rates, key=lambda p: -rates[p])
            entry[f"{variant}_success"] = rates
        names = list(settings.planners)
        for variant in ("paper", "tuned"):
            pairs = []
            for i, a in enumerate(names):
                for b in names[i + 1 :]:
                    merged = records[variant][a] + records[variant][b]
                    xa, xb = paired_successes(merged, a, b, size)
                    if xa:
                        pairs.append({"a": a, "b": b, **paired_difference(xa, xb).to_dict()})
            entry[f"{variant}_pairs"] = pairs
        ranks.append(entry)
    return ranks


def settings_from_args(args: Any) -> TuneSettings:
    """The study named by a command line (fields that ``args`` has)."""
    kw = {f.name: getattr(args, f.name) for f in fields(TuneSettings) if hasattr(args, f.name)}
    for name in ("planners", "sizes"):
        if name in kw:
            kw[name] = tuple(kw[name])
    return TuneSettings(**kw)
