"""The benchmark, the naive reference and the budget sweep: structure, not speed.

Nothing here times anything: speeds are what ``uamcts bench`` prints.
"""

import argparse
import json
from dataclasses import asdict

import numpy as np
import pytest

from uamcts.experiments import bench
from uamcts.experiments.bench import BenchSettings, NaivePouringPlanner, format_bench, run_bench
from uamcts.experiments.bench import runner as bench_runner
from uamcts.experiments.sweep import format_sweep, matching_budget, plot_sweep, summarize_sweep
from uamcts.models.gp import GPModel
from uamcts.pouring.task import PouringTaskConfig

ROW_KEYS = {
    "planner",
    "dataset_size",
    "iterations_per_s",
    "model_share",
    "ratio_vs_naive",
    "ratio_vs_mcts_package",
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


@pytest.fixture
def iteration_budget(monkeypatch):
    """Our planners and the naive reference on 30 iterations per decision instead of the
    time budget: every comparison does iterations, however busy the machine."""
    from uamcts.experiments.bench.timed import timed_search

    def ours(model, name, x_ref, level, seconds, rng):
        return timed_search(model, name, x_ref, level, rng, iterations=30, seconds=None)[0]

    def naive(model, name, x_ref, level, seconds, rng):
        planner = NaivePouringPlanner(name, model, PouringTaskConfig(x_ref=x_ref), rng=rng)
        info = planner.plan(level, iterations=30)
        return info.iterations, info.elapsed_s, info.model_s, info.model_calls

    monkeypatch.setattr(bench_runner, "_ours", ours)
    monkeypatch.setattr(bench_runner, "_naive", naive)


def test_run_bench_rows_and_json(model, iteration_budget):
    settings = BenchSettings(
        seconds=0.02, targets=1, sizes=(5,), planners=("mcts", "ua-mcts-0"), mcts_package=False
    )
    result = run_bench(settings, models={5: model})
    json.dumps(result, allow_nan=False)  # serialisable, strict JSON
    assert {"seconds", "decisions", "compiled_kernels", "mcts_package"} <= set(result["settings"])
    assert result["settings"]["mcts_package"] is None
    assert [r["planner"] for r in result["rows"]] == ["mcts", "ua-mcts-0"]
    for r in result["rows"]:
        assert set(r) >= ROW_KEYS
        assert r["dataset_size"] == 5 and r["iterations"] == 2 * 30
        assert r["iterations_per_s"] > 0
        assert 0.0 <= r["model_share"] <= 1.0
        # The model is called only inside the iterations that grow the tree.
        assert r["model_share"] <= r["model_share_growth"] <= 1.0
        assert 0 < r["growth_iterations"] <= r["iterations"]
        assert r["naive"] == "measured" and r["ratio_vs_naive"] > 0
        assert r["ratio_vs_mcts_package"] is None and r["mcts_package_status"] == "skipped"
    text = format_bench(result)
    assert "x naive" in text and "ua-mcts-0" in text
    # --no-mcts-package skips the package: the heading does not call it missing.
    assert "mcts package skipped" in text.splitlines()[0]


def test_a_comparison_without_an_iteration_has_no_ratio(model, monkeypatch):
    # A busy machine: the naive reference and the mcts package finish no iteration in
    # their budget. Nothing divides by their rate of 0; the row and the table say so.
    monkeypatch.setattr(bench_runner, "_naive", lambda *a: (0, 0.02, 0.0, 0))
    monkeypatch.setattr(bench_runner, "mcts_package_version", lambda: "1.0.4")
    monkeypatch.setattr(bench_runner, "package_search", lambda *a: (0, 0.02, 0.0, 0))
    monkeypatch.setattr(bench_runner, "_ours", lambda *a: (0, 0.02, 0.0, 0, 0, 0.0))
    settings = BenchSettings(seconds=0.02, targets=1, sizes=(5,), planners=("mcts",))
    result = run_bench(settings, models={5: model})
    (row,) = result["rows"]
    json.dumps(result, allow_nan=False)  # no NaN: nothing measured is null
    assert row["naive"] == "no iteration" and row["ratio_vs_naive"] is None
    assert row["naive_iterations_per_s"] == 0.0
    assert row["mcts_package_status"] == "no iteration" and row["ratio_vs_mcts_package"] is None
    assert row["model_share_growth"] is None and row["iterations"] == 0
    line = next(x for x in format_bench(result).splitlines() if x.lstrip().startswith("5 "))
    assert line.count("no iteration") == 2, line


def test_bench_without_naive_has_null_ratio(model):
    settings = BenchSettings(
        seconds=0.01, targets=1, sizes=(5,), planners=("ua-mcts-1",), naive=False,
        mcts_package=False, compiled=False,
    )  # fmt: skip
    result = run_bench(settings, models={5: model})
    assert result["rows"][0]["ratio_vs_naive"] is None
    assert result["settings"]["compiled_kernels"] is False


def test_bench_command_prints_json(model, monkeypatch, capsys):
    from uamcts.cli import main

    monkeypatch.setattr(bench_runner, "fit_bench_models", lambda s: {5: model})
    code = main(
        ["bench", "--seconds", "0.01", "--targets", "1", "--sizes", "5", "--planners", "mcts",
         "--no-naive", "--no-mcts-package", "--json", "--quiet"]
    )  # fmt: skip
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc) == {"settings", "rows"} and set(doc["rows"][0]) >= ROW_KEYS


def test_planner_without_naive_reference(model, monkeypatch, iteration_budget):
    from dataclasses import replace

    from uamcts.engine import registry

    monkeypatch.setattr(registry.PLANNERS, "_entries", dict(registry.PLANNERS._entries))
    registry.register_planner(
        replace(registry.get_planner_spec("mcts"), name="plugin-uct", label="x", paper=False)
    )
    settings = BenchSettings(
        seconds=0.01, targets=1, sizes=(5,), planners=("mcts", "plugin-uct"),
        mcts_package=False,
    )  # fmt: skip
    result = run_bench(settings, models={5: model})
    mine, plugin = result["rows"]
    assert mine["naive"] == "measured" and mine["ratio_vs_naive"] > 0
    assert plugin["naive"] == "no naive reference" and plugin["ratio_vs_naive"] is None
    assert plugin["naive_iterations_per_s"] is None and plugin["iterations_per_s"] > 0
    # The headline model share (the growing iterations') leads the row and the table.
    assert list(plugin)[2] == "model_share_growth"
    text = format_bench(result)
    head = text.splitlines()[1].split()
    assert head[:4] == ["size", "planner", "model", "all"]
    assert "no naive reference" in next(x for x in text.splitlines() if "plugin-uct" in x)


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
    assert [r["planner"] for r in result["rows"]] == ["mcts", "ua-mcts-1"]
    for r in result["rows"]:
        # Both searches of each decision ran the same iteration budget (2 decisions).
        assert r["grid_iterations"] == r["continuous_iterations"] == 120
        assert r["slowdown"] == pytest.approx(
            r["grid_iterations_per_s"] / r["continuous_iterations_per_s"]
        )
        assert r["continuous_tree_size"] > 1 and r["grid_tree_size"] > 1
    text = format_bench(result)
    assert "slowdown" in text and "60 iterations per decision" in text


def test_bench_iterations_need_continuous_actions():
    with pytest.raises(ValueError, match="an iteration budget is for actions 'continuous'"):
        BenchSettings(iterations=100)
    with pytest.raises(ValueError, match="actions must be one of grid, continuous"):
        BenchSettings(actions="box")


def test_bench_settings_validate():
    with pytest.raises(ValueError, match="seconds"):
        BenchSettings(seconds=0.0)
    with pytest.raises(ValueError, match="planners"):
        BenchSettings(planners=("uct",))


def test_mcts_package_search_runs(model):
    pytest.importorskip("mcts")
    it, elapsed, model_s, calls = bench.package_search(
        model, 40.0, 0.0, 0.02, np.random.default_rng(0)
    )
    assert it > 0 and elapsed > 0 and calls > 0 and 0 <= model_s <= elapsed


def test_naive_planner_budget_and_decision(model):
    cfg = PouringTaskConfig(x_ref=40.0)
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
    from uamcts.experiments.sweep import run_sweep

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
    from uamcts.experiments.bench.tasks import BENCH_TASKS

    monkeypatch.setattr(bench_runner, "fit_bench_models", lambda s: {5: model})
    names = planner_names()
    argv = ["bench", "--task", "mixing", "--iterations", "20", "--targets", "1", "--sizes",
            "5", "--quiet", "--planners", *names]  # fmt: skip
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "pour it/s" in text and "mix it/s" in text and "inflation_signs (1, 0)" in text
    lines = text.splitlines()
    for name in names:
        row = next(x for x in lines if f" {name} " in x).split()
        assert row[0] == "5" and float(row[2]) > 0 and float(row[3]) > 0
    assert main([*argv, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["settings"]["task"] == "mixing" and doc["settings"]["naive"] is False
    assert len(doc["settings"]["mixing_decisions"]) == len(doc["settings"]["decisions"]) == 2
    assert [r["planner"] for r in doc["rows"]] == list(names)
    for r in doc["rows"]:
        for task in BENCH_TASKS:
            # both tasks ran the same iteration budget on each of the 2 decisions
            assert r[f"{task}_iterations"] == 40 and r[f"{task}_tree_size"] > 1
        assert r["ratio"] == pytest.approx(
            r["mixing_iterations_per_s"] / r["pouring_iterations_per_s"]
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
    from uamcts.experiments.bench.tasks import mixing_decisions
    from uamcts.mixing import MixingTaskConfig

    rows = mixing_decisions(0, 3)
    assert rows == mixing_decisions(0, 3) and rows != mixing_decisions(1, 3)
    assert len(rows) == 6
    for x_ref, y_ref, level, conc in rows:
        MixingTaskConfig(x_ref=x_ref, y_ref=y_ref)
        assert level in (0.0, round(0.5 * (x_ref - 2.5), 2)) and 0.0 <= conc <= 10.0
