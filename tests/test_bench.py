"""The benchmark, the naive reference and the budget sweep: structure, not speed.

Nothing here times anything: speeds are what ``uamcts bench`` prints.
"""

import argparse
import json
from dataclasses import asdict, replace

import numpy as np
import pytest

from uamcts import bench
from uamcts.bench import BenchSettings, NaivePouringPlanner, format_bench, run_bench
from uamcts.bench import runner as bench_runner
from uamcts.models.gp import GPModel
from uamcts.pouring.problem import PouringProblemConfig
from uamcts.studies.sweep import format_sweep, matching_budget, plot_sweep, summarize_sweep

ROW_KEYS = {
    "planner",
    "dataset_size",
    "column",
    "task",
    "actions",
    "model",
    "implementation",
    "status",
    "reference",
    "cost_vs_reference",
    "growth_cost_vs_reference",
    "iterations_per_s",
    "model_share",
    "model_share_growth",
    "model_calls_per_iteration",
    "tree_size",
    "iterations",
    "seconds",
    "growth_iterations",
    "growth_s",
    "predict_s_per_row_batch",
    "predict_cost_vs_reference_batch",
    "predict_s_per_row_single",
    "predict_cost_vs_reference_single",
}


@pytest.fixture(scope="module")
def model():
    rng = np.random.default_rng(1)
    n = 8
    level = rng.uniform(0.0, 60.0, n)
    alpha = rng.choice([1.5, 1.75, 2.0, 2.25], n)
    d = rng.choice(np.round(np.arange(1, 16) * 0.1, 1), n)
    X = np.column_stack([level, alpha, d])
    y = level + np.clip(alpha - 1.4, 0.0, None) * 25.0 * d + rng.normal(0.0, 0.5, n)
    return GPModel(n_restarts_optimizer=0).fit(X, y)


def _rows(result):
    """The rows by ``(planner, column)``; every row has the one row shape."""
    for r in result["rows"]:
        assert set(r) == ROW_KEYS, set(r) ^ ROW_KEYS
    return {(r["planner"], r["column"]): r for r in result["rows"]}


def test_run_bench_rows_and_json(model):
    settings = BenchSettings(
        iterations=30, targets=1, sizes=(5,), planners=("mcts", "ua-mcts-0"),
        mcts_package=False,
    )  # fmt: skip
    result = run_bench(settings, models={5: model})
    json.dumps(result, allow_nan=False)  # serialisable, strict JSON
    assert {"seconds", "decisions", "compiled_kernels", "mcts_package"} <= set(result["settings"])
    assert result["settings"]["mcts_package"] is None and result["models_not_fitted"] == []
    rows = _rows(result)
    assert list(rows) == [(p, c) for p in ("mcts", "ua-mcts-0") for c in ("uamcts", "naive")]
    for name in ("mcts", "ua-mcts-0"):
        mine, naive = rows[(name, "uamcts")], rows[(name, "naive")]
        for r in (mine, naive):
            assert r["dataset_size"] == 5 and r["iterations"] == 2 * 30
            assert r["status"] == "measured" and r["iterations_per_s"] > 0
            assert 0.0 <= r["model_share"] <= 1.0 and r["tree_size"] > 1
        # The model is called only inside the iterations that grow the tree.
        assert mine["model_share"] <= mine["model_share_growth"] <= 1.0
        assert 0 < mine["growth_iterations"] <= mine["iterations"]
        assert mine["reference"] is None and mine["cost_vs_reference"] is None
        assert naive["reference"] == f"{name} uamcts" and naive["implementation"] == "naive"
        assert naive["cost_vs_reference"] == pytest.approx(
            mine["iterations_per_s"] / naive["iterations_per_s"]
        )
        # Both build the same tree from the same seed and iteration budget.
        assert naive["tree_size"] == mine["tree_size"]
    text = format_bench(result)
    assert "x ref" in text and "ua-mcts-0      naive" in text
    # --no-mcts-package skips the package: the heading does not call it missing.
    assert "mcts package skipped" in text.splitlines()[0]


def test_mcts_package_row_beside_our_uct(model):
    pytest.importorskip("mcts")
    settings = BenchSettings(
        iterations=20, targets=1, sizes=(5,), planners=("ua-mcts-1", "mcts"), naive=False
    )
    rows = _rows(run_bench(settings, models={5: model}))
    assert list(rows)[-1] == ("mcts", "mcts-package")
    package = rows[("mcts", "mcts-package")]
    assert package["iterations"] == 2 * 20 and package["reference"] == "mcts uamcts"
    assert package["cost_vs_reference"] == pytest.approx(
        rows[("mcts", "uamcts")]["iterations_per_s"] / package["iterations_per_s"]
    )
    # Without our mcts, the package is set beside the first planner.
    settings = BenchSettings(iterations=20, targets=1, sizes=(5,), planners=("ua-mcts-1",))
    rows = _rows(run_bench(settings, models={5: model}))
    assert rows[("mcts", "mcts-package")]["reference"] == "ua-mcts-1 uamcts"


def test_a_comparison_without_an_iteration_has_no_ratio(model, monkeypatch):
    # A busy machine: the naive reference and the mcts package finish no iteration in
    # their budget. Nothing divides by their rate of 0; the rows and the table say so.
    real = NaivePouringPlanner.plan

    def no_iteration(self, level, **budget):
        return replace(real(self, level, iterations=1), iterations=0)

    monkeypatch.setattr(NaivePouringPlanner, "plan", no_iteration)
    monkeypatch.setattr(bench_runner, "mcts_package_version", lambda: "1.0.4")
    monkeypatch.setattr(bench_runner, "package_search", lambda *a, **k: (0, 0.02, 0.0, 0))
    settings = BenchSettings(iterations=5, targets=1, sizes=(5,), planners=("mcts",))
    result = run_bench(settings, models={5: model})
    json.dumps(result, allow_nan=False)  # no NaN: nothing measured is null
    rows = _rows(result)
    for column in ("naive", "mcts-package"):
        r = rows[("mcts", column)]
        assert r["status"] == "no iteration" and r["iterations"] == 0
        assert r["cost_vs_reference"] is None and r["iterations_per_s"] is None
        assert r["model_share_growth"] is None
    lines = [x for x in format_bench(result).splitlines() if x.lstrip().startswith("5 ")]
    assert [x.endswith("no iteration") for x in lines] == [False, True, True], lines
    # And the other way round: a reference without an iteration gives no ratio either.
    monkeypatch.setattr(bench_runner, "timed_search", lambda *a, **k: (0, 0.02, 0.0, 0))
    monkeypatch.setattr(NaivePouringPlanner, "plan", real)
    rows = _rows(run_bench(replace(settings, mcts_package=False), models={5: model}))
    assert rows[("mcts", "uamcts")]["status"] == "no iteration"
    assert rows[("mcts", "naive")]["iterations"] > 0
    assert rows[("mcts", "naive")]["cost_vs_reference"] is None


def test_bench_without_naive_has_our_rows_only(model):
    settings = BenchSettings(
        iterations=10, targets=1, sizes=(5,), planners=("ua-mcts-1",), naive=False,
        mcts_package=False, compiled=False,
    )  # fmt: skip
    result = run_bench(settings, models={5: model})
    assert list(_rows(result)) == [("ua-mcts-1", "uamcts")]
    assert result["settings"]["compiled_kernels"] is False


def test_bench_command_prints_json(model, monkeypatch, capsys):
    from uamcts.cli import main

    monkeypatch.setattr(bench_runner, "fit_bench_models", lambda s: {5: model})
    code = main(
        ["bench", "--iterations", "10", "--targets", "1", "--sizes", "5", "--planners", "mcts",
         "--no-naive", "--no-mcts-package", "--json", "--quiet"]
    )  # fmt: skip
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc) == {"settings", "rows", "models_not_fitted"}
    assert set(doc["rows"][0]) == ROW_KEYS and doc["rows"][0]["iterations"] == 20


def test_planner_without_naive_reference(model, monkeypatch):
    from uamcts.engine import registry

    monkeypatch.setattr(registry.PLANNERS, "_entries", dict(registry.PLANNERS._entries))
    registry.register_planner(
        replace(registry.get_planner_spec("mcts"), name="plugin-uct", label="x", paper=False)
    )
    settings = BenchSettings(
        iterations=20, targets=1, sizes=(5,), planners=("mcts", "plugin-uct"),
        mcts_package=False,
    )  # fmt: skip
    result = run_bench(settings, models={5: model})
    rows = _rows(result)
    mine, plugin = rows[("mcts", "naive")], rows[("plugin-uct", "naive")]
    assert mine["status"] == "measured" and mine["cost_vs_reference"] > 0
    assert plugin["status"] == "no naive reference" and plugin["cost_vs_reference"] is None
    assert plugin["iterations_per_s"] is None and plugin["iterations"] == 0
    assert rows[("plugin-uct", "uamcts")]["iterations_per_s"] > 0
    # The headline model share (the growing iterations') leads the row and the table.
    assert list(plugin)[2] == "model_share_growth"
    text = format_bench(result)
    head = text.splitlines()[1].split()
    assert head[:5] == ["size", "planner", "column", "model", "all"]
    line = next(x for x in text.splitlines() if "plugin-uct" in x and "naive" in x)
    assert line.endswith("no naive reference")


def test_bench_and_sweep_options_default_to_the_settings():
    from uamcts.cli import bench as bench_cmd
    from uamcts.cli import sweep as sweep_cmd
    from uamcts.experiments.reproduce import ReproduceSettings

    sub = argparse.ArgumentParser().add_subparsers()
    bench_p, sweep_p = bench_cmd.add_parser(sub), sweep_cmd.add_parser(sub)
    args = vars(bench_p.parse_args([]))
    fields = {k: tuple(v) if isinstance(v, list) else v for k, v in args.items()}
    assert BenchSettings(**{k: fields[k] for k in asdict(BenchSettings())}) == BenchSettings()
    assert bench_p.parse_args(["--numpy"]).compiled is False
    assert bench_p.parse_args(["--no-naive"]).naive is False
    assert ReproduceSettings.from_args(sweep_p.parse_args([])) == ReproduceSettings()
    for parser in (bench_p, sweep_p):
        fmt = parser._get_formatter()
        for action in parser._actions:
            shown = action.default not in (None, False, argparse.SUPPRESS)
            if action.option_strings and shown:
                assert "(default: " in fmt._expand_help(action), action.option_strings


def test_bench_continuous_actions_beside_the_grid(model):
    settings = BenchSettings(
        targets=1, sizes=(5,), planners=("mcts", "ua-mcts-1"), iterations=60,
        actions="continuous",
    )  # fmt: skip
    result = run_bench(settings, models={5: model})
    json.dumps(result)
    assert result["settings"]["actions"] == "continuous"
    rows = _rows(result)
    names = ("mcts", "ua-mcts-1")
    assert list(rows) == [(p, c) for p in names for c in ("uamcts", "continuous")]
    for name in names:
        grid, cont = rows[(name, "uamcts")], rows[(name, "continuous")]
        assert (grid["actions"], cont["actions"]) == ("grid", "continuous")
        # Both searches of each decision ran the same iteration budget (2 decisions).
        assert grid["iterations"] == cont["iterations"] == 120
        assert cont["cost_vs_reference"] == pytest.approx(
            grid["iterations_per_s"] / cont["iterations_per_s"]
        )
        assert cont["tree_size"] > 1 and grid["tree_size"] > 1
    text = format_bench(result)
    assert "continuous" in text and "60 iterations per decision" in text


def test_bench_settings_validate():
    assert BenchSettings(iterations=100).budget() == {"iterations": 100, "seconds": None}
    assert BenchSettings().budget() == {"iterations": None, "seconds": 0.5}
    with pytest.raises(ValueError, match="actions must be one of grid, continuous"):
        BenchSettings(actions="box")
    with pytest.raises(ValueError, match="seconds"):
        BenchSettings(seconds=0.0)
    with pytest.raises(ValueError, match="planners"):
        BenchSettings(planners=("uct",))


def test_mcts_package_search_runs(model):
    pytest.importorskip("mcts")
    it, elapsed, model_s, calls, _, _, nodes = bench.package_search(
        model, 40.0, 0.0, np.random.default_rng(0), seconds=0.02
    )
    assert it > 0 and elapsed > 0 and calls > 0 and 0 <= model_s <= elapsed and nodes > 1
    assert bench.package_search(model, 40.0, 0.0, np.random.default_rng(0), iterations=7)[0] == 7


def test_naive_planner_budget_and_decision(model):
    cfg = PouringProblemConfig(x_ref=40.0)
    planner = NaivePouringPlanner("ua-mcts-1", model, cfg, rng=0)
    info = planner.plan(0.0, iterations=30)
    assert info.iterations == 30 and 0 <= info.action_index < 60
    assert info.model_calls > 0 and info.n_nodes > 1
    with pytest.raises(ValueError, match="budget"):
        planner.plan(0.0)
    with pytest.raises(ValueError, match="name"):
        NaivePouringPlanner("uct", model, cfg)


def _records(planner, size, successes, trials, n_actions=2):
    return [
        {
            "planner": planner,
            "dataset_size": size,
            "trial": t,
            "success": t < successes,
            "n_actions": n_actions,
            "steps": [{"iterations": 100}] * n_actions,
        }
        for t in range(trials)
    ]


def test_sweep_summary_and_matching_budget(tmp_path):
    by_budget = {
        0.01: _records("ua-mcts-1", 40, 10, 30),  # 33 %: outside the reference interval
        0.05: _records("ua-mcts-1", 40, 26, 30),  # 87 %
        0.1: _records("ua-mcts-1", 40, 27, 30),
        0.5: _records("ua-mcts-1", 40, 28, 30),  # the reference, 93 %
        2.0: _records("ua-mcts-1", 40, 29, 30),
    }
    rows = summarize_sweep(by_budget, ["ua-mcts-1"], [40])
    assert len(rows) == 5
    ref = next(r for r in rows if r["seconds"] == 0.5)
    assert ref["successes"] == 28 and ref["trials"] == 30
    assert ref["success_ci95"][0] < ref["success_rate"] < ref["success_ci95"][1]
    assert ref["actions_mean"] == 2.0 and ref["iterations_per_decision"] == 100.0
    assert matching_budget(rows, "ua-mcts-1", 40) == 0.05
    # a lucky small budget below a non-matching one does not count
    by_budget[0.01] = _records("ua-mcts-1", 40, 28, 30)
    by_budget[0.05] = _records("ua-mcts-1", 40, 10, 30)
    rows = summarize_sweep(by_budget, ["ua-mcts-1"], [40])
    assert matching_budget(rows, "ua-mcts-1", 40) == 0.1
    assert matching_budget(rows, "mcts", 40) is None
    doc = {
        "settings": {"sizes": [40], "planners": ["ua-mcts-1"]},
        "rows": rows,
        "smallest_matching_budget": {"ua-mcts-1/40": 0.1},
    }
    pytest.importorskip("matplotlib")
    path = plot_sweep(doc, tmp_path / "sweep.png")
    assert path.stat().st_size > 1000
    assert "0.1 s" in format_sweep(doc)


def test_sweep_checks_every_budget_folder_before_running(tmp_path):
    from dataclasses import replace

    from uamcts.experiments.reproduce import ReproduceSettings, SettingsMismatchError
    from uamcts.studies.sweep import run_sweep

    base = ReproduceSettings(trials=1, planners=("mcts",), sizes=(5,))
    later = tmp_path / "sweep" / "seconds_0.002"
    later.mkdir(parents=True)
    (later / "settings.json").write_text(
        json.dumps(replace(base, seconds=0.002, tau=1.0).to_dict())
    )
    with pytest.raises(SettingsMismatchError, match=r"tau: was 1\.0, now 0\.1"):
        run_sweep(base, tmp_path / "sweep", [0.001, 0.002], progress=False)
    assert sorted(p.name for p in (tmp_path / "sweep").iterdir()) == ["seconds_0.002"]


def test_bench_mixing_task_beside_pouring(model, monkeypatch, capsys):
    from uamcts import planner_names
    from uamcts.cli import main

    monkeypatch.setattr(bench_runner, "fit_bench_models", lambda s: {5: model})
    names = planner_names()
    argv = ["bench", "--task", "mixing", "--iterations", "20", "--targets", "1", "--sizes",
            "5", "--quiet", "--planners", *names]  # fmt: skip
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "inflation_signs (1, 0)" in text
    lines = text.splitlines()
    for name in names:
        for column in ("uamcts", "mixing"):
            row = next(x for x in lines if x.split()[1:3] == [name, column]).split()
            assert row[0] == "5" and float(row[5]) > 0
    assert main([*argv, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["settings"]["task"] == "mixing" and doc["settings"]["naive"] is False
    assert len(doc["settings"]["mixing_decisions"]) == len(doc["settings"]["decisions"]) == 2
    rows = _rows(doc)
    assert list(rows) == [(p, c) for p in names for c in ("uamcts", "mixing")]
    for name in names:
        pour, mix = rows[(name, "uamcts")], rows[(name, "mixing")]
        assert (pour["task"], mix["task"], mix["model"]) == ("pouring", "mixing", "mixing-gp")
        # both tasks ran the same iteration budget on each of the 2 decisions
        for r in (pour, mix):
            assert r["iterations"] == 40 and r["tree_size"] > 1
        assert mix["cost_vs_reference"] == pytest.approx(
            pour["iterations_per_s"] / mix["iterations_per_s"]
        )


def test_bench_task_settings():
    assert BenchSettings().task == "pouring" and BenchSettings().naive is True
    mixing = BenchSettings(task="mixing", iterations=10)
    assert mixing.naive is False and mixing.mcts_package is False
    assert BenchSettings(naive=None) == BenchSettings()
    with pytest.raises(ValueError, match="naive must be off with task 'mixing'"):
        BenchSettings(task="mixing", naive=True)
    with pytest.raises(ValueError, match="actions must be 'grid' with task 'mixing'"):
        BenchSettings(task="mixing", actions="continuous")
    with pytest.raises(ValueError, match="models must be 'gp' alone with task 'mixing'"):
        BenchSettings(task="mixing", models=("gp", "oracle"))
    with pytest.raises(ValueError, match="task must be one of pouring, mixing"):
        BenchSettings(task="stirring")


def test_mixing_decisions_are_reachable_and_seeded():
    from uamcts.bench.mixing import mixing_decisions
    from uamcts.mixing import MixingProblemConfig

    rows = mixing_decisions(0, 3)
    assert rows == mixing_decisions(0, 3) and rows != mixing_decisions(1, 3)
    assert len(rows) == 6
    for x_ref, y_ref, level, conc in rows:
        MixingProblemConfig(x_ref=x_ref, y_ref=y_ref)
        assert level in (0.0, round(0.5 * (x_ref - 2.5), 2)) and 0.0 <= conc <= 10.0
