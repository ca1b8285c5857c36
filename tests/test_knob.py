"""The MDE-quality knob (``uamcts.pouring.ranked_mde``), named plants and the ``knob`` and
``plants`` commands on small runs (``docs/model.md``, ``docs/plant.md``)."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import ndtri

from uamcts.cli import main
from uamcts.experiments.reproduce import ReproduceSettings
from uamcts.models import fit_model
from uamcts.pouring.data import make_paper_datasets
from uamcts.pouring.oracle import NominalPlantModel
from uamcts.pouring.plants import (
    DEFAULT_PLANT,
    PlantSpec,
    get_plant,
    plant_config,
    plant_names,
    register_plant,
    with_variability,
)
from uamcts.pouring.ranked_mde import KnobMDE, knob_spearman, noise_field
from uamcts.studies.knob import KnobSettings, knob_summary, run_knob


@pytest.fixture(scope="module")
def truth() -> NominalPlantModel:
    return NominalPlantModel(plant_config(DEFAULT_PLANT))


@pytest.fixture(scope="module")
def gp5():  # type: ignore[no-untyped-def]
    d = make_paper_datasets(0)
    return fit_model("gp", d.train[5].features(), d.train[5].targets(), seed=0)


# ------------------------------------------------------------------ plants


def test_named_plants_and_their_errors() -> None:
    assert DEFAULT_PLANT in plant_names()
    base = plant_config("table1")
    assert base == plant_config()  # today's calibration is the PlantConfig defaults
    low, steady = plant_config("table1-low"), plant_config("table1-steady")
    assert low.discharge_rel_std == pytest.approx(0.3 * base.discharge_rel_std)
    assert steady.glug_cap_rel_std == 0.0 and steady.alpha_std_rad == 0.0
    assert steady.level_noise_std_pct == base.level_noise_std_pct  # the camera stays
    with pytest.raises(ValueError, match="--plant must be one of table1"):
        get_plant("nope", "--plant")
    with pytest.raises(ValueError, match="scale must be in"):
        with_variability(base, 1.5)
    with pytest.raises(ValueError, match="registered already"):
        register_plant(PlantSpec("table1", "another", steady))


def test_reproduce_settings_id_unchanged_for_old_folders() -> None:
    """The fields added with named plants and the knob keep the id of older folders."""
    s = ReproduceSettings()
    ident = s.identity()
    assert ident["plant"] == DEFAULT_PLANT and ident["mde_rho"] is None
    # the ids of the defaults and of an oracle run before these fields existed
    assert s.identity_hash() == "decfd4990d38e05f"
    oracle = ReproduceSettings(iterations=1000, seconds=None, model="oracle")
    assert oracle.identity_hash() == "a54700788d4644d1"
    base = s.identity_hash()
    assert replace(s, plant="table1-low").identity_hash() != base
    assert replace(s, mde_rho=0.5).identity_hash() != base
    with pytest.raises(ValueError, match="plant must be one of"):
        ReproduceSettings(plant="nope")
    with pytest.raises(ValueError, match="mde_rho"):
        ReproduceSettings(mde_rho=1.5)
    with pytest.raises(ValueError, match="not"):
        ReproduceSettings(model="oracle", mde_rho=0.5)


# -------------------------------------------------------------------- knob


@given(st.integers(0, 2**64 - 1))
@settings(max_examples=25, deadline=None)
def test_noise_field_is_a_function_of_the_row(seed: int) -> None:
    Z = np.random.default_rng(0).uniform(0.0, 100.0, size=(50, 3))
    a = noise_field(Z, seed)
    assert np.array_equal(a, noise_field(Z.copy(), seed))
    assert np.array_equal(a[10:20], noise_field(Z[10:20], seed))  # row by row
    assert np.all(np.isfinite(a))
    assert not np.array_equal(a, noise_field(Z, (seed + 1) % 2**64))


def test_noise_field_is_standard_normal() -> None:
    z = noise_field(np.random.default_rng(1).uniform(size=(20_000, 3)), 7)
    assert abs(z.mean()) < 0.05 and abs(z.std() - 1.0) < 0.05


@pytest.mark.parametrize("rho", [0.0, 0.25, 0.5, 0.75, 1.0])
def test_knob_reaches_its_rho(gp5, truth, rho: float) -> None:  # type: ignore[no-untyped-def]
    knob = KnobMDE(gp5, rho, seed=3, truth=truth)
    assert knob_spearman(knob) == pytest.approx(rho, abs=0.05)


def test_knob_keeps_the_mean_and_the_model_s_scale(gp5, truth) -> None:  # type: ignore[no-untyped-def]
    knob = KnobMDE(gp5, 0.5, seed=3, truth=truth)
    Z = np.array([[10.0, 2.0, 0.5], [40.0, 1.75, 1.0], [70.0, 2.25, 0.1]])
    mean, mde = knob.predict_mean_mde(Z)
    _, gp_var = gp5.predict_mean_var(knob._ref)
    assert np.allclose(mean, gp5.predict_mean_var(Z)[0])
    assert np.all((mde >= gp_var.min() - 1e-9) & (mde <= gp_var.max() + 1e-9))
    again = KnobMDE(gp5, 0.5, seed=3, truth=truth).predict_mean_mde(Z)[1]
    assert np.array_equal(mde, again)  # deterministic
    # rho = 1 ranks the rows exactly by their true error
    exact = KnobMDE(gp5, 1.0, seed=3, truth=truth)
    ref = exact._ref
    m, v = exact.predict_mean_mde(ref)
    err = exact.true_error(ref, m)
    order = np.argsort(err, kind="stable")
    assert np.all(np.diff(v[order]) >= -1e-9)
    assert exact.r == 1.0  # not 2 sin(pi / 6) = 0.9999999999999999: no noise at all
    s = exact.score(ref, m)
    assert np.array_equal(s, ndtri(np.interp(err, exact._errors, exact._probs)))
    with pytest.raises(ValueError, match="rho"):
        KnobMDE(gp5, 1.2, truth=truth)


# ----------------------------------------------------------------- commands


def test_knob_study_small_run_resumes_and_checks_mcts(tmp_path: Path) -> None:
    s = KnobSettings(
        plants=("table1-steady",), rhos=(0.0, 1.0), trials=2, iterations=40, sizes=(5,)
    )
    out = tmp_path / "knob"
    summary = run_knob(s, out, progress=False, say=lambda m: None)
    assert summary["all_mcts_identical"] is True
    assert (out / "knob.md").exists() and (out / "knob_summary.json").exists()
    rows = summary["rows"]
    assert [r["rho"] for r in rows] == [0.0, 1.0]
    assert rows[1]["measured_rho"]["reference"] == pytest.approx(1.0)
    assert set(rows[0]["vs_mcts"]) == set(s.planners) - {"mcts"}
    # resuming runs nothing new and gives the same summary; the summary only reads
    again = run_knob(s, out, progress=False, say=lambda m: None)
    assert again["rows"] == rows
    assert knob_summary(s, out)["rows"] == rows
    with pytest.raises(ValueError, match="other settings"):
        run_knob(replace(s, iterations=41), out, progress=False, say=lambda m: None)
    # MCTS's check compares the trials every rho has; none in common is not "identical"
    for f in (out / "table1-steady" / "rho-1").glob("results.jsonl"):
        f.write_text("")
    checked = knob_summary(s, out)
    assert checked["mcts_identical"][0]["identical"] is None
    assert checked["all_mcts_identical"] is False


def test_knob_and_plants_bad_input(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["knob", "--rhos", "1.5", "--out", "/tmp/never-written"]) == 2
    assert "rhos" in capsys.readouterr().err
    assert not Path("/tmp/never-written").exists()
    assert main(["knob", "--planners", "ua-mcts-1", "--out", "/tmp/never-written"]) == 2
    assert "must include 'mcts'" in capsys.readouterr().err
    assert main(["plants", "--trials", "0"]) == 2
    assert "--trials must be an integer in [1, 100000]" in capsys.readouterr().err
    assert main(["reproduce", "--mde-rho", "2", "--out", "/tmp/never-written"]) == 2
    assert "--mde-rho" in capsys.readouterr().err


def test_plants_command_json(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(
        [
            "plants",
            "--plants",
            "table1-steady",
            "--data-seeds",
            "1",
            "--trials",
            "2",
            "--iterations",
            "30",
            "--pours",
            "5",
            "--repeats",
            "3",
            "--json",
            "--quiet",
        ]
    )
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    (row,) = doc["plants"]
    assert row["plant"] == "table1-steady"
    assert row["pour_spread"]["mean_std"] == pytest.approx(0.0, abs=1e-9)  # no variability
    assert set(row["table1"]) == {"gp", "gp-paper"}
    assert all(v > 0 for v in row["table1"]["gp"].values())
    assert row["oracle_mcts"]["trials"] == 2
