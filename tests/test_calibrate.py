"""``uamcts calibrate``: the metrics on hand-made data, the held-out pours, the settings,
and the command on a small run (``docs/model.md``, "How well each MDE tracks the error")."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import spearmanr
from sklearn.metrics import roc_auc_score

from uamcts.cli import main
from uamcts.models import GPModel, VarianceMDEMixin, get_model_spec
from uamcts.pouring.data import make_paper_datasets
from uamcts.pouring.model_fit import save_datasets
from uamcts.studies.calibrate import (
    EVAL_LEVEL_PCT,
    CalibrateSettings,
    auroc,
    evaluation_pours,
    fittable_models,
    gaussian_nll,
    interval_scores,
    observation_variance,
    repeated_pours,
    spearman,
)

LEVELS = (80, 90, 95)
INTERVAL_KEYS = {f"{r}{k}{p}" for r in ("raw_", "") for k in ("coverage", "width") for p in LEVELS}
ROW_KEYS = {"model", "dataset_size", "mse", "spearman", "auroc", "nll", "nll_median"}
ROW_KEYS |= INTERVAL_KEYS


# ---------------------------------------------------------------- metrics


def test_spearman_on_hand_made_data() -> None:
    err = np.array([0.5, 3.0, 1.0, 7.0, 2.0])
    assert spearman(err, err) == pytest.approx(1.0)
    assert spearman(err**2, err) == pytest.approx(1.0)  # ranks only
    assert spearman(-err, err) == pytest.approx(-1.0)
    assert spearman(np.ones(5), err) is None  # constant MDE: undefined
    assert spearman(err, np.zeros(5)) is None
    rng = np.random.default_rng(0)
    a, b = rng.integers(0, 4, 50).astype(float), rng.normal(size=50)  # with ties
    assert spearman(a, b) == pytest.approx(spearmanr(a, b).statistic, abs=1e-12)


def test_auroc_on_hand_made_data() -> None:
    large = np.array([False, True, False, True, True])
    assert auroc(np.ones(5), large) == 0.5  # a constant MDE tells nothing
    assert auroc(large.astype(float), large) == 1.0
    assert auroc(-large.astype(float), large) == 0.0
    assert auroc([1.0, 2.0, 3.0], [False, False, False]) is None
    rng = np.random.default_rng(1)
    mde, labels = rng.integers(0, 5, 40).astype(float), rng.random(40) > 0.6
    assert auroc(mde, labels) == pytest.approx(roc_auc_score(labels, mde), abs=1e-12)


def test_gaussian_nll_on_hand_made_data() -> None:
    assert gaussian_nll([0.0], [0.0], [1.0]) == pytest.approx(0.5 * math.log(2 * math.pi))
    assert gaussian_nll([2.0, 0.0], [0.0, 0.0], [4.0, 4.0]) == pytest.approx(
        0.5 * math.log(8 * math.pi) + 0.25
    )
    assert math.isfinite(gaussian_nll([1.0], [0.0], [0.0]))  # floored, not infinite
    y, mean, var = [0.0, 0.0, 30.0], [0.0, 0.0, 0.0], [1.0, 1.0, 1e-12]
    assert gaussian_nll(y, mean, var, median=True) == pytest.approx(0.5 * math.log(2 * math.pi))


def test_interval_scores_on_hand_made_data() -> None:
    y = np.array([0.0, 1.0, 2.0, 3.0])

    def intervals(level: float) -> tuple[np.ndarray, np.ndarray]:
        return np.full(4, 0.5), np.full(4, 0.5 + 10.0 * level)  # ends included

    out = interval_scores("raw_", y, intervals)
    assert out["raw_coverage80"] == 0.75 and out["raw_width80"] == pytest.approx(8.0)
    assert set(out) == {k for k in INTERVAL_KEYS if k.startswith("raw_")}


def test_observation_variance_rules() -> None:
    X = np.array([[0.0, 1.0, 0.5], [10.0, 2.0, 1.0], [20.0, 1.5, 0.2], [30.0, 2.2, 1.4]])
    gp = GPModel(n_restarts_optimizer=0).fit(X, X[:, 0] + 5.0 * X[:, 2])
    np.testing.assert_allclose(
        observation_variance(gp, X), gp.predict_mean_var(X)[1] + gp.noise_variance_
    )

    class NoNoise(VarianceMDEMixin):
        n_features = 3

        def predict_mean_var_prior(self, Z, *, check_input=True):
            n = len(Z)
            return np.zeros(n), np.ones(n), np.ones(n)

    assert observation_variance(NoNoise(), X) is None


# ------------------------------------------------------------ held-out pours


def test_evaluation_pours_are_held_out_and_reproducible() -> None:
    pours = evaluation_pours(0, 60)
    assert len(pours) == 60
    assert np.all(pours.x < EVAL_LEVEL_PCT) and pours.x[0] == pytest.approx(0.0, abs=5.0)
    np.testing.assert_array_equal(evaluation_pours(0, 60).rows(), pours.rows())
    assert not np.array_equal(evaluation_pours(1, 60).rows(), pours.rows())
    data = make_paper_datasets(0)
    train = {tuple(r) for r in data.train[40].rows()} | {tuple(r) for r in data.test.rows()}
    assert not train & {tuple(r) for r in pours.rows()}


def test_repeated_pours_floor() -> None:
    rep = repeated_pours(0, 30, repeats=5)
    np.testing.assert_array_equal(rep.pours.rows(), evaluation_pours(0, 30).rows())
    assert rep.after.shape == (30, 5)
    floor = rep.floor()
    assert 0.0 < floor["mse"] < 50.0
    mu = rep.after.mean(axis=1)
    assert rep.oracle_spearman(mu) == pytest.approx(
        spearman(np.abs(rep.after - mu[:, None]).mean(axis=1), np.abs(rep.pours.x_next - mu))
    )


# ---------------------------------------------------------------- settings


def test_settings_defaults_and_checks() -> None:
    d = CalibrateSettings()
    assert d.models == fittable_models() and "gp" in d.models and "oracle" not in d.models
    assert (d.sizes, d.n_eval, d.tolerance, d.data_seed) == ((40, 20, 10, 5), 500, 2.5, 0)
    for kw, words in [
        ({"models": ("nope",)}, "models must be among gp, "),
        ({"models": ()}, "models must name at least one"),
        ({"models": ("gp", "gp")}, "models must not repeat"),
        ({"sizes": (7,)}, "sizes must be among 40, 20, 10, 5; got 7"),
        ({"n_eval": 3}, "n_eval must be"),
        ({"tolerance": 0.0}, "tolerance must be"),
        ({"seed": -1}, "seed must be"),
    ]:
        with pytest.raises(ValueError, match=words):
            CalibrateSettings(**kw)  # type: ignore[arg-type]


# ----------------------------------------------------------------- command


def test_calibrate_json_on_a_small_run(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["calibrate", "--models", "gp", "gp-error", "--sizes", "10", "5"]
    assert main([*argv, "--n-eval", "40", "--json", "--quiet"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"settings", "rows", "skipped", "not_calibrated", "noise_floor"}
    s = out["settings"]
    assert s["models"] == ["gp", "gp-error"] and s["sizes"] == [10, 5]
    assert s["n_test"] == 40 and s["tolerance"] == 2.5 and s["data"] is None
    assert "held-out pours of the simulated plant" in s["scored_on"]
    rows = out["rows"]
    assert [(r["model"], r["dataset_size"]) for r in rows] == [
        ("gp", 10),
        ("gp", 5),
        ("gp-error", 10),
    ]
    for r in rows:
        assert set(r) == ROW_KEYS
        assert r["mse"] > 0.0 and -1.0 <= r["spearman"] <= 1.0 and 0.0 <= r["auroc"] <= 1.0
        assert math.isfinite(r["nll"]) and math.isfinite(r["nll_median"])
        calibrated = r["model"] == "gp"  # gp-error's fits need 10 rows: none on 9
        check_intervals(r, calibrated=calibrated)
    assert out["not_calibrated"] == [
        {
            "model": "gp-error",
            "dataset_size": 10,
            "reason": "calibrating model 'gp-error' needs at least 11 rows of data (it is "
            "refitted without each row in turn and fits on at least 10), got 10",
        }
    ]
    assert out["skipped"] == [
        {
            "model": "gp-error",
            "dataset_size": 5,
            "reason": "model 'gp-error' needs at least 10 rows of data (5 folds of at least 2 "
            "held-out rows each), got 5",
        }
    ]
    assert len(out["noise_floor"]["oracle_spearman"]) == len(rows)


def check_intervals(row: dict, *, calibrated: bool) -> None:
    for prefix in ("raw_", ""):
        if prefix == "" and not calibrated:
            assert all(row[f"{k}{p}"] is None for k in ("coverage", "width") for p in LEVELS)
            continue
        cover = [row[f"{prefix}coverage{p}"] for p in LEVELS]
        width = [row[f"{prefix}width{p}"] for p in LEVELS]
        assert all(0.0 <= c <= 1.0 for c in cover) and cover == sorted(cover)
        assert 0.0 < width[0] < width[1] < width[2]


@pytest.mark.slow
def test_calibrate_json_has_the_intervals_of_every_model_and_size(
    capsys: pytest.CaptureFixture[str],
) -> None:
    # 10 and 5 points take every path of the command (a model calibrated above its
    # min_rows, not calibrated at it, skipped below it); each model's calibration at more
    # points is test_calibrated's, and 20 or 40 here would multiply the refits
    sizes = (10, 5)
    argv = ["calibrate", "--n-eval", "20", "--sizes", *map(str, sizes), "--json", "--quiet"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    rows = {(r["model"], r["dataset_size"]): r for r in out["rows"]}
    fitted = {(s["model"], s["dataset_size"]) for s in out["skipped"]}
    uncalibrated = {(s["model"], s["dataset_size"]) for s in out["not_calibrated"]}
    for name in fittable_models():
        spec_rows = get_model_spec(name).min_rows
        for size in sizes:
            if size < spec_rows:
                assert (name, size) in fitted and (name, size) not in rows
                continue
            check_intervals(rows[name, size], calibrated=size > spec_rows)
            assert ((name, size) in uncalibrated) == (size == spec_rows)


def test_calibrate_table_on_a_users_data(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # A long folder name with hyphens: the note below is wrapped at 100 columns, and a
    # path of any length may be broken at a space or a hyphen (pytest-xdist's are longer).
    data = tmp_path / "the-pours-of-a-robot-recorded-on-a-long-afternoon"
    data.mkdir()
    save_datasets(make_paper_datasets(3), data)
    argv = ["calibrate", "--models", "gbr-ensemble", "--sizes", "10", "--data", str(data)]
    assert main([*argv, "--quiet"]) == 0
    text = capsys.readouterr().out
    note = re.sub(r"\s+", "", f"Scored on the 20 pours of {data}/test.csv.")
    assert note in re.sub(r"\s+", "", text), text
    line = next(ln for ln in text.splitlines() if ln.startswith("gbr-ensemble"))
    assert line.split()[1] == "10" and line.split()[-1] == "-"  # no NLL, no oracle column
    assert "oracle" not in text
    # The intervals' table: raw and calibrated coverage, then widths, at 80, 90 and 95 %.
    line = [ln for ln in text.splitlines() if ln.startswith("gbr-ensemble")][1]
    assert line.split()[:2] == ["gbr-ensemble", "10"] and len(line.split()) == 14
    assert line.split()[3::2][:3] == ["-"] * 3  # 10 pours: not calibrated
    assert "not calibrated:\n  gbr-ensemble on 10 pours: calibrating model" in text


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--models", "nope"], "--models must be among gp, "),
        (["--sizes", "7"], "--sizes must be among 40, 20, 10, 5; got 7"),
        (["--n-eval", "3"], "--n-eval must be"),
        (["--tolerance", "0"], "--tolerance must be"),
        (["--data", "nope"], "does not exist"),
    ],
)
def test_bad_values_are_one_line_and_exit_2(
    argv: list[str], words: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["calibrate", *argv, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("uamcts: error: ") and words in err, err
