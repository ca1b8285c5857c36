"""The benchmark matrix as a plain-text table: one line per row of
:func:`~uamcts.bench.runner.bench_row`, whatever the axes
(``docs/performance.md``)."""

from __future__ import annotations

from typing import Any

__all__ = ["format_bench"]

PREDICT_NOTE = (
    "; us/row = the model's prediction cost per row (of a batch: a node's expansion; of "
    "1 row: a rollout step), x ref = over the GP's, medians of alternated measurements"
)


def _fmt(x: float | None, spec: str) -> str:
    return "-" if x is None else format(x, spec)


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.1f}%"


def _package_text(s: dict[str, Any]) -> str:
    """The ``mcts`` package of the table's heading: its version, or why it is not there."""
    if s.get("mcts_package"):
        return str(s["mcts_package"])
    return "skipped" if s.get("mcts_package_compared") is False else "not installed"


def format_bench(result: dict[str, Any]) -> str:
    """The benchmark as a plain-text table."""
    s, rows = result["settings"], result["rows"]
    budget = f"{s['iterations']} iterations" if s.get("iterations") else f"{s['seconds']:g} s"
    predict = any(r["predict_s_per_row_batch"] is not None for r in rows)
    head = (
        f"{'size':>4}  {'planner':<14} {'column':<20} {'model':>6} {'all':>6} {'iter/s':>10} "
        f"{'calls/it':>8} {'nodes':>8} {'x ref':>7} {'grow x':>7}"
    )
    if predict:
        batch = f"us/row@{s['model_predict_batch_rows']}"
        head += f" {batch:>10} {'x ref':>6} {'us/row@1':>9} {'x ref':>6}"
    mixing = ""
    if s.get("task") == "mixing":
        mixing = (
            f"; mixing: the mixing-gp (make_mixing_datasets({s['data_seed']})), targets from "
            f"draw_mixing_targets, MCTS-inflated with inflation_signs "
            f"{tuple(s['mixing_inflation_signs'])}"
        )
    lines = [
        f"uamcts bench: {budget} per decision, {len(s['decisions'])} decisions per planner "
        f"and GP in every column, side by side from the same seeds; compiled kernels "
        f"{'on' if s['compiled_kernels'] else 'off'} (numba {s['numba'] or 'not installed'}); "
        f"mcts package {_package_text(s)}{mixing}",
        head,
        "-" * len(head),
    ]
    for r in rows:
        line = (
            f"{r['dataset_size']:>4}  {r['planner']:<14} {r['column']:<20} "
            f"{_pct(r['model_share_growth']):>6} {_pct(r['model_share']):>6} "
            f"{_fmt(r['iterations_per_s'], '.0f'):>10} "
            f"{r['model_calls_per_iteration']:>8.3f} {_fmt(r['tree_size'], '.0f'):>8} "
            f"{_fmt(r['cost_vs_reference'], '.2f'):>7} "
            f"{_fmt(r['growth_cost_vs_reference'], '.2f'):>7}"
        )
        if predict:
            us = {k: None if r[k] is None else 1e6 * r[k] for k in r if k.startswith("predict_s")}
            line += (
                f" {_fmt(us['predict_s_per_row_batch'], '.2f'):>10} "
                f"{_fmt(r['predict_cost_vs_reference_batch'], '.2f'):>6} "
                f"{_fmt(us['predict_s_per_row_single'], '.1f'):>9} "
                f"{_fmt(r['predict_cost_vs_reference_single'], '.2f'):>6}"
            )
        lines.append(line + ("" if r["status"] == "measured" else f"  {r['status']}"))
    for n in result.get("models_not_fitted", ()):
        lines.append(
            f"{n['model']}: not fitted on {n['dataset_size']} points (needs {n['min_rows']} rows)"
        )
    lines.append(
        f"load average {s['load_average_start']} -> {s['load_average_end']} on "
        f"{s['cpu_count']} cores;\n"
        "model = share of the growing iterations (the ones that call the model: their "
        "expansion, simulation and backup) inside Problem.step; all = share of the whole "
        "search time; nodes = tree size per decision; x ref = seconds per iteration over "
        "those of the reference (the planner's uamcts column; our mcts for the mcts "
        "package); grow x = the same for the growing iterations" + (PREDICT_NOTE if predict else "")
    )
    return "\n".join(lines)
