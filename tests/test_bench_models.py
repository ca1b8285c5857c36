"""``uamcts bench --models``: other models beside the GP. Structure, not speed: nothing
here compares a time with a threshold."""

import argparse
import json
import math

import numpy as np
import pytest

from uamcts.bench import BenchSettings, format_bench, model_cost, run_bench, timed_task
from uamcts.bench import runner as bench_runner
from uamcts.cli import main
from uamcts.models import fit_model, get_model_spec, load_model
from uamcts.models.gp import GPModel

PREDICT_KEYS = ("predict_s_per_row_batch", "predict_s_per_row_single")
RATIO_KEYS = ("predict_cost_vs_reference_batch", "predict_cost_vs_reference_single")


def _data(n, seed=1):
    rng = np.random.default_rng(seed)
    level = rng.uniform(0.0, 60.0, n)
    alpha = rng.choice([1.5, 1.75, 2.0, 2.25], n)
    d = rng.choice(np.round(np.arange(1, 16) * 0.1, 1), n)
    X = np.column_stack([level, alpha, d])
    y = level + np.clip(alpha - 1.4, 0.0, None) * 25.0 * d + rng.normal(0.0, 0.5, n)
    return X, y


@pytest.fixture(scope="module")
def gp():
    return GPModel(n_restarts_optimizer=0).fit(*_data(8))


def _parser():
    from uamcts.cli import bench as bench_cmd

    return bench_cmd.add_parser(argparse.ArgumentParser().add_subparsers())


def _check_rows(result, names, size, planner="ua-mcts-1"):
    """The rows of ``planner`` at ``size``: the GP's, then one per compared model."""
    rows = [r for r in result["rows"] if r["planner"] == planner and r["dataset_size"] == size]
    assert [r["model"] for r in rows] == ["gp", *names]
    assert [r["column"] for r in rows] == ["uamcts", *names]
    gp, *others = rows
    for r in rows:  # at least one prediction call is timed
        assert all(math.isfinite(r[k]) and r[k] > 0 for k in PREDICT_KEYS), r
    assert all(gp[k] is None for k in RATIO_KEYS) and gp["reference"] is None
    for r in others:
        assert r["reference"] == f"{planner} uamcts" and all(r[k] > 0 for k in RATIO_KEYS)
        assert r["iterations"] == gp["iterations"] > 0  # the same iteration budget
        assert r["cost_vs_reference"] == pytest.approx(
            gp["iterations_per_s"] / r["iterations_per_s"]
        )
    # The expansion batch is one row per action of the task's grid.
    batch = timed_task(load_model("oracle"), 40.0).actions.shape[0]
    assert result["settings"]["model_predict_batch_rows"] == batch


def test_models_option_parses_and_defaults_to_the_gp():
    from uamcts.cli.bench import _models

    p = _parser()
    assert p.parse_args([]).models == [model_cost.REFERENCE_MODEL]
    assert BenchSettings().models == (model_cost.REFERENCE_MODEL,)
    names = model_cost.bench_model_names()
    assert p.parse_args(["--models", *names[:2]]).models == list(names[:2])
    assert _models([model_cost.ALL_MODELS]) == names
    # Every registered model that can be fitted or made is allowed, the oracle too.
    assert "oracle" in names and set(names) >= {n for n in names if get_model_spec(n).fit}
    help_text = " ".join(p.format_help().split()).replace("- ", "-")  # unwrapped
    assert "--models" in help_text and all(n in help_text for n in names)


def test_unknown_model_is_one_line_and_exit_2(capsys):
    code = main(["bench", "--models", "gp", "no-such-model", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith("uamcts: error: "), err
    assert "--models" in err and "'no-such-model'" in err
    assert all(n in err for n in model_cost.bench_model_names()), err
    assert "Traceback" not in err


def test_bench_settings_refuse_bad_model_lists():
    with pytest.raises(ValueError, match="models must name at least one"):
        BenchSettings(models=())
    with pytest.raises(ValueError, match="models must not repeat"):
        BenchSettings(models=("gp-paper", "gp-paper"))
    with pytest.raises(ValueError, match="models must be among"):
        BenchSettings(models=("nope",))


def test_two_models_beside_the_gp(gp):
    compared = {
        "gp-paper": {5: fit_model("gp-paper", *_data(8))},
        "oracle": {5: load_model("oracle")},
    }
    settings = BenchSettings(
        iterations=20, targets=1, sizes=(5,), planners=("ua-mcts-1", "mcts"), naive=False,
        mcts_package=False, models=("gp", "gp-paper", "oracle"),
    )  # fmt: skip
    result = run_bench(settings, models={5: gp}, compared=compared)
    json.dumps(result)
    assert result["settings"]["models"] == ["gp", "gp-paper", "oracle"]
    assert result["models_not_fitted"] == []
    # Every planner plans with every model: the matrix.
    for planner in ("ua-mcts-1", "mcts"):
        _check_rows(result, ["gp-paper", "oracle"], 5, planner)
    text = format_bench(result)
    assert "us/row@" in text
    assert any(line.split()[1:3] == ["mcts", "oracle"] for line in text.splitlines())


def test_only_the_gp_adds_nothing(gp):
    settings = BenchSettings(
        iterations=10, targets=1, sizes=(5,), planners=("mcts",), naive=False,
        mcts_package=False,
    )  # fmt: skip
    result = run_bench(settings, models={5: gp}, compared={})
    assert set(result) == {"settings", "rows", "models_not_fitted"}
    assert [r["column"] for r in result["rows"]] == ["uamcts"]
    assert all(result["rows"][0][k] is None for k in PREDICT_KEYS)
    assert "us/row" not in format_bench(result)


def test_a_size_too_small_is_noted_not_fitted(gp, monkeypatch, capsys):
    from uamcts.pouring import model_fit as table1

    fitted = []
    real = table1.fit_models

    def spy(train, gp_params=None, *, model="gp"):
        fitted.append((model, sorted(train)))
        return real(train, gp_params, model=model)

    monkeypatch.setattr(table1, "fit_models", spy)
    monkeypatch.setattr(bench_runner, "fit_bench_models", lambda s: {5: gp, 10: gp})
    need = get_model_spec("gp-ensemble").min_rows
    assert 5 < need <= 10
    code = main(
        ["bench", "--models", "gp-ensemble", "gp-paper", "--sizes", "5", "10", "--planners",
         "ua-mcts-1", "--iterations", "10", "--targets", "1", "--no-naive", "--no-mcts-package",
         "--quiet"]
    )  # fmt: skip
    out = capsys.readouterr().out
    assert code == 0
    assert f"gp-ensemble: not fitted on 5 points (needs {need} rows)" in out
    assert ("gp-ensemble", [10]) in fitted and ("gp-paper", [5, 10]) in fitted
    assert not any(m == "gp-ensemble" and 5 in sizes for m, sizes in fitted)
    rows = [line.split()[:3:2] for line in out.splitlines()]
    assert ["10", "gp-ensemble"] in rows and ["5", "gp-ensemble"] not in rows
    assert ["5", "gp-paper"] in rows and ["10", "gp-paper"] in rows


def test_json_has_the_model_rows(gp, monkeypatch, capsys):
    monkeypatch.setattr(bench_runner, "fit_bench_models", lambda s: {5: gp})
    code = main(
        ["bench", "--models", "oracle", "gp-ensemble", "--sizes", "5", "--planners",
         "ua-mcts-1", "--iterations", "10", "--targets", "1", "--no-naive",
         "--no-mcts-package", "--json", "--quiet"]
    )  # fmt: skip
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc) == {"settings", "rows", "models_not_fitted"}
    _check_rows(doc, ["oracle"], 5)
    need = get_model_spec("gp-ensemble").min_rows
    assert doc["models_not_fitted"] == [
        {"model": "gp-ensemble", "dataset_size": 5, "min_rows": need}
    ]
    assert doc["settings"]["model_predict_rounds"] == model_cost.PREDICT_ROUNDS


def test_other_models_plan_on_the_grid_only(gp):
    # The oracle predicts the grid's actions only; the continuous box is the GP's column.
    settings = BenchSettings(
        iterations=10, targets=1, sizes=(5,), planners=("mcts",), models=("gp", "oracle"),
        actions="continuous",
    )  # fmt: skip
    result = run_bench(settings, models={5: gp}, compared={"oracle": {5: load_model("oracle")}})
    rows = result["rows"]
    assert [r["column"] for r in rows] == ["uamcts", "oracle", "continuous"]
    assert [(r["actions"], r["model"]) for r in rows] == [
        ("grid", "gp"), ("grid", "oracle"), ("continuous", "gp")
    ]  # fmt: skip
    assert all(r["iterations"] == 20 and r["tree_size"] > 1 for r in rows)
    assert all(r["reference"] == "mcts uamcts" for r in rows[1:])
