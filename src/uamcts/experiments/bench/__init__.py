"""``uamcts bench``: the planners' search speed on the pouring task, beside a naive
reference and the ``mcts`` package (``docs/performance.md``).

:mod:`~uamcts.experiments.bench.runner` measures and tabulates,
:mod:`~uamcts.experiments.bench.naive` is the naive reference of the paper's four
planners and :mod:`~uamcts.experiments.bench.package` the ``mcts``-package yardstick; the
command line is :mod:`uamcts.cli.bench`.
"""

from uamcts.experiments.bench.naive import (
    NaiveNode,
    NaivePlanInfo,
    NaivePouringPlanner,
    has_naive_reference,
    naive_tree_arrays,
)
from uamcts.experiments.bench.package import mcts_package_version, package_search
from uamcts.experiments.bench.runner import (
    BenchSettings,
    bench_decisions,
    fit_bench_models,
    format_bench,
    run_bench,
)
from uamcts.experiments.bench.timed import timed_task

__all__ = [
    "BenchSettings",
    "NaiveNode",
    "NaivePlanInfo",
    "NaivePouringPlanner",
    "bench_decisions",
    "fit_bench_models",
    "format_bench",
    "has_naive_reference",
    "mcts_package_version",
    "naive_tree_arrays",
    "package_search",
    "run_bench",
    "timed_task",
]
