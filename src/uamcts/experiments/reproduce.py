"""The paper's closed-loop experiment (Sec. VI): planners x models x trials.

``run_reproduction`` fits the four GPs (Table I), then runs one episode per
(planner, dataset size, trial), in parallel processes, appending each finished
episode to ``results.jsonl`` at once. Each episode's randomness comes from its
own seeds: the trial fixes ``x_ref`` and the plant's noise stream (the same for
every planner), and the planner's generator comes from (seed, trial, size,
planner). Results are therefore independent of the number of jobs and of the
order, and a run can be stopped and resumed, or extended with more trials.
"""

from __future__ import annotations

import csv
import hashlib
import json
import logging
import math
import os
import sys
import time
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from uamcts._validation import check_int, check_real
from uamcts.engine.planner import make_planner
from uamcts.engine.registry import get_planner_spec, planner_names, planner_seed_key
from uamcts.experiments.episode import run_episode
from uamcts.experiments.paper import DATASET_SIZES, TABLE2
from uamcts.experiments.table1 import ModelRow, fit_models, save_datasets, table1
from uamcts.models.gp import GPModel
from uamcts.pouring.data import make_paper_datasets
from uamcts.pouring.plant import PouringPlant
from uamcts.pouring.task import MDE_KINDS, REWARDS, PouringTask, PouringTaskConfig

__all__ = [
    "Progress",
    "ReproduceSettings",
    "ReproductionOutcome",
    "SettingsMismatchError",
    "effective_jobs",
    "format_table2",
    "load_results",
    "run_one",
    "run_reproduction",
    "summarize",
    "wilson_interval",
]

log = logging.getLogger(__name__)

MEASURES = ("direct", "camera")
MODELS = ("gp", "oracle")
RESULTS = "results.jsonl"
SETTINGS = "settings.json"


class SettingsMismatchError(ValueError):
    """The output folder holds results made with other settings."""


@dataclass(frozen=True)
class ReproduceSettings:
    """Everything that determines the results of a reproduction (``docs/defaults.md``).

    ``trials`` is not part of a run's identity: the same folder can be extended with
    more trials, whose episodes get their own seeds.
    """

    trials: int = 30
    seconds: float | None = 0.5
    iterations: int | None = None
    seed: int = 0
    data_seed: int = 0
    planners: tuple[str, ...] = field(default_factory=lambda: planner_names(paper=True))
    sizes: tuple[int, ...] = DATASET_SIZES
    h: float = 10.0
    tau: float = 0.1
    w: float = 2.0
    c_uct: float = math.sqrt(2.0)
    tolerance: float = 2.5
    n_max: int = 8
    x_ref_low: float = 20.0
    x_ref_high: float = 80.0
    max_actions: int = 10
    mde: str = "variance"
    reward: str = "paper"
    measure: str = "direct"
    model: str = "gp"

    def __post_init__(self) -> None:
        check_int("trials", self.trials, low=1)
        if self.seconds is None and self.iterations is None:
            raise ValueError("a budget is required: set seconds (> 0) and/or iterations (>= 1)")
        if self.seconds is not None:
            check_real("seconds", self.seconds, low=0.0, low_open=True)
        if self.iterations is not None:
            check_int("iterations", self.iterations, low=1)
        check_int("seed", self.seed, low=0)
        check_int("data_seed", self.data_seed, low=0)
        if not self.planners:
            raise ValueError(f"planners must name at least one of {', '.join(planner_names())}")
        for p in self.planners:
            get_planner_spec(p, what="planners")
        if len(set(self.planners)) != len(self.planners):
            raise ValueError(f"planners must not repeat a name, got {list(self.planners)}")
        if not self.sizes:
            raise ValueError(f"sizes must name at least one of {DATASET_SIZES}")
        for s in self.sizes:
            check_int("sizes", s, low=2, high=max(DATASET_SIZES))
        if len(set(self.sizes)) != len(self.sizes):
            raise ValueError(f"sizes must not repeat a size, got {list(self.sizes)}")
        check_real("h", self.h, low=0.0)
        check_real("tau", self.tau, low=0.0, low_open=True)
        check_real("w", self.w, low=0.0)
        check_real("c_uct", self.c_uct, low=0.0, low_open=True)
        check_real("tolerance", self.tolerance, low=0.0, high=50.0, low_open=True)
        check_int("n_max", self.n_max, low=0)
        check_real("x_ref_low", self.x_ref_low, low=0.0, high=100.0, low_open=True)
        check_real("x_ref_high", self.x_ref_high, low=self.x_ref_low, high=100.0, high_open=True)
        check_int("max_actions", self.max_actions, low=1)
        if self.mde not in MDE_KINDS:
            raise ValueError(f"mde must be one of {', '.join(MDE_KINDS)}; got {self.mde!r}")
        if self.reward not in REWARDS:
            raise ValueError(f"reward must be one of {', '.join(REWARDS)}; got {self.reward!r}")
        if self.model not in MODELS:
            raise ValueError(f"model must be one of {', '.join(MODELS)}; got {self.model!r}")
        if self.measure not in MEASURES:
            raise ValueError(f"measure must be one of {', '.join(MEASURES)}; got {self.measure!r}")

    def identity(self) -> dict[str, Any]:
        """The settings that must match for results to be combined (all but ``trials``)."""
        d = asdict(self)
        d.pop("trials")
        d["planners"] = list(self.planners)
        d["sizes"] = list(self.sizes)
        return d

    def identity_hash(self) -> str:
        """The ``settings_id`` of the records: a hash of :meth:`identity` with every field
        under the name it had when result folders were first written (``tolerance`` was
        ``c``), so that older folders resume."""
        ident = self.identity()
        ident["c"] = ident.pop("tolerance")
        blob = json.dumps(ident, sort_keys=True).encode()
        return hashlib.sha256(blob).hexdigest()[:16]

    def to_dict(self) -> dict[str, Any]:
        d = self.identity()
        d["trials"] = self.trials
        return d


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


# ------------------------------------------------------------------ workers
_MODEL_CACHE: dict[str, GPModel] = {}


def _model_from_doc(doc: dict[str, Any]) -> GPModel:
    key = str(doc.get("sha256"))
    if key not in _MODEL_CACHE:
        _MODEL_CACHE[key] = GPModel.from_dict(doc, "<reproduction model>")
    return _MODEL_CACHE[key]


_ORACLE: list[Any] = []


def _oracle() -> Any:
    """The noise-free plant as a model (built once per process)."""
    if not _ORACLE:
        from uamcts.pouring.oracle import NominalPlantModel

        _ORACLE.append(NominalPlantModel())
    return _ORACLE[0]


def _make_measure(settings: ReproduceSettings, seed: np.random.SeedSequence) -> Any:
    if settings.measure == "direct":
        return None
    from uamcts.pouring.camera import camera_sensor  # optional: needs OpenCV

    return camera_sensor(np.random.default_rng(seed))


def run_one(
    settings_dict: dict[str, Any], model_doc: dict[str, Any], planner: str, size: int, trial: int
) -> dict[str, Any]:
    """Run one episode and return its record (a JSON-serializable dict)."""
    logging.getLogger("uamcts").setLevel(logging.ERROR)
    settings = _settings_from_dict(settings_dict)
    model: Any = _oracle() if settings.model == "oracle" else _model_from_doc(model_doc)
    x_ref = trial_x_ref(settings, trial)
    task = PouringTask(
        model,
        PouringTaskConfig(
            x_ref=x_ref,
            tolerance=settings.tolerance,
            n_max=settings.n_max,
            reward=settings.reward,
            mde=settings.mde,
        ),
    )
    p = make_planner(
        planner,
        task,
        rng=np.random.default_rng(planner_seed(settings, trial, size, planner)),
        c_uct=settings.c_uct,
        tau=settings.tau,
        h=settings.h,
        w=settings.w,
        iterations=settings.iterations,
        seconds=settings.seconds,
    )
    plant_ss = trial_plant_seed(settings, trial)
    plant_seed, camera_seed = plant_ss.spawn(2)
    plant = PouringPlant()
    t0 = time.perf_counter()
    result = run_episode(
        p,
        task,
        plant,
        max_actions=settings.max_actions,
        plant_seed=np.random.default_rng(plant_seed),
        measure=_make_measure(settings, camera_seed),
    )
    record = {
        "settings_id": settings.identity_hash(),
        "planner": planner,
        "dataset_size": size,
        "trial": trial,
        "wall_s": time.perf_counter() - t0,
    }
    record.update(result.to_dict())
    return record


def _settings_from_dict(d: dict[str, Any]) -> ReproduceSettings:
    known = {f.name for f in fields(ReproduceSettings)}
    d = upgrade_record(d)
    unknown = set(d) - known
    if unknown:
        raise SettingsMismatchError(f"unknown settings {sorted(unknown)}")
    kw = dict(d)
    kw["planners"] = tuple(kw.get("planners", planner_names(paper=True)))
    kw["sizes"] = tuple(kw.get("sizes", DATASET_SIZES))
    return ReproduceSettings(**kw)


# ------------------------------------------------------------------ results file
#: Fields renamed since result folders were first written: old name -> new name.
RENAMED = {"c": "tolerance"}


def upgrade_record(d: dict[str, Any]) -> dict[str, Any]:
    """A copy of a settings dict or an episode record with renamed fields under their
    current names (:data:`RENAMED`)."""
    out = dict(d)
    for old, new in RENAMED.items():
        if old in out and new not in out:
            out[new] = out.pop(old)
    return out


def load_results(path: Path, settings_id: str | None = None) -> list[dict[str, Any]]:
    """Read ``results.jsonl``. A half-written last line (an interrupted write) is
    dropped from the file with a warning; a malformed line elsewhere is an error."""
    if not path.exists():
        return []
    raw = path.read_bytes()
    lines = raw.split(b"\n")
    records: list[dict[str, Any]] = []
    good_end = 0
    offset = 0
    for i, line in enumerate(lines):
        end = offset + len(line) + 1
        if line.strip():
            try:
                rec = json.loads(line)
                if not isinstance(rec, dict):
                    raise ValueError("not an object")
            except ValueError as exc:
                if i == len(lines) - 1 or all(not x.strip() for x in lines[i + 1 :]):
                    warnings.warn(
                        f"{path}: ignoring a half-written last line ({len(line)} bytes); "
                        "it is removed and its episode runs again",
                        RuntimeWarning,
                        stacklevel=2,
                    )
                    with path.open("r+b") as fh:
                        fh.truncate(good_end)
                    break
                raise ValueError(f"{path}, line {i + 1}: not a JSON record ({exc})") from exc
            if settings_id is not None and rec.get("settings_id") != settings_id:
                raise SettingsMismatchError(
                    f"{path}, line {i + 1}: this episode was run with other settings "
                    f"(settings_id {rec.get('settings_id')!r}, now {settings_id!r}); "
                    "use another --out folder"
                )
            records.append(upgrade_record(rec))
        good_end = min(end, len(raw))
        offset = end
    return records


def _check_folder_settings(out: Path, settings: ReproduceSettings) -> None:
    path = out / SETTINGS
    if path.exists():
        try:
            old = json.loads(path.read_text())
        except ValueError as exc:
            raise SettingsMismatchError(f"{path} is not valid JSON: {exc}") from exc
        new = settings.identity()
        old_id = {k: v for k, v in upgrade_record(old).items() if k != "trials"}
        if old_id != new:
            diffs = [
                f"{k}: was {old_id.get(k)!r}, now {new.get(k)!r}"
                for k in sorted(set(old_id) | set(new))
                if old_id.get(k) != new.get(k)
            ]
            raise SettingsMismatchError(
                f"{out} holds results made with other settings ({'; '.join(diffs)}); "
                "run with the same settings to resume, or choose another --out folder"
            )
    path.write_text(json.dumps(settings.to_dict(), indent=2, sort_keys=True) + "\n")


# ------------------------------------------------------------------ statistics
def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (95 % by default)."""
    if n <= 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return (lo, hi)


def summarize(
    records: Iterable[dict[str, Any]], planners: Sequence[str], sizes: Sequence[int]
) -> list[dict[str, Any]]:
    """Table II rows: success rate with its Wilson interval and the number of actions."""
    by: dict[tuple[str, int], list[dict[str, Any]]] = {}
    for r in records:
        by.setdefault((r["planner"], int(r["dataset_size"])), []).append(r)
    rows = []
    for size in sizes:
        for planner in planners:
            recs = by.get((planner, size), [])
            n = len(recs)
            k = sum(bool(r["success"]) for r in recs)
            actions = np.array([r["n_actions"] for r in recs], dtype=float)
            paper = TABLE2.get(planner, {}).get(size)
            rows.append(
                {
                    "planner": planner,
                    "dataset_size": size,
                    "trials": n,
                    "success_rate": k / n if n else float("nan"),
                    "success_ci95": list(wilson_interval(k, n)),
                    "success_rate_measured": (
                        sum(bool(r["success_measured"]) for r in recs) / n if n else float("nan")
                    ),
                    "actions_mean": float(actions.mean()) if n else float("nan"),
                    "actions_std": float(actions.std()) if n else float("nan"),
                    "hit_action_limit": sum(bool(r["hit_action_limit"]) for r in recs),
                    "paper_success_rate": paper[0] if paper else None,
                    "paper_actions_mean": paper[1] if paper else None,
                    "paper_actions_std": paper[2] if paper else None,
                }
            )
    return rows


# ------------------------------------------------------------------ progress
class Progress:
    """A small progress line on stderr: counts, rate and ETA."""

    def __init__(self, total: int, done: int = 0, stream: Any = None) -> None:
        self.total = total
        self.done = done
        self.start_done = done
        self.t0 = time.perf_counter()
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last_print = -1.0

    def update(self, n: int = 1, note: str = "") -> None:
        self.done += n
        now = time.perf_counter()
        final = self.done >= self.total
        if not self.tty and not final and now - self._last_print < 10.0:
            return
        self._last_print = now
        ran = self.done - self.start_done
        el = now - self.t0
        rate = ran / el if el > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else float("inf")
        width = 30
        fill = int(width * self.done / max(self.total, 1))
        bar = "#" * fill + "." * (width - fill)
        eta_txt = _fmt_s(eta) if math.isfinite(eta) else "?"
        line = (
            f"[{bar}] {self.done}/{self.total} episodes  {rate:.2f}/s  "
            f"elapsed {_fmt_s(el)}  ETA {eta_txt}  {note}"
        )
        if self.tty:
            self.stream.write("\r" + line[:150].ljust(150))
            if final:
                self.stream.write("\n")
        else:
            self.stream.write(line + "\n")
        self.stream.flush()


def _fmt_s(s: float) -> str:
    whole = round(s)
    h, rem = divmod(whole, 3600)
    m, sec = divmod(rem, 60)
    return f"{h}h{m:02d}m{sec:02d}s" if h else f"{m}m{sec:02d}s"


# ------------------------------------------------------------------ the run
@dataclass
class ReproductionOutcome:
    """What ``run_reproduction`` returns."""

    out: Path
    settings: ReproduceSettings
    table1: list[ModelRow]
    table2: list[dict[str, Any]]
    ran: int
    skipped: int
    interrupted: bool = False
    jobs: int = 1
    messages: list[str] = field(default_factory=list)


def effective_jobs(jobs: int, settings: ReproduceSettings) -> tuple[int, str | None]:
    """The number of worker processes: ``-1`` means all cores; a time-budgeted run gets
    at most one worker per core, because equal time budgets need equal cores."""
    cores = os.cpu_count() or 1
    if jobs == -1:
        return cores, None
    check_int("jobs", jobs, low=1)
    if settings.seconds is not None and jobs > cores:
        return cores, (
            f"--jobs {jobs} asked for more workers than the {cores} cores; a time-budgeted "
            f"run uses {cores} so that every planner gets a whole core per decision"
        )
    return jobs, None


def run_reproduction(
    settings: ReproduceSettings,
    out: str | Path,
    *,
    jobs: int = 1,
    progress: bool = True,
    report: bool = True,
    on_message: Callable[[str], None] | None = None,
) -> ReproductionOutcome:
    """Run (or resume) the reproduction into folder ``out``; see the module docstring."""
    say = on_message or (lambda m: print(m, file=sys.stderr))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    _check_folder_settings(out, settings)
    n_jobs, msg = effective_jobs(jobs, settings)
    messages = []
    if msg:
        say(msg)
        messages.append(msg)

    # Table I: data, models and their test MSE.
    data = make_paper_datasets(settings.data_seed, sizes=tuple(sorted(set(DATASET_SIZES))))
    save_datasets(data, out / "data")
    train = {s: data.train[s] for s in settings.sizes}
    models = fit_models(train)
    (out / "models").mkdir(exist_ok=True)
    docs = {}
    for size, model in models.items():
        model.save(out / "models" / f"gp_{size}.json")
        docs[size] = model.to_dict()
    t1 = table1(models, data.test)

    results_path = out / RESULTS
    sid = settings.identity_hash()
    done = load_results(results_path, sid)
    have = {(r["planner"], int(r["dataset_size"]), int(r["trial"])) for r in done}
    todo = [
        (p, s, t)
        for t in range(settings.trials)
        for s in settings.sizes
        for p in settings.planners
        if (p, s, t) not in have
    ]
    total = len(todo) + sum(1 for k in have if k[2] < settings.trials)
    skipped = total - len(todo)
    if skipped:
        say(f"resuming: {skipped} episodes already in {results_path}, {len(todo)} to run")
    bar = Progress(total, skipped) if progress else None
    ran = 0
    interrupted = False
    sdict = settings.to_dict()
    try:
        with results_path.open("a") as fh:
            for rec in _execute(todo, sdict, docs, n_jobs):
                fh.write(json.dumps(rec) + "\n")
                fh.flush()
                os.fsync(fh.fileno())
                ran += 1
                if bar is not None:
                    bar.update(1, f"{rec['planner']} {rec['dataset_size']}pt #{rec['trial']}")
    except KeyboardInterrupt:
        interrupted = True
        say(
            f"\ninterrupted: {ran} episodes recorded in {results_path}; "
            "run the same command again to resume"
        )
    except _worker_death_errors() as exc:
        interrupted = True
        say(
            f"\na worker process died ({type(exc).__name__}: {exc}); {ran} episodes recorded "
            f"in {results_path}; run the same command again to resume"
        )
    records = [r for r in load_results(results_path, sid) if int(r["trial"]) < settings.trials]
    t2 = summarize(records, settings.planners, settings.sizes)
    outcome = ReproductionOutcome(
        out, settings, t1, t2, ran, skipped, interrupted, n_jobs, messages
    )
    write_summary(outcome)
    if report:
        from uamcts.experiments.report import write_report

        write_report(outcome, records, models)
    return outcome


def _worker_death_errors() -> tuple[type[BaseException], ...]:
    """Exceptions by which joblib/loky report a worker that was killed."""
    from concurrent.futures.process import BrokenProcessPool

    errors: list[type[BaseException]] = [BrokenProcessPool]
    try:
        from joblib.externals.loky.process_executor import TerminatedWorkerError

        errors.append(TerminatedWorkerError)
    except ImportError:  # pragma: no cover - older joblib
        pass
    return tuple(errors)


def _execute(
    todo: Sequence[tuple[str, int, int]],
    sdict: dict[str, Any],
    docs: dict[int, dict[str, Any]],
    n_jobs: int,
) -> Iterator[dict[str, Any]]:
    if not todo:
        return
    if n_jobs == 1:
        for p, s, t in todo:
            yield run_one(sdict, docs[s], p, s, t)
        return
    from joblib import Parallel, delayed

    parallel = Parallel(n_jobs=n_jobs, backend="loky", return_as="generator_unordered")
    yield from parallel(delayed(run_one)(sdict, docs[s], p, s, t) for p, s, t in todo)


def write_summary(outcome: ReproductionOutcome) -> None:
    """``summary.json`` and ``summary.csv`` in the output folder."""
    summary = {
        "settings": outcome.settings.to_dict(),
        "table1": [r.to_dict() for r in outcome.table1],
        "table2": outcome.table2,
    }
    (outcome.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    cols = [
        "planner",
        "dataset_size",
        "trials",
        "success_rate",
        "success_ci95_lo",
        "success_ci95_hi",
        "actions_mean",
        "actions_std",
        "hit_action_limit",
        "paper_success_rate",
        "paper_actions_mean",
        "paper_actions_std",
    ]
    with (outcome.out / "summary.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in outcome.table2:
            lo, hi = r["success_ci95"]
            row = {**r, "success_ci95_lo": lo, "success_ci95_hi": hi}
            w.writerow([row[c] for c in cols])


def format_table2(rows: Sequence[dict[str, Any]]) -> str:
    """Plain-text Table II beside the paper's."""
    head = (
        f"{'size':>4}  {'planner':<14} {'n':>3}  {'success [95% CI]':<22} "
        f"{'actions':<13} {'paper':<16}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        lo, hi = r["success_ci95"]
        ps = r["paper_success_rate"]
        paper = (
            f"{100 * ps:.0f}%, {r['paper_actions_mean']:.2f}({r['paper_actions_std']:.2f})"
            if ps is not None
            else "-"
        )
        sr = r["success_rate"]
        succ = f"{100 * sr:5.1f}% [{100 * lo:.0f}, {100 * hi:.0f}]" if r["trials"] else "-"
        acts = f"{r['actions_mean']:.2f}({r['actions_std']:.2f})" if r["trials"] else "-"
        lines.append(
            f"{r['dataset_size']:>4}  {r['planner']:<14} {r['trials']:>3}  {succ:<22} "
            f"{acts:<13} {paper:<16}"
        )
    return "\n".join(lines)
