"""``uamcts bench``: search speed of the four planners on the pouring task.

For each planner and GP (the 5- and 40-point models of the reproduction, fitted
on the same simulated pours), the benchmark runs a few decisions at the paper's
budget (0.5 s each) and reports

* ``iterations_per_s``: iterations done over search time, summed over the decisions;
* ``model_share``: the part of that time spent inside the model call
  (``Problem.step``: the GP mean and MDE of a batch of transitions);
* ``ratio_vs_naive``: our iterations per second over those of the naive reference
  (:mod:`uamcts.bench_naive`: the same search with node objects and one
  scikit-learn ``predict`` per child and per rollout step), measured in the same
  run on the same decisions, one right after the other;
* ``ratio_vs_mcts_package``: over those of plain UCT from the ``mcts`` package on
  PyPI (``pip install mcts``) driving the same GP through its state interface, or
  ``None`` when that package is not installed.

The machine may be shared and noisy: each ratio compares runs made side by side,
decision by decision, never numbers from different runs. Nothing here asserts a
speed; the numbers are printed.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from uamcts.engine import _kernels
from uamcts.engine.planner import make_planner
from uamcts.engine.registry import get_planner_spec, planner_names

if TYPE_CHECKING:
    from uamcts.models.gp import GPModel
    from uamcts.pouring.task import PouringTask

__all__ = [
    "BenchSettings",
    "add_bench_parser",
    "bench_decisions",
    "bench_main",
    "format_bench",
    "run_bench",
]

_C_UCT = math.sqrt(2.0)


@dataclass(frozen=True)
class BenchSettings:
    """What a benchmark run measures.

    ``targets`` targets ``x_ref`` are those of the reproduction's first trials (seed
    ``seed``); each gives two decisions, from the empty container and from half-way
    to the goal.
    """

    seconds: float = 0.5
    targets: int = 2
    sizes: tuple[int, ...] = (5, 40)
    planners: tuple[str, ...] = field(default_factory=lambda: planner_names(paper=True))
    seed: int = 0
    data_seed: int = 0
    naive: bool = True
    mcts_package: bool = True
    compiled: bool = True

    def __post_init__(self) -> None:
        if not self.seconds > 0:
            raise ValueError(f"seconds must be > 0, got {self.seconds!r}")
        if self.targets < 1:
            raise ValueError(f"targets must be >= 1, got {self.targets!r}")
        for p in self.planners:
            get_planner_spec(p, what="planners")
        if not self.planners or not self.sizes:
            raise ValueError("name at least one planner and one dataset size")


_TIMED: type | None = None


def timed_task(model: Any, x_ref: float) -> PouringTask:
    """The pouring task (default settings, target ``x_ref``) with a stopwatch on its
    model call: ``task.model_s`` seconds inside :meth:`PouringTask.step` over
    ``task.model_calls`` calls. (The pouring package is imported on first use, so
    that building the command line stays quick.)"""
    global _TIMED
    from uamcts.pouring.task import PouringTask, PouringTaskConfig

    if _TIMED is None:

        class TimedPouringTask(PouringTask):
            def __init__(self, model: Any, config: PouringTaskConfig) -> None:
                super().__init__(model, config)
                self.model_s = 0.0
                self.model_calls = 0

            def step(
                self, states: np.ndarray, actions: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray]:
                t0 = time.perf_counter()
                out = super().step(states, actions)
                self.model_s += time.perf_counter() - t0
                self.model_calls += 1
                return out

        _TIMED = TimedPouringTask
    task: PouringTask = _TIMED(model, PouringTaskConfig(x_ref=x_ref))
    return task


def bench_decisions(settings: BenchSettings) -> list[tuple[float, float]]:
    """The decisions ``(x_ref, level)`` every planner is timed on."""
    from uamcts.experiments.reproduce import ReproduceSettings, trial_x_ref

    rs = ReproduceSettings(seed=settings.seed)
    out = []
    for t in range(settings.targets):
        x_ref = trial_x_ref(rs, t)
        out += [(x_ref, 0.0), (x_ref, round(0.5 * (x_ref - rs.tolerance), 2))]
    return out


def fit_bench_models(settings: BenchSettings) -> dict[int, GPModel]:
    """The reproduction's GPs (same data seed, same fit) for the benchmark's sizes."""
    import logging

    from uamcts.experiments.paper import DATASET_SIZES
    from uamcts.experiments.table1 import fit_models
    from uamcts.pouring.data import make_paper_datasets

    logging.getLogger("uamcts").setLevel(logging.ERROR)
    data = make_paper_datasets(settings.data_seed, sizes=tuple(sorted(set(DATASET_SIZES))))
    return fit_models({s: data.train[s] for s in settings.sizes})


@dataclass
class _Tally:
    iterations: int = 0
    seconds: float = 0.0
    model_s: float = 0.0
    model_calls: int = 0
    growth_iterations: int = 0
    growth_s: float = 0.0

    def add(
        self,
        iterations: int,
        seconds: float,
        model_s: float,
        calls: int,
        growth_iterations: int = 0,
        growth_s: float = 0.0,
    ) -> None:
        self.iterations += iterations
        self.seconds += seconds
        self.model_s += model_s
        self.model_calls += calls
        self.growth_iterations += growth_iterations
        self.growth_s += growth_s

    @property
    def rate(self) -> float:
        return self.iterations / self.seconds if self.seconds > 0 else float("nan")

    @property
    def share(self) -> float:
        return self.model_s / self.seconds if self.seconds > 0 else float("nan")

    @property
    def growth_share(self) -> float:
        return self.model_s / self.growth_s if self.growth_s > 0 else float("nan")


def _seed(settings: BenchSettings, *key: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([settings.seed, 7, *key]))


def _ours(model: GPModel, name: str, x_ref: float, level: float, seconds: float, rng: Any) -> tuple:
    task: Any = timed_task(model, x_ref)
    planner = make_planner(name, task, rng=rng, seconds=seconds, c_uct=_C_UCT)
    _, info = planner.plan(np.array([level]))
    return (
        info.iterations,
        info.elapsed_s,
        task.model_s,
        task.model_calls,
        info.growth_iterations,
        info.growth_s,
    )


def _naive(
    model: GPModel, name: str, x_ref: float, level: float, seconds: float, rng: Any
) -> tuple:
    from uamcts.bench_naive import NaivePouringPlanner
    from uamcts.pouring.task import PouringTaskConfig

    planner = NaivePouringPlanner(name, model, PouringTaskConfig(x_ref=x_ref), rng=rng)
    info = planner.plan(level, seconds=seconds)
    return info.iterations, info.elapsed_s, info.model_s, info.model_calls


def mcts_package_version() -> str | None:
    """Version of the ``mcts`` package on PyPI, or ``None`` when it is not installed."""
    try:
        from importlib.metadata import PackageNotFoundError, version

        import mcts  # noqa: F401
    except ImportError:
        return None
    try:
        return version("mcts")
    except PackageNotFoundError:  # pragma: no cover
        return "unknown"


def package_search(
    model: GPModel, x_ref: float, level: float, seconds: float, rng: np.random.Generator
) -> tuple[int, float, float, int]:
    """Plain UCT from the ``mcts`` package on the pouring task for ``seconds``: the
    library a user would otherwise pick, driving the same GP (the task's batched
    ``step``, one transition per call) through the package's state interface, with
    uniformly random rollouts drawn from ``rng``. Returns ``(iterations, seconds,
    model seconds, model calls)``. The package breaks ties with Python's ``random``."""
    import mcts as mcts_pkg

    task: Any = timed_task(model, x_ref)
    actions = task.actions
    names = list(range(actions.shape[0]))

    class State:
        __slots__ = ("k", "level", "terminal", "total")

        def __init__(self, level: float, k: int, terminal: bool, total: float) -> None:
            self.level = level
            self.k = k
            self.terminal = terminal
            self.total = total

        def getPossibleActions(self) -> list[int]:
            return names

        def takeAction(self, a: int) -> State:
            s = np.array([[self.level]])
            u = actions[a : a + 1]
            nxt, _ = task.step(s, u)
            r = float(task.reward(s, u, nxt, self.k)[0])
            t = bool(task.is_terminal(s, u, nxt, self.k)[0])
            return State(float(nxt[0, 0]), self.k + 1, t, self.total + r)

        def isTerminal(self) -> bool:
            return self.terminal

        def getReward(self) -> float:
            return self.total

    def rollout(state: State) -> float:
        while not state.isTerminal():
            state = state.takeAction(names[int(rng.integers(len(names)))])
        return state.getReward()

    class Counting(mcts_pkg.mcts):
        rounds = 0

        def executeRound(self) -> None:
            self.rounds += 1
            super().executeRound()

    # The package's UCT term is C sqrt(2 ln N / n): C = c / sqrt(2) is eq. (3) with c.
    searcher = Counting(
        timeLimit=1000.0 * seconds,
        explorationConstant=_C_UCT / math.sqrt(2.0),
        rolloutPolicy=rollout,
    )
    t0 = time.perf_counter()
    searcher.search(initialState=State(level, 0, False, 0.0))
    elapsed = time.perf_counter() - t0
    return searcher.rounds, elapsed, task.model_s, task.model_calls


def run_bench(
    settings: BenchSettings,
    models: dict[int, GPModel] | None = None,
    progress: Any = None,
) -> dict[str, Any]:
    """Run the benchmark; return ``{"settings": ..., "rows": [...]}`` (see the module)."""
    say = progress or (lambda _m: None)
    previous = _kernels.set_enabled(settings.compiled)
    try:
        models = models if models is not None else fit_bench_models(settings)
        pkg = mcts_package_version() if settings.mcts_package else None
        decisions = bench_decisions(settings)
        load0 = _loadavg()
        ours: dict[tuple[int, str], _Tally] = {}
        naive: dict[tuple[int, str], _Tally] = {}
        package: dict[int, _Tally] = {}
        t_start = time.perf_counter()
        for size in settings.sizes:
            model = models[size]
            for i, (x_ref, level) in enumerate(decisions):
                for j, name in enumerate(settings.planners):
                    say(f"{size}-point GP, decision {i + 1}/{len(decisions)}, {name}")
                    ours.setdefault((size, name), _Tally()).add(
                        *_ours(
                            model, name, x_ref, level, settings.seconds, _seed(settings, size, i, j)
                        )
                    )
                    if settings.naive:
                        naive.setdefault((size, name), _Tally()).add(
                            *_naive(
                                model, name, x_ref, level, settings.seconds,
                                _seed(settings, size, i, j),
                            )
                        )  # fmt: skip
                if pkg is not None:
                    package.setdefault(size, _Tally()).add(
                        *package_search(
                            model, x_ref, level, settings.seconds, _seed(settings, size, i, 99)
                        )
                    )
        rows = []
        for size in settings.sizes:
            for name in settings.planners:
                mine = ours[(size, name)]
                ref = naive.get((size, name))
                lib = package.get(size)
                rows.append(
                    {
                        "planner": name,
                        "dataset_size": size,
                        "iterations_per_s": mine.rate,
                        "model_share": mine.share,
                        "model_share_growth": mine.growth_share,
                        "growth_iterations": mine.growth_iterations,
                        "growth_s": mine.growth_s,
                        "ratio_vs_naive": mine.rate / ref.rate if ref else None,
                        "ratio_vs_mcts_package": mine.rate / lib.rate if lib else None,
                        "iterations": mine.iterations,
                        "model_calls_per_iteration": mine.model_calls / max(mine.iterations, 1),
                        "naive_iterations_per_s": ref.rate if ref else None,
                        "naive_model_share": ref.share if ref else None,
                        "mcts_package_iterations_per_s": lib.rate if lib else None,
                        "mcts_package_model_share": lib.share if lib else None,
                    }
                )
        meta = {
            **asdict(settings),
            "sizes": list(settings.sizes),
            "planners": list(settings.planners),
            "decisions": [[x, lv] for x, lv in decisions],
            "compiled_kernels": _kernels.enabled(),
            "numba": _numba_version(),
            "mcts_package": pkg,
            "python": platform.python_version(),
            "numpy": np.__version__,
            "cpu_count": os.cpu_count(),
            "load_average_start": load0,
            "load_average_end": _loadavg(),
            "wall_s": time.perf_counter() - t_start,
        }
        return {"settings": meta, "rows": rows}
    finally:
        _kernels.set_enabled(previous)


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


def format_bench(result: dict[str, Any]) -> str:
    """The benchmark as a plain-text table."""
    s = result["settings"]
    head = (
        f"{'size':>4}  {'planner':<14} {'iter/s':>10} {'model':>6} {'growth':>6} {'calls/it':>8} "
        f"{'naive it/s':>10} {'x naive':>8} {'mcts pkg it/s':>13} {'x mcts pkg':>10}"
    )
    lines = [
        f"uamcts bench: {s['seconds']:g} s per decision, {len(s['decisions'])} decisions "
        f"per planner and GP; compiled kernels {'on' if s['compiled_kernels'] else 'off'}"
        f" (numba {s['numba'] or 'not installed'}); mcts package "
        f"{s['mcts_package'] or 'not installed'}",
        head,
        "-" * len(head),
    ]
    for r in result["rows"]:
        lines.append(
            f"{r['dataset_size']:>4}  {r['planner']:<14} {r['iterations_per_s']:>10.0f} "
            f"{100 * r['model_share']:>5.1f}% {100 * r['model_share_growth']:>5.1f}% "
            f"{r['model_calls_per_iteration']:>8.3f} "
            f"{_fmt(r['naive_iterations_per_s'], '10.0f'):>10} "
            f"{_fmt(r['ratio_vs_naive'], '8.1f'):>8} "
            f"{_fmt(r['mcts_package_iterations_per_s'], '13.0f'):>13} "
            f"{_fmt(r['ratio_vs_mcts_package'], '10.1f'):>10}"
        )
    lines.append(
        f"load average {s['load_average_start']} -> {s['load_average_end']} "
        f"on {s['cpu_count']} cores; model = share of search time inside Problem.step;\n"
        "growth = share of the expansion, simulation and backup of the iterations that "
        "grew the tree (the ones that call the model) inside Problem.step"
    )
    return "\n".join(lines)


def add_bench_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``bench`` subcommand to an ``argparse`` subparsers object."""
    p = subparsers.add_parser(
        "bench", help="search speed of the four planners against a naive reference"
    )
    _bench_arguments(p)
    p.set_defaults(func=_cmd_bench)
    return p


def _bench_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--seconds", type=float, default=0.5, help="budget per decision (0.5 s)")
    p.add_argument("--targets", type=int, default=2, help="targets; two decisions each (default 2)")
    p.add_argument("--sizes", nargs="+", type=int, default=[5, 40], help="GP sizes")
    p.add_argument(
        "--planners", nargs="+", choices=planner_names(), default=list(planner_names(paper=True))
    )
    p.add_argument("--seed", type=int, default=0, help="seed of targets and planners")
    p.add_argument("--data-seed", type=int, default=0, help="seed of the GP training data")
    p.add_argument("--no-naive", action="store_true", help="skip the naive reference")
    p.add_argument("--no-mcts-package", action="store_true", help="skip the mcts package")
    p.add_argument(
        "--numpy", action="store_true", help="numpy strategies only (no compiled kernels)"
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of the table")
    p.add_argument("--out", help="also write the JSON to this file")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")


def _cmd_bench(args: argparse.Namespace) -> int:
    settings = BenchSettings(
        seconds=args.seconds,
        targets=args.targets,
        sizes=tuple(args.sizes),
        planners=tuple(args.planners),
        seed=args.seed,
        data_seed=args.data_seed,
        naive=not args.no_naive,
        mcts_package=not args.no_mcts_package,
        compiled=not args.numpy,
    )

    def say(msg: str) -> None:
        if not args.quiet:
            print(f"\r{msg:<70}", end="", file=sys.stderr, flush=True)

    result = run_bench(settings, progress=say)
    if not args.quiet:
        print(file=sys.stderr)
    text = json.dumps(result, indent=2)
    if args.out:
        with open(args.out, "w") as fh:
            fh.write(text + "\n")
    print(text if args.json else format_bench(result))
    return 0


def bench_main(argv: Sequence[str] | None = None) -> int:
    """``uamcts bench`` as a function: parse ``argv`` and run."""
    parser = argparse.ArgumentParser(prog="uamcts bench", description=__doc__.splitlines()[0])
    _bench_arguments(parser)
    return _cmd_bench(parser.parse_args(argv))
