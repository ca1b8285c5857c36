"""The reproduction report: ``report.md`` with the task's Table I, Table II (beside the
paper's where the paper has numbers, and paired against MCTS) and the task's figures (for
pouring the paper's Figs. 3 and 4). How to read them: ``docs/results.md``.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from uamcts._params import applies, command_words, declarations
from uamcts.engine.config import PlannerConfig
from uamcts.engine.registry import get_planner_spec, planner_names
from uamcts.environment import report_lines
from uamcts.experiments.analysis import format_paired
from uamcts.experiments.settings import ReproduceSettings
from uamcts.study.tasks import get_task

if TYPE_CHECKING:
    from uamcts.experiments.outcome import ReproductionOutcome

__all__ = ["applicable_settings", "command_line", "format_settings", "write_report"]


def command_line(settings: ReproduceSettings) -> str:
    """The ``uamcts reproduce`` command that produces these settings: the option of every
    field that is not its task's default (:func:`~uamcts._params.command_words`,
    from the fields' declarations), the task first."""
    default = ReproduceSettings(task=settings.task, planners=("mcts",))
    return " ".join(["uamcts reproduce", *command_words(settings, default, first=("task",))])


def applicable_settings(settings: ReproduceSettings) -> dict[str, Any]:
    """The fields of ``settings.json`` that this run reads, in its order with ``task``
    and ``trials`` first: not another task's own fields (``TaskSettings.carried``), not
    ``mde_rho`` on a task without the MDE-quality knob, not a planner parameter that none
    of the run's planners reads (``PlannerSpec.reads``), not a field that does not apply
    (``Option.applies``: the widening parameters with grid actions), and no field left
    unset (``None``: a budget or an option not used)."""
    s = settings
    task = get_task(s.task)
    planner_fields = set(PlannerConfig.parameter_names())
    read_by_some = {f for p in planner_names() for f in get_planner_spec(p).reads}
    read_here = {f for p in s.planners for f in get_planner_spec(p).reads}
    inapplicable = {f.name for f, o in declarations(s) if not applies(o, s)}
    doc = s.identity()
    out: dict[str, Any] = {"task": doc.pop("task"), "trials": s.trials}
    for name, value in doc.items():
        if value is None or (name == "mde_rho" and not task.knob) or name in inapplicable:
            continue
        if name in planner_fields and name in read_by_some and name not in read_here:
            continue
        out[name] = value
    return out


def _value(value: Any) -> str:
    if isinstance(value, (list, tuple)):
        return ",".join(_value(v) for v in value)
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def format_settings(settings: ReproduceSettings) -> list[str]:
    """The report's settings: the fields that apply (:func:`applicable_settings`) as
    Markdown lines, the planner parameters apart from the task and run's."""
    fields = applicable_settings(settings)
    planner_fields = set(PlannerConfig.parameter_names())
    groups = (
        ("run and task", [n for n in fields if n not in planner_fields]),
        ("planners", [n for n in fields if n in planner_fields]),
    )
    lines = [
        f"Settings (those this {settings.task} run with {settings.actions} actions and these "
        "planners reads; all of them: `settings.json`):",
        "",
    ]
    for title, names in groups:
        if names:
            lines.append(f"- {title}: " + ", ".join(f"`{n}={_value(fields[n])}`" for n in names))
    return [*lines, ""]


def write_report(outcome: ReproductionOutcome, models: Mapping[int, Any]) -> Path:
    """Write ``report.md`` (and its PNG figures) into the outcome's folder."""
    s = outcome.settings
    study = get_task(s.task).study()
    records = outcome.records
    lines = [f"# uamcts reproduction report ({s.task} task)", ""]
    lines += [
        "Produced by:",
        "",
        "```",
        command_line(s),
        "```",
        "",
        f"Episodes recorded: {len(records)} of "
        f"{s.trials * len(s.planners) * len(s.sizes)}"
        + (" (interrupted: run the same command to resume)" if outcome.interrupted else "")
        + (
            f"; {outcome.beyond} more of trials {s.trials} and later are recorded and not "
            f"counted (run with a larger --trials to count them)"
            if outcome.beyond
            else ""
        ),
        "",
    ]
    lines += format_settings(s)
    lines += study.report_table1(outcome.table1)
    warned = [r for r in outcome.table1 if r.fit_warnings]
    if warned:
        from uamcts.models.gp.estimator import explain_fit_warnings

        lines.append("Fit warnings of the models, one line each (the warnings: `models/`):")
        lines.append("")
        lines += [
            f"- {r.dataset_size}-point model: {explain_fit_warnings(list(r.fit_warnings))}"
            for r in warned
        ]
        lines.append("")
    paper = bool(study.paper_table2)
    lines += [
        "## Table II: closed-loop results",
        "",
        f"Success: {study.success_rule()} 95 % Wilson intervals."
        + (
            " The paper's numbers come from a real robot; what should carry over is the shape."
            if paper
            else " The paper has no experiment on this task."
        ),
        "",
    ]
    if paper:
        lines += [
            "| size | planner | trials | success | 95 % CI | paper's success | actions mean (std) "
            "| paper's actions mean (std) |",
            "|---|---|---|---|---|---|---|---|",
        ]
    else:
        lines += [
            "| size | planner | trials | success | 95 % CI | actions mean (std) |",
            "|---|---|---|---|---|---|",
        ]
    for r in outcome.table2:
        lo, hi = r["success_ci95"]
        ps = r["paper_success_rate"]
        n = r["trials"]
        row = (
            f"| {r['dataset_size']} | {r['planner']} | {n} | "
            + (f"{100 * r['success_rate']:.0f} %" if n else "-")
            + f" | [{100 * lo:.0f}, {100 * hi:.0f}] | "
        )
        if paper:
            row += (f"{100 * ps:.0f} %" if ps is not None else "-") + " | "
        row += (f"{r['actions_mean']:.2f} ({r['actions_std']:.2f})" if n else "-") + " |"
        if paper:
            row += (
                f" {r['paper_actions_mean']:.2f} ({r['paper_actions_std']:.2f})" if ps else " -"
            ) + " |"
        lines.append(row)
    lines.append("")
    paired = format_paired(records)
    if paired:
        lines += [
            "Trials are paired (every planner gets the same target and plant noise in a "
            "trial), so the comparison with MCTS is paired too:",
            "",
            "```",
            paired,
            "```",
            "",
        ]
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        lines.append("Figures skipped: matplotlib is not installed (`pip install uamcts[plots]`).")
    else:
        for title, name, caption in study.figures(outcome, models):
            lines += [f"## {title}", "", f"![{title}]({name})", ""]
            if caption:
                lines += [caption, ""]
    lines += report_lines(records)
    path = outcome.out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path
