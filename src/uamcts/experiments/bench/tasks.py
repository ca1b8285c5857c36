"""``uamcts bench --task mixing``: every planner on the mixing task beside the pouring
task, in one run (``docs/performance.md``, "Mixing task").

For each GP size and planner, benchmark decision ``i`` is planned on the pouring task
(the benchmark's pouring GP and decisions, as ``uamcts bench``) and then on the mixing
task (the ``mixing-gp`` of that size fitted on
:func:`uamcts.mixing.data.make_mixing_datasets` of the data seed; targets drawn with
:func:`uamcts.mixing.episode.draw_mixing_targets`; MCTS-inflated with
``inflation_signs`` :data:`MIXING_INFLATION_SIGNS`) from the same seed, interleaved, so
that both see the same machine load. The rows give the iterations per second of each and
``ratio`` = mixing rate / pouring rate, model calls per iteration, the model's share of
the growing iterations and the tree size per decision. The budget is the benchmark's:
seconds per decision, or an iteration budget. Nothing here asserts a speed.
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from uamcts.experiments.bench.timed import (
    Tally,
    timed_class,
    timed_plan,
    timed_task,
    variant_columns,
)

__all__ = [
    "BENCH_TASKS",
    "MIXING_INFLATION_SIGNS",
    "compare_tasks",
    "fit_mixing_models",
    "format_task_rows",
    "mixing_decisions",
]

#: The tasks ``uamcts bench --task`` times: the pouring task alone (the default table),
#: or the mixing task beside it.
BENCH_TASKS = ("pouring", "mixing")

#: MCTS-inflated's directions on the mixing task in the benchmark: the level pushed up
#: (the paper's conservative choice), the concentration left at the mean.
MIXING_INFLATION_SIGNS = (1, 0)

#: The generators of the mixing targets: independent of the pouring ones.
_TARGET_STREAM = 13


def mixing_decisions(seed: int, targets: int) -> list[tuple[float, float, float, float]]:
    """``targets`` mixing targets ``(x_ref, y_ref)`` drawn with
    :func:`~uamcts.mixing.episode.draw_mixing_targets` (seed ``seed``), two decisions each
    as for pouring: from the empty receiver, and from half-way to the goal level at the
    target concentration. Rows ``(x_ref, y_ref, level, concentration)``."""
    from uamcts.mixing.episode import draw_mixing_targets
    from uamcts.mixing.plant import MixingPlantConfig
    from uamcts.mixing.task import MixingTaskConfig, reachable_concentrations

    plant = MixingPlantConfig()
    tol = MixingTaskConfig.tolerance
    rng = np.random.default_rng(np.random.SeedSequence([seed, _TARGET_STREAM]))
    out = []
    for _ in range(targets):
        x_ref, y_ref = draw_mixing_targets(rng, plant)
        half = round(0.5 * (x_ref - tol), 2)
        lo, hi = reachable_concentrations(plant, half)
        out += [(x_ref, y_ref, 0.0, 0.0), (x_ref, y_ref, half, float(np.clip(y_ref, lo, hi)))]
    return out


def fit_mixing_models(data_seed: int, sizes: Sequence[int]) -> dict[int, Any]:
    """The ``mixing-gp`` of each size, fitted on the nested training sets of
    ``make_mixing_datasets(data_seed)`` (randomness seed ``data_seed``)."""
    from uamcts.mixing.data import make_mixing_datasets
    from uamcts.mixing.model import MIXING_GP_NAME
    from uamcts.models import fit_model

    data = make_mixing_datasets(data_seed)
    logging.getLogger("uamcts").setLevel(logging.ERROR)
    out = {}
    for size in sizes:
        train = data.train[size]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # few-point GP fits warn at their bounds
            out[size] = fit_model(MIXING_GP_NAME, train.features, train.targets, seed=data_seed)
    return out


def _mixing_task(model: Any, x_ref: float, y_ref: float) -> Any:
    from uamcts.mixing.task import MixingTask, MixingTaskConfig

    cfg = MixingTaskConfig(x_ref=x_ref, y_ref=y_ref, inflation_signs=MIXING_INFLATION_SIGNS)
    return timed_class(MixingTask)(model, cfg)


def compare_tasks(
    sizes: Sequence[int],
    planners: Sequence[str],
    pouring_models: Mapping[int, Any],
    mixing_models: Mapping[int, Any],
    decisions: Sequence[tuple[float, float]],
    mixing: Sequence[tuple[float, float, float, float]],
    budget: Mapping[str, Any],
    seed: Callable[..., np.random.Generator],
    say: Callable[[str], None],
) -> list[dict[str, Any]]:
    """One row per GP size and planner: pouring and mixing side by side (see the module).
    ``decisions``: the pouring decisions ``(x_ref, level)``; ``mixing``: as many mixing
    decisions (:func:`mixing_decisions`); ``budget``: ``seconds`` and ``iterations``;
    ``seed(size, i, j)``: the generator of decision ``i`` of planner ``j``, the same for
    both tasks."""
    pairs = list(zip(decisions, mixing, strict=True))
    rows = []
    for size in sizes:
        for j, name in enumerate(planners):
            tally = {t: Tally() for t in BENCH_TASKS}
            nodes = dict.fromkeys(BENCH_TASKS, 0)
            for i, ((x_ref, level), (mx, my, ml, mc)) in enumerate(pairs):
                runs = (
                    (BENCH_TASKS[0], timed_task(pouring_models[size], x_ref), [level]),
                    (BENCH_TASKS[1], _mixing_task(mixing_models[size], mx, my), [ml, mc]),
                )
                for task_name, task, state in runs:
                    say(f"{size}-point GP, decision {i + 1}/{len(decisions)}, {name}, {task_name}")
                    counts, info = timed_plan(task, name, state, seed(size, i, j), **budget)
                    tally[task_name].add(*counts)
                    nodes[task_name] += info.tree_size
            rows.append(_row(name, size, tally, nodes, len(decisions)))
    return rows


def _row(
    name: str, size: int, tally: Mapping[str, Tally], nodes: Mapping[str, int], n: int
) -> dict[str, Any]:
    pour, mix = tally[BENCH_TASKS[0]], tally[BENCH_TASKS[1]]
    row: dict[str, Any] = {
        "planner": name,
        "dataset_size": size,
        "ratio": mix.rate / pour.rate if pour.rate > 0 else float("nan"),
    }
    for task in BENCH_TASKS:
        row.update(variant_columns(task, tally[task], nodes[task], n))
    return row


def format_task_rows(result: dict[str, Any]) -> str:
    """The comparison as a plain-text table."""
    s = result["settings"]
    budget = (
        f"{s['iterations']} iterations" if s.get("iterations") else f"{s['seconds']:g} s"
    ) + " per decision"
    head = (
        f"{'size':>4}  {'planner':<14} {'pour it/s':>10} {'mix it/s':>10} {'ratio':>6} "
        f"{'calls/it':>8} {'mix':>6} {'model':>6} {'mix':>6} {'nodes':>7} {'mix':>7}"
    )
    signs = tuple(s.get("mixing_inflation_signs") or MIXING_INFLATION_SIGNS)
    lines = [
        f"uamcts bench --task mixing: {budget}, {len(s['decisions'])} decisions per planner "
        f"and GP on each task, interleaved, from the same seeds; pouring: the pouring GP; "
        f"mixing: the mixing-gp (make_mixing_datasets({s['data_seed']})), targets from "
        f"draw_mixing_targets, MCTS-inflated with inflation_signs {signs}; compiled kernels "
        f"{'on' if s['compiled_kernels'] else 'off'}",
        head,
        "-" * len(head),
    ]
    for r in result["rows"]:
        lines.append(
            f"{r['dataset_size']:>4}  {r['planner']:<14} {r['pouring_iterations_per_s']:>10.0f} "
            f"{r['mixing_iterations_per_s']:>10.0f} {r['ratio']:>6.2f} "
            f"{r['pouring_model_calls_per_iteration']:>8.3f} "
            f"{r['mixing_model_calls_per_iteration']:>6.3f} "
            f"{100 * r['pouring_model_share_growth']:>5.1f}% "
            f"{100 * r['mixing_model_share_growth']:>5.1f}% "
            f"{r['pouring_tree_size']:>7.0f} {r['mixing_tree_size']:>7.0f}"
        )
    lines.append(
        f"load average {s['load_average_start']} -> {s['load_average_end']} on "
        f"{s['cpu_count']} cores;\nratio = mixing it/s / pouring it/s; model = share of the "
        "growing iterations inside Problem.step; nodes = tree size per decision"
    )
    return "\n".join(lines)
