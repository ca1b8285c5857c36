"""``uamcts bench --actions continuous``: the planners with progressive widening beside
the grid, at the same budget (``docs/performance.md``).

For each planner and GP, every benchmark decision is planned twice in a row from the same
seed, once on the grid and once on the continuous action box (the plant's limits), and the
two tallies give the iterations per second of each and their ratio ``slowdown`` (grid rate
/ continuous rate; above 1 the continuous search is slower). The budget is the
benchmark's: its seconds per decision, or its iterations (``--iterations``), which suit
the comparison better because a time budget lets the grid search run for long after its
finite tree has stopped growing. Also per search: model calls per iteration, the model's
share of the growing iterations, and the tree size. Nothing here asserts a speed.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from uamcts.experiments.bench.timed import Tally, timed_search, variant_columns
from uamcts.pouring.task import ACTION_KINDS

__all__ = ["compare_actions", "format_action_rows"]


def _plan(
    model: Any,
    name: str,
    decision: tuple[float, float],
    budget: Mapping[str, Any],
    rng: np.random.Generator,
    actions: str,
) -> tuple[Tally, int]:
    x_ref, level = decision
    counts, info = timed_search(model, name, x_ref, level, rng, actions=actions, **budget)
    tally = Tally()
    tally.add(*counts)
    return tally, info.tree_size


def compare_actions(
    sizes: Sequence[int],
    planners: Sequence[str],
    models: Mapping[int, Any],
    decisions: Sequence[tuple[float, float]],
    budget: Mapping[str, Any],
    seed: Callable[..., np.random.Generator],
    say: Callable[[str], None],
) -> list[dict[str, Any]]:
    """One row per GP size and planner: grid and continuous side by side (see the module).
    ``budget``: ``seconds`` and ``iterations`` of every decision; ``seed(size, i, j)``: the
    generator of decision ``i`` of planner ``j``, the same for both action spaces."""
    rows = []
    for size in sizes:
        for j, name in enumerate(planners):
            tally = {a: Tally() for a in ACTION_KINDS}
            nodes = {a: 0 for a in ACTION_KINDS}
            for i, decision in enumerate(decisions):
                for actions in ACTION_KINDS:
                    say(f"{size}-point GP, decision {i + 1}/{len(decisions)}, {name}, {actions}")
                    t, n = _plan(models[size], name, decision, budget, seed(size, i, j), actions)
                    tally[actions].add(
                        t.iterations, t.seconds, t.model_s, t.model_calls,
                        t.growth_iterations, t.growth_s,
                    )  # fmt: skip
                    nodes[actions] += n
            grid, cont = tally["grid"], tally["continuous"]
            row: dict[str, Any] = {
                "planner": name,
                "dataset_size": size,
                "slowdown": grid.rate / cont.rate if cont.rate > 0 else float("nan"),
            }
            for actions in ACTION_KINDS:
                row.update(variant_columns(actions, tally[actions], nodes[actions], len(decisions)))
            rows.append(row)
    return rows


def format_action_rows(result: dict[str, Any]) -> str:
    """The comparison as a plain-text table."""
    s = result["settings"]
    budget = (
        f"{s['iterations']} iterations" if s.get("iterations") else f"{s['seconds']:g} s"
    ) + " per decision"
    head = (
        f"{'size':>4}  {'planner':<14} {'grid it/s':>10} {'cont it/s':>10} {'slowdown':>8} "
        f"{'calls/it':>8} {'cont':>8} {'model':>6} {'cont':>6} {'nodes':>7} {'cont':>7}"
    )
    lines = [
        f"uamcts bench --actions continuous: {budget}, {len(s['decisions'])} decisions per "
        f"planner and GP, each planned on the grid and on the continuous box from the same "
        f"seed; compiled kernels {'on' if s['compiled_kernels'] else 'off'}",
        head,
        "-" * len(head),
    ]
    for r in result["rows"]:
        lines.append(
            f"{r['dataset_size']:>4}  {r['planner']:<14} {r['grid_iterations_per_s']:>10.0f} "
            f"{r['continuous_iterations_per_s']:>10.0f} {r['slowdown']:>8.2f} "
            f"{r['grid_model_calls_per_iteration']:>8.3f} "
            f"{r['continuous_model_calls_per_iteration']:>8.3f} "
            f"{100 * r['grid_model_share_growth']:>5.1f}% "
            f"{100 * r['continuous_model_share_growth']:>5.1f}% "
            f"{r['grid_tree_size']:>7.0f} {r['continuous_tree_size']:>7.0f}"
        )
    lines.append(
        f"load average {s['load_average_start']} -> {s['load_average_end']} on "
        f"{s['cpu_count']} cores;\nslowdown = grid it/s / continuous it/s; model = share of "
        "the growing iterations inside Problem.step; nodes = tree size per decision"
    )
    return "\n".join(lines)
