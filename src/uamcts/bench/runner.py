"""``uamcts bench``: the planners' search speed as one matrix of planner x GP size x
column, a column being a task, an action space, a model and an implementation.

Every planner plans every benchmark decision in every column, the columns of a decision
one right after the other from the same seed (in reverse order on every other decision),
so that the ratios compare runs made side by side. The first column, our search on the
pouring task on the grid with the GP, is the reference; the others are the choices of
the matrix's axes: ``task`` ``"mixing"`` adds the mixing task
(:mod:`~uamcts.bench.mixing`), ``actions`` ``"continuous"`` progressive
widening on the continuous box, ``models`` other models
(:mod:`~uamcts.bench.model_cost`, which also gives their prediction cost),
``naive`` the naive reference of the paper's planners
(:mod:`~uamcts.bench.naive`) and ``mcts_package`` plain UCT from the ``mcts``
package (:mod:`~uamcts.bench.package`, one per GP and decision, beside our
``mcts``). Each cell is one row of the one row shape (:func:`bench_row`); the table is
:func:`~uamcts.bench.table.format_bench`. What the fields mean and the
numbers measured: ``docs/performance.md``. Nothing here asserts a speed.
"""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from itertools import product
from typing import TYPE_CHECKING, Any

import numpy as np

from uamcts.bench import model_cost
from uamcts.bench.mixing import MIXING_INFLATION_SIGNS, mixing_task
from uamcts.bench.naive import NaivePouringPlanner, has_naive_reference
from uamcts.bench.package import mcts_package_version, package_search
from uamcts.bench.timed import Tally, timed_plan, timed_search, timed_task
from uamcts.engine import _kernels
from uamcts.engine.config import check_budget
from uamcts.engine.registry import get_planner_spec, planner_names
from uamcts.experiments.settings import ReproduceSettings, check_sizes, trial_x_ref
from uamcts.plugins import load_plugins
from uamcts.pouring.problem import ACTION_KINDS, PouringProblemConfig

if TYPE_CHECKING:
    from uamcts.models.gp import GPModel

__all__ = [
    "BENCH_TASKS",
    "BenchSettings",
    "Column",
    "bench_columns",
    "bench_decisions",
    "bench_row",
    "fit_bench_models",
    "run_bench",
]

#: The tasks ``uamcts bench --task`` times: the pouring task alone, or the mixing task
#: beside it.
BENCH_TASKS = ("pouring", "mixing")
#: A column's implementation: our engine, the naive reference, the ``mcts`` package.
OURS, NAIVE, PACKAGE = "uamcts", "naive", "mcts-package"
#: The planner the ``mcts`` package's plain UCT is: its row's planner and reference.
PACKAGE_PLANNER = "mcts"
#: ``status`` of a row: measured; no iteration in the budget (a busy machine: no rate to
#: divide by, so no ratio); a planner the naive reference does not implement.
MEASURED, NO_ITERATION, NO_NAIVE = "measured", "no iteration", "no naive reference"


@dataclass(frozen=True)
class BenchSettings:
    """What a benchmark run measures.

    ``targets`` targets ``x_ref`` are those of the reproduction's first trials (seed
    ``seed``); each gives two decisions, from the empty container and from half-way
    to the goal. ``seconds``: the budget per decision (the paper's); ``iterations``: an
    iteration budget per decision instead. The matrix's axes: ``planners``, ``sizes``
    (the GPs), ``models``: the registered models to plan with beside the GP, on the
    grid (:mod:`~uamcts.bench.model_cost`; the GP alone adds nothing),
    ``actions``: ``"continuous"`` adds the continuous action box (with the GP),
    ``task``: one of :data:`BENCH_TASKS`, ``"mixing"`` adds the mixing task beside the
    pouring task (grid actions and the GP only). ``naive`` and ``mcts_package`` (both
    pouring on the grid with the GP): ``None`` (the default) means on for the pouring
    task on the grid alone and off otherwise; ``True`` with the mixing task is refused.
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

    def budget(self) -> dict[str, Any]:
        """The budget of every decision: ``iterations`` if set, else ``seconds``."""
        if self.iterations is not None:
            return {"iterations": self.iterations, "seconds": None}
        return {"iterations": None, "seconds": self.seconds}


@dataclass(frozen=True)
class Column:
    """One column of the matrix: how a decision is planned."""

    task: str = BENCH_TASKS[0]
    actions: str = "grid"
    model: str = model_cost.REFERENCE_MODEL
    implementation: str = OURS

    @property
    def label(self) -> str:
        """What sets it apart from the reference column (``"uamcts"`` for that one)."""
        if self.task != BENCH_TASKS[0]:
            return self.task
        ref = Column()
        keys = ("actions", "model", "implementation")
        parts = [getattr(self, k) for k in keys if getattr(self, k) != getattr(ref, k)]
        return " ".join(parts) or OURS


def bench_columns(settings: BenchSettings) -> list[Column]:
    """The matrix's columns, the reference first: the models on the pouring task's grid,
    the continuous box (the GP: the other models, the naive reference and the package
    plan on the grid only), the mixing task, the naive reference and the package."""
    from uamcts.mixing.model import MIXING_GP_NAME

    names = (model_cost.REFERENCE_MODEL, *model_cost.compared_names(settings.models))
    out = [Column(model=m) for m in names]
    out += [Column(actions="continuous")] if settings.actions == "continuous" else []
    out += [Column(task="mixing", model=MIXING_GP_NAME)] if settings.task == "mixing" else []
    out += [Column(implementation=NAIVE)] if settings.naive else []
    return out + ([Column(implementation=PACKAGE)] if settings.mcts_package else [])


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
    from uamcts.pouring.model_fit import fit_paper_models

    logging.getLogger("uamcts").setLevel(logging.ERROR)
    return fit_paper_models(settings.data_seed, settings.sizes)[1]


def _seed(settings: BenchSettings, *key: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([settings.seed, 7, *key]))


def run_bench(
    settings: BenchSettings,
    models: dict[int, GPModel] | None = None,
    progress: Callable[[str], None] | None = None,
    *,
    plugins: Sequence[str] = (),
    compared: dict[str, dict[int, Any]] | None = None,
) -> dict[str, Any]:
    """Run the matrix; return ``{"settings": ..., "rows": [...], "models_not_fitted":
    [...]}`` (see the module; ``models_not_fitted`` as
    :func:`~uamcts.bench.model_cost.unfitted_sizes`). ``plugins``: plugin
    modules to import first (:mod:`uamcts.plugins`). ``models``: the GPs by size
    (default: fitted here); ``compared``: the other models by name and size (default:
    fitted here); the mixing GPs are fitted here."""
    from uamcts.bench.mixing import fit_mixing_models, mixing_decisions
    from uamcts.mixing.model import MIXING_GP_NAME

    load_plugins(plugins)
    say = progress or (lambda _m: None)
    previous = _kernels.set_enabled(settings.compiled)
    try:
        gps = models if models is not None else fit_bench_models(settings)
        by_name: dict[str, dict[int, Any]] = {model_cost.REFERENCE_MODEL: dict(gps)}
        if compared is None and model_cost.compared_names(settings.models):
            say("fitting the compared models")
            compared = model_cost.fit_compared_models(
                settings.models, settings.sizes, settings.data_seed
            )
        by_name.update(compared or {})
        decisions = bench_decisions(settings)
        meta = _meta(settings, decisions)
        mixing: list[tuple[float, float, float, float]] = []
        if settings.task == "mixing":
            mixing = mixing_decisions(settings.seed, settings.targets)
            say("fitting the mixing models")
            by_name[MIXING_GP_NAME] = fit_mixing_models(settings.data_seed, settings.sizes)
            meta.update(
                mixing_decisions=[list(m) for m in mixing],
                mixing_inflation_signs=list(MIXING_INFLATION_SIGNS),
            )
        pkg = mcts_package_version() if settings.mcts_package else None
        notes = model_cost.unfitted_sizes(settings.models, settings.sizes)
        columns = [c for c in bench_columns(settings) if c.implementation != PACKAGE or pkg]
        t_start = time.perf_counter()
        tally = _measure(settings, columns, by_name, decisions, mixing, notes, say)
        costs = _predict_costs(settings, by_name, decisions, notes, say, meta)
        rows = []
        for (size, planner, c), t in tally.items():
            ref = planner if planner in settings.planners else settings.planners[0]
            first = c == columns[0]
            naive = c.implementation == NAIVE and not has_naive_reference(planner)
            row = bench_row(
                planner, size, c, t,
                ref=None if first else tally[(size, ref, columns[0])],
                reference=None if first else f"{ref} {columns[0].label}",
                status=NO_NAIVE if naive else None,
                predict=costs.get((c.model, size)) if c.implementation == OURS else None,
            )  # fmt: skip
            rows.append(row)
        rows.sort(
            key=lambda r: (settings.sizes.index(r["dataset_size"]), r["implementation"] == PACKAGE)
        )
        meta.update(
            mcts_package=pkg,
            mcts_package_compared=bool(settings.mcts_package),
            load_average_end=_loadavg(),
            wall_s=time.perf_counter() - t_start,
        )
        return {"settings": meta, "rows": rows, "models_not_fitted": notes}
    finally:
        _kernels.set_enabled(previous)


def _measure(
    settings: BenchSettings,
    columns: list[Column],
    by_name: dict[str, Any],
    decisions: list[tuple[float, float]],
    mixing: list[tuple[float, float, float, float]],
    notes: list[dict[str, Any]],
    say: Callable[[str], None],
) -> dict[tuple[int, str, Column], Tally]:
    """Every planner plans every decision in every column (the package once per GP and
    decision, as :data:`PACKAGE_PLANNER`): the tallies by ``(size, planner, column)``,
    empty for a planner the naive reference does not implement."""
    skip = {(n["model"], n["dataset_size"]) for n in notes}
    budget = settings.budget()
    tally: dict[tuple[int, str, Column], Tally] = {}
    for size, i, (j, name) in product(
        settings.sizes, range(len(decisions)), enumerate(settings.planners)
    ):
        (x_ref, level), seed = decisions[i], (size, i, j)
        for c in columns if i % 2 == 0 else columns[::-1]:
            if (c.model, size) in skip or (c.implementation == PACKAGE and j > 0):
                continue
            model = by_name[c.model][size]
            key = (size, PACKAGE_PLANNER if c.implementation == PACKAGE else name, c)
            t = tally.setdefault(key, Tally())
            if c.implementation == NAIVE and not has_naive_reference(name):
                continue
            say(f"{size}-point GP, decision {i + 1}/{len(decisions)}, {name}, {c.label}")
            if c.implementation == NAIVE:
                planner = NaivePouringPlanner(
                    name, model, PouringProblemConfig(x_ref=x_ref), rng=_seed(settings, *seed)
                )
                info = planner.plan(level, **budget)
                t.add(info.iterations, info.elapsed_s, info.model_s, info.model_calls,
                      nodes=info.n_nodes)  # fmt: skip
            elif c.implementation == PACKAGE:
                t.add(*package_search(model, x_ref, level, _seed(settings, size, i, 99), **budget))
            elif c.task == "mixing":
                mx, my, ml, mc = mixing[i]
                task = mixing_task(model, mx, my)
                t.add(*timed_plan(task, name, [ml, mc], _seed(settings, *seed), **budget))
            else:
                rng = _seed(settings, *seed)
                t.add(*timed_search(model, name, x_ref, level, rng, actions=c.actions, **budget))
    return tally


def _predict_costs(
    settings: BenchSettings,
    by_name: dict[str, Any],
    decisions: list[tuple[float, float]],
    notes: list[dict[str, Any]],
    say: Callable[[str], None],
    meta: dict[str, Any],
) -> dict[tuple[str, int], dict[str, float | None]]:
    """The prediction costs of the compared models and the GP by ``(model, size)``;
    their settings go to ``meta``."""
    names = model_cost.compared_names(settings.models)
    skip = {(n["model"], n["dataset_size"]) for n in notes}
    chunk_s = model_cost.chunk_seconds(settings.seconds)
    out: dict[tuple[str, int], dict[str, float | None]] = {}
    for size in settings.sizes if names else ():
        here = {model_cost.REFERENCE_MODEL: by_name[model_cost.REFERENCE_MODEL][size]}
        here.update({n: by_name[n][size] for n in names if (n, size) not in skip})
        say(f"{size}-point GP beside {', '.join(here)}: predictions")
        probe = timed_task(here[model_cost.REFERENCE_MODEL], decisions[0][0])
        rng = np.random.default_rng(np.random.SeedSequence([settings.seed, 13, size]))
        top = max(x for x, _ in decisions)
        got = model_cost.predict_costs(here, probe.actions, top, probe.config.mde, rng, chunk_s)
        out.update({(n, size): v for n, v in got.items()})
        meta.update(
            model_predict_rounds=model_cost.PREDICT_ROUNDS,
            model_predict_chunk_s=chunk_s,
            model_predict_batch_rows=int(probe.actions.shape[0]),
        )
    return out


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


def _number(x: float) -> float | None:
    """``x``, or ``None`` where nothing was measured (NaN)."""
    return None if x != x else x


def _cost(ref: float, mine: float) -> float | None:
    """Our time per iteration over the reference's: ``ref / mine`` of two rates, ``None``
    unless both are measured and positive (no division by a rate of nothing)."""
    return ref / mine if ref > 0 and mine > 0 else None


def bench_row(
    planner: str,
    size: int,
    column: Column,
    mine: Tally,
    ref: Tally | None = None,
    reference: str | None = None,
    status: str | None = None,
    predict: dict[str, float | None] | None = None,
) -> dict[str, Any]:
    """One cell of the matrix, the one row shape of every benchmark. ``cost_vs_reference``
    (and ``growth_cost_vs_reference``, of the growing iterations): the seconds per
    iteration of this cell over those of its ``reference`` cell, ``None`` for the
    reference cell itself and where either did no iteration. The model share of the
    growing iterations leads; a share or rate of nothing measured is ``None``, not NaN.
    ``predict``: the model's prediction costs, where other models are compared."""
    measured = mine.iterations > 0
    return {
        "planner": planner,
        "dataset_size": size,
        "model_share_growth": _number(mine.growth_share),
        "column": column.label,
        "task": column.task,
        "actions": column.actions,
        "model": column.model,
        "implementation": column.implementation,
        "status": status or (MEASURED if measured else NO_ITERATION),
        "reference": reference,
        "cost_vs_reference": _cost(ref.rate, mine.rate) if ref else None,
        "growth_cost_vs_reference": _cost(ref.growth_rate, mine.growth_rate) if ref else None,
        "iterations_per_s": _number(mine.rate) if measured else None,
        "model_share": _number(mine.share),
        "model_calls_per_iteration": mine.model_calls / max(mine.iterations, 1),
        "tree_size": mine.nodes / mine.searches if mine.searches else None,
        "iterations": mine.iterations,
        "seconds": mine.seconds,
        "growth_iterations": mine.growth_iterations,
        "growth_s": mine.growth_s,
        **{k: (predict or {}).get(k) for k in model_cost.PREDICT_FIELDS},
    }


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
