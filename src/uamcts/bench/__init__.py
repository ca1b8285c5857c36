"""``uamcts bench``: the planners' search speed as one matrix of planner x GP size x
column (task, action space, model, implementation), beside a naive reference and the
``mcts`` package (``docs/performance.md``).

:mod:`~uamcts.bench.runner` measures the matrix, one row shape for every
cell, and :mod:`~uamcts.bench.table` prints it;
:mod:`~uamcts.bench.naive` is the naive reference of the paper's four
planners, :mod:`~uamcts.bench.package` the ``mcts``-package yardstick,
:mod:`~uamcts.bench.model_cost` the other models beside the GP,
:mod:`~uamcts.bench.mixing` the mixing task's decisions and models and
:mod:`~uamcts.bench.timed` the stopwatch on a problem's model call; the
command line is :mod:`uamcts.cli.bench`.
"""

from uamcts.bench.model_cost import bench_model_names, fit_compared_models
from uamcts.bench.naive import (
    NaiveNode,
    NaivePlanInfo,
    NaivePouringPlanner,
    has_naive_reference,
    naive_tree_arrays,
)
from uamcts.bench.package import mcts_package_version, package_search
from uamcts.bench.runner import (
    BenchSettings,
    bench_decisions,
    fit_bench_models,
    run_bench,
)
from uamcts.bench.table import format_bench
from uamcts.bench.timed import timed_task

__all__ = [
    "BenchSettings",
    "NaiveNode",
    "NaivePlanInfo",
    "NaivePouringPlanner",
    "bench_decisions",
    "bench_model_names",
    "fit_bench_models",
    "fit_compared_models",
    "format_bench",
    "has_naive_reference",
    "mcts_package_version",
    "naive_tree_arrays",
    "package_search",
    "run_bench",
    "timed_task",
]
