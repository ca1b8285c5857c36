"""The paper's closed-loop experiment (Sec. VI): planners x models x trials.

:func:`run_reproduction` fits the GPs (Table I), then runs one episode per (planner,
dataset size, trial) on an execution backend, appending each finished episode to the
folder's ``results.jsonl`` at once; a run can be stopped and resumed, or extended with
more trials, and its results do not depend on the number of jobs or the order. What the
runs show: ``docs/results.md``; the settings and seeds: ``docs/defaults.md``.

The parts live in their own modules (settings and seeds, worker, results store,
statistics, progress line, backend); this module re-exports their public names.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from uamcts.engine.registry import get_planner_spec
from uamcts.experiments.backend import (
    DEFAULT_JOBS,
    Backend,
    WorkerDiedError,
    backend_capacity,
    describe_workers,
    execute,
)
from uamcts.experiments.outcome import ReproductionOutcome
from uamcts.experiments.progress import Progress
from uamcts.experiments.report import write_report
from uamcts.experiments.settings import (
    MEASURES,
    ReproduceSettings,
    SettingsMismatchError,
    planner_seed,
    trial_plant_seed,
    trial_x_ref,
)
from uamcts.experiments.stats import (
    counted_episodes,
    format_table2,
    summarize,
    wilson_interval,
    write_summary,
)
from uamcts.experiments.store import (
    RESULTS,
    SETTINGS,
    FolderLockedError,
    OutputFolderError,
    ResultsWriter,
    load_results,
)
from uamcts.experiments.worker import run_one
from uamcts.models.fileformat import write_document
from uamcts.plugins import load_plugins, record_plugins
from uamcts.study.tasks import get_task

__all__ = [
    "MEASURES",
    "RESULTS",
    "SETTINGS",
    "FolderLockedError",
    "OutputFolderError",
    "Progress",
    "ReproduceSettings",
    "ReproductionOutcome",
    "SettingsMismatchError",
    "effective_jobs",
    "format_table2",
    "load_results",
    "planner_seed",
    "run_one",
    "run_reproduction",
    "summarize",
    "trial_plant_seed",
    "trial_x_ref",
    "wilson_interval",
    "write_summary",
]


#: Most worker processes per core of an iteration-budget run (more only add memory).
JOBS_PER_CORE = 4


@contextlib.contextmanager
def _sigterm_interrupts() -> Iterator[None]:
    """Within the block, SIGTERM interrupts like Ctrl-C (the run stops its workers and
    says how many episodes it recorded); outside the main thread, nothing changes."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def _closing(results: Iterator[Any]) -> Iterator[None]:
    """Close the backend's generator on the way out, also when the interruption hits the
    driver outside it (while it appends a record): the backend then stops its workers."""
    try:
        yield
    finally:
        close = getattr(results, "close", None)
        if callable(close):
            close()


def effective_jobs(
    jobs: int,
    settings: ReproduceSettings,
    tasks: int | None = None,
    *,
    capacity: tuple[int, str] | None = None,
) -> tuple[int, str | None]:
    """The number of worker processes and, if it differs from ``jobs``, why. ``-1`` means
    all cores. A time-budgeted run gets at most one worker per core, because equal time
    budgets need equal cores; an iteration-budget run at most :data:`JOBS_PER_CORE` per
    core; no run more than it has ``tasks``. ``capacity``: the backend's cores and their
    name in a message (:func:`~uamcts.experiments.backend.backend_capacity`; default
    this machine's)."""
    cores, where = capacity or (os.cpu_count() or 1, "")
    where = where or f"this machine's {cores} cores"
    if isinstance(jobs, bool) or not isinstance(jobs, int) or (jobs < 1 and jobs != -1):
        raise ValueError(f"jobs must be -1 (all cores) or an integer >= 1, got {jobs!r}")
    if jobs == -1:
        jobs = cores
    why = None
    cap = cores if settings.seconds is not None else JOBS_PER_CORE * cores
    if jobs > cap:
        why = f"--jobs {jobs} asked for more workers than {where} can use; " + (
            f"a time-budgeted run uses {cap} so that every planner gets a whole core per decision"
            if settings.seconds is not None
            else f"this run uses {cap} ({JOBS_PER_CORE} per core)"
        )
        jobs = cap
    if tasks is not None and 0 < tasks < jobs:
        jobs = tasks  # idle workers would only cost memory; not worth a message
    return jobs, why


def _calibrated_docs(
    study: Any,
    settings: ReproduceSettings,
    data: Any,
    models: Mapping[int, Any],
    todo: Sequence[tuple[str, int, int]],
    out: Path,
    say: Callable[[str], None],
) -> tuple[frozenset[str], dict[int, Any]]:
    """The planners of ``todo`` that plan on a calibrated predictive distribution
    (``PlannerSpec.calibrated``), and the calibrated models' documents by size if the
    task can calibrate them (``study.calibrate``), written to ``models/`` beside the
    models. A size without one runs those planners on its model's own variance."""
    need = frozenset(p for p, _, _ in todo if get_planner_spec(p).calibrated)
    calibrate = getattr(study, "calibrate", None)
    if not need or not models:
        return need, {}
    names = ", ".join(sorted(need))
    fitted = calibrate(settings, data, models) if calibrate is not None else {}
    if not fitted:
        say(f"{names}: the models cannot be calibrated here; planning on their own variances")
        return need, {}
    say(f"calibrated the models for {names} (leave-one-out refits)")
    docs = {}
    for size, model in fitted.items():
        docs[size] = model.to_dict()
        write_document(
            out / "models" / f"{settings.fitted_model}_{size}_calibrated.json", docs[size]
        )
    return need, docs


def run_reproduction(
    settings: ReproduceSettings,
    out: str | Path,
    *,
    jobs: int = DEFAULT_JOBS,
    progress: bool = True,
    report: bool = True,
    on_message: Callable[[str], None] | None = None,
    plugins: Sequence[str] = (),
    backend: Backend | None = None,
) -> ReproductionOutcome:
    """Run (or resume) the reproduction into folder ``out``; see the module docstring.

    ``plugins``: plugin modules (:mod:`uamcts.plugins`) every worker imports before it
    builds a planner, those that registered a planner of ``settings``; not part of the
    settings. ``backend``: where the episodes run (default: this machine, ``jobs``
    processes). The folder is checked before anything is written, and locked against
    a second writer for the whole run (:mod:`uamcts.experiments.store`).
    """
    say = on_message or (lambda m: print(m, file=sys.stderr))
    plugins = tuple(plugins)
    load_plugins(plugins)
    n_jobs, msg = effective_jobs(
        jobs,
        settings,
        settings.trials * len(settings.sizes) * len(settings.planners),
        capacity=backend_capacity(backend),
    )
    messages = []
    sid = settings.identity_hash()
    study = get_task(settings.task).study()
    study.check(settings)
    with ResultsWriter(Path(out), settings, say) as store:
        record_plugins(store.out, plugins)
        if msg:
            say(msg)
            messages.append(msg)
        if progress:  # the first line at once: fitting can take a while
            sizes = ", ".join(str(n) for n in settings.sizes)
            say(f"fitting the {settings.fitted_model} models ({sizes} points; Table I)")
        # Table I: the task's data, models and their test MSE.
        data, models = study.fit(settings)
        study.save_datasets(data, store.out / "data")
        if models:
            (store.out / "models").mkdir(exist_ok=True)
        docs = {}
        for size, model in models.items():
            docs[size] = model.to_dict()
            write_document(
                store.out / "models" / f"{settings.fitted_model}_{size}.json", docs[size]
            )
        t1 = study.table1(models, data)

        have = {(r["planner"], int(r["dataset_size"]), int(r["trial"])) for r in store.records}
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
            say(f"resuming: {skipped} episodes already in {store.path}, {len(todo)} to run")
        workers = describe_workers(backend, n_jobs)
        if todo and getattr(backend, "starts_local_ray", False):
            say(f"starting a local Ray for this run (no --address): {workers}")
        elif todo and progress:
            say(f"running {len(todo)} episodes on {workers}")
        bar = Progress(total, skipped, pending=[(p, s) for p, s, _ in todo]) if progress else None
        interrupted = ""  # why the run stopped early
        need, calibrated = _calibrated_docs(study, settings, data, models, todo, store.out, say)
        sdict = settings.to_dict()
        mine = {p: calibrated if p in need else docs for p in settings.planners}
        tasks = [(sdict, mine[p].get(s, docs.get(s, {})), p, s, t, plugins) for p, s, t in todo]
        results = execute(tasks, run_one, n_jobs, backend=backend)
        try:
            with _sigterm_interrupts(), _closing(results):
                for rec in results:
                    store.append(rec)
                    if bar is not None:
                        note = f"{rec['planner']} {rec['dataset_size']}pt #{rec['trial']}"
                        key = (rec["planner"], rec["dataset_size"])
                        bar.update(1, note, key=key, cost=rec.get("wall_s"))
        except KeyboardInterrupt:
            interrupted = "\ninterrupted: "
        except WorkerDiedError as exc:
            interrupted = f"\na worker process died ({exc}); "
        on_file = load_results(store.path, sid, settings.task)
        ran = len(on_file) - len(store.records)  # exact, however the loop ended
        if interrupted:
            say(
                f"{interrupted}{ran} episodes recorded in {store.path}; "
                "run the same command again to resume"
            )
        records, beyond = counted_episodes(on_file, settings.trials)
        outcome = ReproductionOutcome(
            store.out,
            settings,
            t1,
            summarize(records, settings.planners, settings.sizes, study.paper_table2),
            ran,
            skipped,
            bool(interrupted),
            n_jobs,
            messages,
            records,
            beyond,
            workers,
        )
        write_summary(outcome)
        if report:
            write_report(outcome, models)
    return outcome
