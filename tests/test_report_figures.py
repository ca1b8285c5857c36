"""The report's settings line, its figures (Fig. 3's coinciding paths, Fig. 4's units, the
final-error histogram), the sweep's budget ticks and the legend of ``uamcts analyze``."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from uamcts.cli import main
from uamcts.experiments.analysis import diagnose, format_diagnosis
from uamcts.experiments.outcome import ReproductionOutcome
from uamcts.experiments.report import applicable_settings, format_settings, write_report
from uamcts.experiments.reproduce import run_reproduction
from uamcts.experiments.settings import ReproduceSettings
from uamcts.experiments.stats import summarize
from uamcts.pouring.diagnosis import COLUMNS_LEGEND
from uamcts.pouring.error_figures import (
    LEVEL_ERROR,
    error_bins,
    fig_final_errors,
    final_errors,
    final_errors_caption,
)
from uamcts.pouring.figures import (
    FIG3_DODGE,
    dodge_note,
    fig4_caption,
    fig_levels,
    mde_relation,
    path_styles,
)
from uamcts.studies.sweep import budget_ticks

PNG = b"\x89PNG\r\n\x1a\n"
GRID = dict(iterations=50, seconds=None, planners=("mcts", "ua-mcts-1"), sizes=(40, 5))


def _settings_line(settings: ReproduceSettings) -> str:
    return "\n".join(format_settings(settings))


# ------------------------------------------------------------------ settings line
def test_a_pouring_grid_run_shows_only_its_own_fields() -> None:
    s = ReproduceSettings(trials=3, **GRID)
    shown = applicable_settings(s)
    assert list(shown)[:2] == ["task", "trials"]
    for name in ("tolerance_y", "inflation_signs", "mde_rho", "k_action", "alpha_action"):
        assert name not in shown, name
    assert "w" not in shown  # neither planner reads MCTS-inflated's factor
    assert "seconds" not in shown  # an iteration budget: no time budget
    assert {"iterations", "tau", "h", "c_uct", "tolerance", "mde", "plant"} <= set(shown)
    line = _settings_line(s)
    assert "`iterations=50`" in line and "`planners=mcts,ua-mcts-1`" in line
    assert "`sizes=40,5`" in line and "`c_uct=1.41421`" in line
    assert "None" not in line and "tolerance_y" not in line and "[" not in line
    assert "pouring run with grid actions" in line


def test_a_mixing_run_shows_its_fields_and_not_the_pouring_knob() -> None:
    s = ReproduceSettings(
        task="mixing", planners=("mcts", "mcts-inflated"), inflation_signs=(1, -1)
    )
    shown = applicable_settings(s)
    assert shown["tolerance_y"] == 0.25 and shown["inflation_signs"] == [1, -1]
    assert shown["w"] == 2.0 and "tau" not in shown and "h" not in shown
    for name in ("mde_rho", "k_action", "alpha_action", "iterations"):
        assert name not in shown, name
    line = _settings_line(s)
    assert "`inflation_signs=1,-1`" in line and "`mde=normalized-variance`" in line
    assert "mixing run with grid actions" in line


def test_continuous_actions_and_the_knob_show_their_fields() -> None:
    cont = applicable_settings(ReproduceSettings(actions="continuous", k_action=1.5))
    assert cont["k_action"] == 1.5 and cont["alpha_action"] == 0.5
    assert "mde_rho" not in cont
    knob = applicable_settings(ReproduceSettings(mde_rho=0.5))
    assert knob["mde_rho"] == 0.5 and "k_action" not in knob


# ------------------------------------------------------------------ Fig. 3 paths
def test_identical_paths_are_spread_apart_and_named() -> None:
    styles = path_styles({"mcts": [0, 30, 50], "ua-mcts-1": [0, 30, 50]})
    a, b = styles["mcts"], styles["ua-mcts-1"]
    assert a.same_as is None and b.same_as == "mcts"
    assert b.offset - a.offset == pytest.approx(FIG3_DODGE)
    assert (a.marker, a.linestyle) != (b.marker, b.linestyle) and a.colour != b.colour
    assert a.markersize > b.markersize  # the one drawn first shows around the second
    note = dodge_note([styles])
    assert "side by side" in note and "same path" in note


def test_paths_sharing_a_point_are_spread_but_not_called_the_same() -> None:
    styles = path_styles({"mcts": [0, 30, 50], "ua-mcts-1": [0, 30.2, 40, 48]})
    assert styles["mcts"].offset != styles["ua-mcts-1"].offset
    assert styles["ua-mcts-1"].same_as is None
    assert "same path" not in dodge_note([styles]) and dodge_note([styles])


def test_paths_sharing_only_the_start_stay_on_the_integers() -> None:
    styles = path_styles({"mcts": [0, 30, 50], "ua-mcts-1": [0, 20, 40]})
    assert all(st.offset == 0.0 and st.same_as is None for st in styles.values())
    assert dodge_note([styles]) == ""


def test_a_mixing_path_spreads_when_one_component_coincides() -> None:
    level_same = {"mcts": [(0, 0), (30, 10), (50, 4)], "ua-mcts-1": [(0, 0), (30, 0), (52, 3)]}
    styles = path_styles(level_same)
    assert styles["mcts"].offset != styles["ua-mcts-1"].offset
    assert styles["ua-mcts-1"].same_as is None
    same = {"mcts": [(0, 0), (30, 10)], "ua-mcts-1": [(0, 0), (30, 10)]}
    assert path_styles(same)["ua-mcts-1"].same_as == "mcts"


def _record(planner: str, trial: int, levels: list[float], x_ref: float = 50.0) -> dict[str, Any]:
    c = 2.5
    steps = [
        {
            "step": i,
            "level_before": ([0.0, *levels])[i],
            "alpha": 1.75,
            "d": 0.5,
            "predicted_level": lv - 1.0,
            "mde": 4.0,
            "iterations": 50,
            "true_level": lv,
            "measured_level": lv,
        }
        for i, lv in enumerate(levels)
    ]
    final = levels[-1]
    return {
        "planner": planner,
        "dataset_size": 5,
        "trial": trial,
        "x_ref": x_ref,
        "tolerance": c,
        "success": abs(final - x_ref) <= c,
        "success_measured": abs(final - x_ref) <= c,
        "n_actions": len(levels),
        "final_true_level": final,
        "final_measured_level": final,
        "hit_action_limit": False,
        "steps": steps,
    }


RECORDS = [
    _record("mcts", 0, [30.0, 55.0]),
    _record("ua-mcts-1", 0, [30.0, 55.0]),  # the same path as MCTS
    _record("mcts", 1, [20.0, 40.0, 60.0]),
    _record("ua-mcts-1", 1, [20.0, 40.0, 49.0]),
    _record("mcts", 2, [25.0, 47.0]),
    _record("ua-mcts-1", 2, [10.0, 30.0, 46.0]),
]


def _loads_as_png(path: Path) -> None:
    import matplotlib.pyplot as plt

    assert path.read_bytes()[:8] == PNG and path.stat().st_size > 1000
    assert plt.imread(path).ndim == 3


def test_fig3_of_coinciding_paths_is_written_and_says_so(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    name, caption = fig_levels(RECORDS, 5, tmp_path / "fig3.png")  # type: ignore[misc]
    _loads_as_png(tmp_path / name)
    assert "side by side" in caption and "same path" in caption


# ------------------------------------------------------------------ Fig. 4 units
@pytest.mark.parametrize(
    ("mde", "unit"),
    [("variance", "(% level)²"), ("std", "in % level"), ("normalized", "unitless")],
)
def test_fig4_caption_gives_the_mde_unit_of_the_run(mde: str, unit: str) -> None:
    text = fig4_caption(mde)
    assert "standard deviation of the level" in text and "in % level" in text
    assert f"MDE here ({mde})" in text and unit in text


def test_the_mixing_mde_kinds_are_unitless() -> None:
    for kind in ("normalized-variance", "exceed-tolerance"):
        assert "unitless" in mde_relation(kind, "g/l")
    assert "in g/l" in fig4_caption("exceed-tolerance", "concentration", "g/l")
    assert mde_relation("a plugin's own", "g/l") == ""


# ------------------------------------------------------------------ final errors
def test_error_bins_make_the_band_whole_bins_and_cover_every_error() -> None:
    err = np.array([-7.3, 0.1, 2.4, 31.0])
    edges = error_bins(err, 2.5)
    assert edges[0] <= err.min() and edges[-1] > err.max()
    width = edges[1] - edges[0]
    assert np.allclose(np.diff(edges), width) and len(edges) - 1 <= 40
    assert np.any(np.isclose(edges, -2.5)) and np.any(np.isclose(edges, 2.5))
    wide = error_bins(np.array([-100.0, 500.0]), 0.25)
    assert len(wide) - 1 <= 40 and wide[0] <= -100 and wide[-1] >= 500
    assert np.log2((wide[1] - wide[0]) / 0.125) % 1 == 0  # half the tolerance, doubled


def test_final_errors_are_final_minus_target(tmp_path: Path) -> None:
    err, tol = final_errors(RECORDS, "ua-mcts-1", 5, LEVEL_ERROR)
    assert err.tolist() == pytest.approx([5.0, -1.0, -4.0]) and tol.tolist() == [2.5] * 3
    assert fig_final_errors([], ["mcts"], [5], (LEVEL_ERROR,), tmp_path / "x.png") is None
    assert not (tmp_path / "x.png").exists()
    caption = final_errors_caption(RECORDS, (LEVEL_ERROR,))
    assert "minus x_ref" in caption and "±2.5 % level" in caption


def _outcome(tmp_path: Path) -> ReproductionOutcome:
    s = ReproduceSettings(
        trials=3, iterations=50, seconds=None, planners=GRID["planners"], sizes=(5,)
    )
    return ReproductionOutcome(
        tmp_path, s, [], summarize(RECORDS, s.planners, s.sizes), 6, 0, records=RECORDS
    )


def test_the_report_links_the_histogram_and_every_figure_loads(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    report = write_report(_outcome(tmp_path), {}).read_text()
    assert "](final_errors.png)" in report and "](fig3_levels.png)" in report
    assert "band ±c = ±2.5 % level" in report
    for name in ("final_errors.png", "fig3_levels.png"):
        _loads_as_png(tmp_path / name)
    assert "- planners: `iterations=50`, `c_uct=1.41421`, `tau=0.1`, `h=10`" in report


def test_without_matplotlib_the_report_skips_every_figure(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib fails
    report = write_report(_outcome(tmp_path), {}).read_text()
    assert "Figures skipped: matplotlib is not installed" in report
    assert "final_errors.png" not in report and not list(tmp_path.glob("*.png"))


@pytest.fixture(scope="module")
def pouring_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("pour") / "run"
    s = ReproduceSettings(
        trials=1, iterations=30, seconds=None, planners=GRID["planners"], sizes=(5,)
    )
    run_reproduction(s, out, progress=False)
    return out


def test_a_run_writes_every_figure_it_links(pouring_run: Path) -> None:
    pytest.importorskip("matplotlib")
    report = (pouring_run / "report.md").read_text()
    for name in ("fig3_levels.png", "fig4_actions.png", "final_errors.png"):
        assert f"]({name})" in report, name
        _loads_as_png(pouring_run / name)
    assert "MDE here (variance) is its square, in (% level)²" in report


# ------------------------------------------------------------------ sweep ticks
def test_sweep_ticks_label_the_swept_budgets_only() -> None:
    ticks, labels, slant = budget_ticks([0.5, 0.01, 2.0, 0.05, 0.1, 0.05])
    assert ticks == [0.01, 0.05, 0.1, 0.5, 2.0]
    assert labels == ["0.01", "0.05", "0.1", "0.5", "2"] and not slant
    _, _, dense = budget_ticks([0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0])
    assert dense


def test_the_sweep_axis_has_no_minor_labels() -> None:
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from uamcts.studies.sweep import set_budget_ticks

    fig, ax = plt.subplots()
    ax.plot([0.01, 2.0], [1, 2])
    ax.set_xscale("log")
    set_budget_ticks(ax, [0.01, 0.05, 0.1, 0.5, 2.0])
    fig.canvas.draw()
    assert [t.get_text() for t in ax.get_xticklabels()] == ["0.01", "0.05", "0.1", "0.5", "2"]
    assert len(ax.xaxis.get_minorticklocs()) == 0
    plt.close(fig)


# ------------------------------------------------------------------ analyze legend
def test_the_analyze_table_explains_its_columns() -> None:
    over = _record("mcts", 0, [60.0])  # above x_ref + c
    under = _record("mcts", 1, [40.0])  # below x_ref - c
    limit = dict(_record("mcts", 2, [10.0, 20.0]), hit_action_limit=True)
    text = format_diagnosis(diagnose([over, under, limit]))
    row = next(line for line in text.splitlines() if line.strip().startswith("5 mcts"))
    assert row.split()[3:6] == ["1", "2", "1"]  # over, under, limit
    assert COLUMNS_LEGEND in text
    assert "above x_ref + c" in text and "below x_ref - c" in text
    assert "limit: episodes that used all max_actions actions" in text


def test_uamcts_analyze_prints_the_legend(
    pouring_run: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = {p.name: p.read_bytes() for p in pouring_run.iterdir() if p.is_file()}
    assert main(["analyze", str(pouring_run)]) == 0
    out = capsys.readouterr().out
    assert "over / under: episodes whose true final level ended above x_ref + c" in out
    assert {p.name: p.read_bytes() for p in pouring_run.iterdir() if p.is_file()} == before
    assert json.loads((pouring_run / "settings.json").read_text())["task"] == "pouring"


def test_fig4_caption_says_when_the_planners_used_another_mde() -> None:
    from uamcts.pouring.study import _planned_mde

    assert _planned_mde(ReproduceSettings()) is None
    knob = fig4_caption("variance", other=_planned_mde(ReproduceSettings(mde_rho=0.5)))
    assert "knob's (mde_rho = 0.5)" in knob and "(% level)²" not in knob
    oracle = _planned_mde(ReproduceSettings(model="oracle"))
    assert oracle is not None and "oracle" in oracle
