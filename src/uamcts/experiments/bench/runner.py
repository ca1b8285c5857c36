"""``uamcts bench``: the planners' search speed on the pouring task, and its table.

For each planner and GP it plans a few decisions at the paper's budget and reports the
model's share of the growing iterations (``model_share_growth``, the headline share),
of the whole search (``model_share``), the iterations per second, and the ratios to the
naive reference (:mod:`uamcts.experiments.bench.naive`, for the planners it implements)
and to the ``mcts`` package (:mod:`uamcts.experiments.bench.package`), each measured
side by side on the same decisions. With other models named (``models``), it adds their
prediction cost and UA-MCTS-1 rate beside the GP's
(:mod:`uamcts.experiments.bench.model_cost`). With continuous actions it compares each
planner with widening to the grid instead (:mod:`uamcts.experiments.bench.widening`);
with the task ``"mixing"``, each planner on the mixing task beside the pouring task
(:mod:`uamcts.experiments.bench.tasks`).
What the fields mean and the numbers measured: ``docs/performance.md``. Nothing here
asserts a speed.
"""

from __future__ import annotations

import math
import os
import platform
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from uamcts.engine import _kernels
from uamcts.engine.config import check_budget
from uamcts.engine.registry import get_planner_spec, planner_names
from uamcts.experiments.bench import model_cost
from uamcts.experiments.bench.naive import has_naive_reference
from uamcts.experiments.bench.package import mcts_package_version, package_search
from uamcts.experiments.bench.tasks import BENCH_TASKS, MIXING_INFLATION_SIGNS
from uamcts.experiments.bench.timed import Tally, timed_search
from uamcts.experiments.settings import ReproduceSettings, check_sizes, trial_x_ref
from uamcts.plugins import load_plugins
from uamcts.pouring.task import ACTION_KINDS

if TYPE_CHECKING:
    from uamcts.models.gp import GPModel

__all__ = ["BenchSettings", "bench_decisions", "fit_bench_models", "format_bench", "run_bench"]

#: ``naive`` of a row: the reference ran, was not asked for, or has no such planner.
NAIVE_MEASURED, NAIVE_SKIPPED, NO_NAIVE = "measured", "skipped", "no naive reference"
#: ``naive`` or ``mcts_package_status`` of a row whose comparison ran but did not finish
#: one iteration in its budget (a busy machine): no rate to divide by, so no ratio.
NO_ITERATION = "no iteration"


@dataclass(frozen=True)
class BenchSettings:
    """What a benchmark run measures.

    ``targets`` targets ``x_ref`` are those of the reproduction's first trials (seed
    ``seed``); each gives two decisions, from the empty container and from half-way
    to the goal. ``seconds``: the budget per decision (the paper's). ``models``: the
    registered models to compare with the GP (:mod:`~uamcts.experiments.bench.model_cost`;
    the GP alone adds nothing). ``iterations``: an iteration budget per decision instead
    of ``seconds``. ``actions``: ``"continuous"`` compares every planner with progressive
    widening to the grid, side by side (no naive reference, package or other models: they
    plan on the grid only). ``task``: one of :data:`BENCH_TASKS`; ``"mixing"`` times
    every planner on the mixing task beside the pouring task, side by side (grid actions
    and the GP only; an iteration budget is allowed). ``naive`` and ``mcts_package``
    (both pouring-only): ``None`` (the default) means on for the pouring table and off
    for the others; ``True`` with the mixing task is refused.
    """

    seconds: float = 0.5
    targets: int = 2
    sizes: tuple[int, ...] = (5, 40)
    planners: tuple[str, ...] = field(default_factory=lambda: planner_names(paper=True))
    seed: int = 0
    data_seed: int = 0
    naive: bool | None = None
    mcts_package: bool | None = None
    compiled: bool = True
    models: tuple[str, ...] = (model_cost.REFERENCE_MODEL,)
    iterations: int | None = None
    actions: str = "grid"
    task: str = BENCH_TASKS[0]

    def __post_init__(self) -> None:
        if not self.seconds > 0:
            raise ValueError(f"seconds must be > 0, got {self.seconds!r}")
        if self.task not in BENCH_TASKS:
            raise ValueError(f"task must be one of {', '.join(BENCH_TASKS)}; got {self.task!r}")
        pouring = self.task == BENCH_TASKS[0]
        check_budget(self.iterations, None if self.iterations else self.seconds)
        if self.iterations is not None and self.actions == "grid" and pouring:
            raise ValueError(
                "iterations: an iteration budget is for actions 'continuous' or task "
                "'mixing' (the grid benchmark's naive reference and mcts package run on "
                "time budgets)"
            )
        if self.actions not in ACTION_KINDS:
            raise ValueError(
                f"actions must be one of {', '.join(ACTION_KINDS)}; got {self.actions!r}"
            )
        if not pouring and self.actions != "grid":
            raise ValueError(f"actions must be 'grid' with task {self.task!r} (its action table)")
        for flag in ("naive", "mcts_package"):
            value = getattr(self, flag)
            if value is None:
                object.__setattr__(self, flag, pouring and self.actions == "grid")
            elif value and not pouring:
                raise ValueError(
                    f"{flag} must be off with task {self.task!r}: the "
                    f"{flag.replace('_', ' ')} comparison plans the pouring task only"
                )
        if self.targets < 1:
            raise ValueError(f"targets must be >= 1, got {self.targets!r}")
        for p in self.planners:
            get_planner_spec(p, what="planners")
        if not self.planners or not self.sizes:
            raise ValueError("name at least one planner and one dataset size")
        check_sizes(self.sizes)
        model_cost.check_bench_models(self.models)
        if not pouring and model_cost.compared_names(self.models):
            raise ValueError(
                f"models must be {model_cost.REFERENCE_MODEL!r} alone with task "
                f"{self.task!r} (it times the GP only); got {', '.join(self.models)}"
            )


def bench_decisions(settings: BenchSettings) -> list[tuple[float, float]]:
    """The decisions ``(x_ref, level)`` every planner is timed on."""
    rs = ReproduceSettings(seed=settings.seed)
    out = []
    for t in range(settings.targets):
        x_ref = trial_x_ref(rs, t)
        out += [(x_ref, 0.0), (x_ref, round(0.5 * (x_ref - rs.tolerance), 2))]
    return out


def fit_bench_models(settings: BenchSettings) -> dict[int, GPModel]:
    """The reproduction's GPs (same data seed, same fit) for the benchmark's sizes."""
    import logging

    # imported on first use, so that building the command line stays quick
    from uamcts.experiments.table1 import fit_paper_models

    logging.getLogger("uamcts").setLevel(logging.ERROR)
    return fit_paper_models(settings.data_seed, settings.sizes)[1]


_Tally = Tally


def _seed(settings: BenchSettings, *key: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([settings.seed, 7, *key]))


def budget(settings: BenchSettings) -> dict[str, Any]:
    """The budget of every decision: ``iterations`` if set, else ``seconds``."""
    if settings.iterations is not None:
        return {"iterations": settings.iterations, "seconds": None}
    return {"iterations": None, "seconds": settings.seconds}


def _ours(model: GPModel, name: str, x_ref: float, level: float, seconds: float, rng: Any) -> tuple:
    return timed_search(model, name, x_ref, level, rng, seconds=seconds)[0]


def _naive(
    model: GPModel, name: str, x_ref: float, level: float, seconds: float, rng: Any
) -> tuple:
    from uamcts.experiments.bench.naive import NaivePouringPlanner
    from uamcts.pouring.task import PouringTaskConfig

    planner = NaivePouringPlanner(name, model, PouringTaskConfig(x_ref=x_ref), rng=rng)
    info = planner.plan(level, seconds=seconds)
    return info.iterations, info.elapsed_s, info.model_s, info.model_calls


def run_bench(
    settings: BenchSettings,
    models: dict[int, GPModel] | None = None,
    progress: Any = None,
    *,
    plugins: Sequence[str] = (),
    compared: dict[str, dict[int, Any]] | None = None,
) -> dict[str, Any]:
    """Run the benchmark; return ``{"settings": ..., "rows": [...]}`` (see the module).

    A planner without a naive reference (one from a plugin) gets ``ratio_vs_naive``
    ``None`` and ``naive`` ``"no naive reference"``. ``plugins``: plugin modules to
    import first (:mod:`uamcts.plugins`). ``models``: the GPs by size (default: fitted
    here). If ``settings.models`` names models besides the GP, the result also has
    ``"model_rows"`` and ``"models_not_fitted"``
    (:func:`~uamcts.experiments.bench.model_cost.compare_models`; ``compared``: those
    models by name and size, default fitted here)."""
    load_plugins(plugins)
    say = progress or (lambda _m: None)
    previous = _kernels.set_enabled(settings.compiled)
    try:
        models = models if models is not None else fit_bench_models(settings)
        if settings.actions == "continuous":
            return _run_actions(settings, models, say)
        if settings.task != BENCH_TASKS[0]:
            return _run_tasks(settings, models, say)
        if compared is None and model_cost.compared_names(settings.models):
            say("fitting the compared models")
            compared = model_cost.fit_compared_models(
                settings.models, settings.sizes, settings.data_seed
            )
        pkg = mcts_package_version() if settings.mcts_package else None
        decisions = bench_decisions(settings)
        meta = _meta(settings, decisions)
        ours: dict[tuple[int, str], _Tally] = {}
        naive: dict[tuple[int, str], _Tally] = {}
        package: dict[int, _Tally] = {}
        t_start = time.perf_counter()
        for size in settings.sizes:
            model = models[size]
            for i, (x_ref, level) in enumerate(decisions):
                for j, name in enumerate(settings.planners):
                    say(f"{size}-point GP, decision {i + 1}/{len(decisions)}, {name}")
                    args = (model, name, x_ref, level, settings.seconds)
                    ours.setdefault((size, name), _Tally()).add(
                        *_ours(*args, _seed(settings, size, i, j))
                    )
                    if settings.naive and has_naive_reference(name):
                        naive.setdefault((size, name), _Tally()).add(
                            *_naive(*args, _seed(settings, size, i, j))
                        )
                if pkg is not None:
                    package.setdefault(size, _Tally()).add(
                        *package_search(
                            model, x_ref, level, settings.seconds, _seed(settings, size, i, 99)
                        )
                    )
        rows = [
            _row(settings, name, size, ours[(size, name)], naive, package.get(size))
            for size in settings.sizes
            for name in settings.planners
        ]
        extra: dict[str, Any] = {}
        if model_cost.compared_names(settings.models):
            model_rows, not_fitted = model_cost.compare_models(
                settings, models, decisions, compared, say
            )
            extra = {"model_rows": model_rows, "models_not_fitted": not_fitted}
        meta.update(
            mcts_package=pkg,
            mcts_package_compared=bool(settings.mcts_package),
            load_average_end=_loadavg(),
            wall_s=time.perf_counter() - t_start,
        )
        if extra:
            meta["model_predict_rounds"] = model_cost.PREDICT_ROUNDS
            meta["model_predict_chunk_s"] = model_cost.chunk_seconds(settings.seconds)
        return {"settings": meta, "rows": rows, **extra}
    finally:
        _kernels.set_enabled(previous)


def _meta(settings: BenchSettings, decisions: list[tuple[float, float]]) -> dict[str, Any]:
    """The settings and the machine of a run (its load average at the start)."""
    return {
        **asdict(settings),
        "sizes": list(settings.sizes),
        "planners": list(settings.planners),
        "models": list(settings.models),
        "decisions": [[x, lv] for x, lv in decisions],
        "compiled_kernels": _kernels.enabled(),
        "numba": _numba_version(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "cpu_count": os.cpu_count(),
        "load_average_start": _loadavg(),
    }


def _run_actions(settings: BenchSettings, models: dict[int, GPModel], say: Any) -> dict[str, Any]:
    """``--actions continuous``: every planner with widening beside the grid."""
    from uamcts.experiments.bench.widening import compare_actions

    decisions = bench_decisions(settings)
    meta = _meta(settings, decisions)
    t_start = time.perf_counter()
    rows = compare_actions(
        settings.sizes,
        settings.planners,
        models,
        decisions,
        budget(settings),
        lambda *key: _seed(settings, *key),
        say,
    )
    meta.update(load_average_end=_loadavg(), wall_s=time.perf_counter() - t_start)
    return {"settings": meta, "rows": rows}


def _run_tasks(settings: BenchSettings, models: dict[int, GPModel], say: Any) -> dict[str, Any]:
    """``--task mixing``: every planner on the mixing task beside the pouring task."""
    from uamcts.experiments.bench.tasks import compare_tasks, fit_mixing_models, mixing_decisions

    decisions = bench_decisions(settings)
    mixing = mixing_decisions(settings.seed, settings.targets)
    say("fitting the mixing models")
    mixing_models = fit_mixing_models(settings.data_seed, settings.sizes)
    meta = _meta(settings, decisions)
    meta.update(
        mixing_decisions=[list(m) for m in mixing],
        mixing_inflation_signs=list(MIXING_INFLATION_SIGNS),
    )
    t_start = time.perf_counter()
    rows = compare_tasks(
        settings.sizes,
        settings.planners,
        models,
        mixing_models,
        decisions,
        mixing,
        budget(settings),
        lambda *key: _seed(settings, *key),
        say,
    )
    meta.update(load_average_end=_loadavg(), wall_s=time.perf_counter() - t_start)
    return {"settings": meta, "rows": rows}


def _row(
    settings: BenchSettings,
    name: str,
    size: int,
    mine: _Tally,
    naive: dict[tuple[int, str], _Tally],
    lib: _Tally | None,
) -> dict[str, Any]:
    """One row of the table; the model share of the growing iterations leads. A
    comparison that did no iteration in its budget has no ratio (``None``) and says
    :data:`NO_ITERATION`; a share or rate of nothing measured is ``None``, not NaN."""
    ref = naive.get((size, name))
    if ref is not None:
        status = NAIVE_MEASURED if ref.iterations > 0 else NO_ITERATION
    else:
        status = NAIVE_SKIPPED if not settings.naive else NO_NAIVE
    if lib is None:
        lib_status = NAIVE_SKIPPED
    else:
        lib_status = NAIVE_MEASURED if lib.iterations > 0 else NO_ITERATION
    return {
        "planner": name,
        "dataset_size": size,
        "model_share_growth": _number(mine.growth_share),
        "model_share": _number(mine.share),
        "iterations_per_s": _number(mine.rate),
        "ratio_vs_naive": _ratio(mine, ref),
        "ratio_vs_mcts_package": _ratio(mine, lib),
        "naive": status,
        "mcts_package_status": lib_status,
        "growth_iterations": mine.growth_iterations,
        "growth_s": mine.growth_s,
        "iterations": mine.iterations,
        "model_calls_per_iteration": mine.model_calls / max(mine.iterations, 1),
        "naive_iterations_per_s": _number(ref.rate) if ref else None,
        "naive_model_share": _number(ref.share) if ref else None,
        "mcts_package_iterations_per_s": _number(lib.rate) if lib else None,
        "mcts_package_model_share": _number(lib.share) if lib else None,
    }


def _number(x: float) -> float | None:
    """``x``, or ``None`` where nothing was measured (NaN)."""
    return None if math.isnan(x) else x


def _ratio(mine: _Tally, other: _Tally | None) -> float | None:
    """Our rate over ``other``'s; ``None`` if ``other`` did not run or did no iteration."""
    if other is None or not other.iterations > 0 or not other.rate > 0:
        return None
    return _number(mine.rate / other.rate)


def _loadavg() -> list[float] | None:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:  # pragma: no cover
        return None


def _numba_version() -> str | None:
    if not _kernels.HAVE_NUMBA:
        return None
    import numba

    return str(numba.__version__)


def _fmt(x: float | None, spec: str) -> str:
    return "-" if x is None else format(x, spec)


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.1f}%"


def _package_text(s: dict[str, Any]) -> str:
    """The ``mcts`` package of the table's heading: its version, or why it is not there."""
    if s.get("mcts_package"):
        return str(s["mcts_package"])
    if s.get("mcts_package_compared") is False:
        return "skipped"
    return "not installed"


def format_bench(result: dict[str, Any]) -> str:
    """The benchmark as a plain-text table."""
    s = result["settings"]
    if s.get("actions") == "continuous":
        from uamcts.experiments.bench.widening import format_action_rows

        return format_action_rows(result)
    if s.get("task", BENCH_TASKS[0]) != BENCH_TASKS[0]:
        from uamcts.experiments.bench.tasks import format_task_rows

        return format_task_rows(result)
    head = (
        f"{'size':>4}  {'planner':<14} {'model':>6} {'all':>6} {'iter/s':>10} {'calls/it':>8} "
        f"{'naive it/s':>10} {'x naive':>8} {'mcts pkg it/s':>13} {'x mcts pkg':>10}"
    )
    lines = [
        f"uamcts bench: {s['seconds']:g} s per decision, {len(s['decisions'])} decisions "
        f"per planner and GP; compiled kernels {'on' if s['compiled_kernels'] else 'off'}"
        f" (numba {s['numba'] or 'not installed'}); mcts package {_package_text(s)}",
        head,
        "-" * len(head),
    ]
    for r in result["rows"]:
        if r.get("naive") in (NO_NAIVE, NO_ITERATION):
            naive = f"{r['naive']:>19}"
        else:
            naive = (
                f"{_fmt(r['naive_iterations_per_s'], '10.0f'):>10} "
                f"{_fmt(r['ratio_vs_naive'], '8.1f'):>8}"
            )
        if r.get("mcts_package_status") == NO_ITERATION:
            package = f"{NO_ITERATION:>24}"
        else:
            package = (
                f"{_fmt(r['mcts_package_iterations_per_s'], '13.0f'):>13} "
                f"{_fmt(r['ratio_vs_mcts_package'], '10.1f'):>10}"
            )
        lines.append(
            f"{r['dataset_size']:>4}  {r['planner']:<14} {_pct(r['model_share_growth']):>6} "
            f"{_pct(r['model_share']):>6} {_fmt(r['iterations_per_s'], '10.0f'):>10} "
            f"{r['model_calls_per_iteration']:>8.3f} {naive} {package}"
        )
    lines.append(
        f"load average {s['load_average_start']} -> {s['load_average_end']} "
        f"on {s['cpu_count']} cores;\n"
        "model = share of the growing iterations (the ones that call the model: their "
        "expansion, simulation and backup) inside Problem.step; all = share of the whole "
        "search time"
    )
    if "model_rows" in result:
        lines.append(
            model_cost.format_model_rows(result["model_rows"], result["models_not_fitted"])
        )
    return "\n".join(lines)
