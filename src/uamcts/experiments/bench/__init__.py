"""``uamcts bench``: the planners' search speed on the pouring task, beside a naive
reference and the ``mcts`` package (``docs/performance.md``).

:mod:`~uamcts.experiments.bench.runner` measures and tabulates,
:mod:`~uamcts.experiments.bench.naive` is the naive reference of the paper's four
planners, :mod:`~uamcts.experiments.bench.package` the ``mcts``-package yardstick and
:mod:`~uamcts.experiments.bench.model_cost` the other models beside the GP; the command
line is :mod:`uamcts.cli.bench`.
"""

from uamcts.experiments.bench.model_cost import (
    bench_model_names,
    compare_models,
    fit_compared_models,
    format_model_rows,
)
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
    "bench_model_names",
    "compare_models",
    "fit_bench_models",
    "fit_compared_models",
    "format_bench",
    "format_model_rows",
    "has_naive_reference",
    "mcts_package_version",
    "naive_tree_arrays",
    "package_search",
    "run_bench",
    "timed_task",
]
