"""The models beside the GP (gp-paper, gp-ensemble, gbr-ensemble, gp-error, gp-hetero):
the interface and batched shapes, saving and loading bit for bit, tampered files,
determinism, data too small, and a planner on each (``docs/model.md``)."""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from sklearn.ensemble import GradientBoostingRegressor

import uamcts
from uamcts.models import (
    MDE_KINDS,
    GBREnsemble,
    GPEnsemble,
    GPErrorModel,
    GPModel,
    HeteroscedasticGP,
    ModelFileError,
    UncertainRegressor,
    fit_model,
    load_model,
    mde_function,
    model_from_dict,
    model_names,
)
from uamcts.models._support import bootstrap_indices
from uamcts.models.ensemble import GPMeans
from uamcts.models.fileformat import document_text, make_document
from uamcts.pouring.data import make_paper_datasets
from uamcts.pouring.problem import PouringProblem, PouringProblemConfig

NEW = ("gp-paper", "gp-ensemble", "gbr-ensemble", "gp-error", "gp-hetero")
CLASSES = {
    "gp-paper": GPModel,
    "gp-ensemble": GPEnsemble,
    "gbr-ensemble": GBREnsemble,
    "gp-error": GPErrorModel,
    "gp-hetero": HeteroscedasticGP,
}


@pytest.fixture(scope="module")
def data() -> Any:
    return make_paper_datasets(0)


@pytest.fixture(scope="module")
def models(data: Any) -> dict[str, Any]:
    logging.getLogger("uamcts").setLevel(logging.ERROR)
    ds = data.train[10]
    return {name: fit_model(name, ds.features(), ds.targets(), seed=0) for name in NEW}


@pytest.fixture(scope="module")
def Z(data: Any) -> np.ndarray:
    rows = np.vstack([data.test.features(), data.train[40].features()])
    return np.vstack([rows, rows[:20] + np.array([5.0, 0.1, 0.3])])  # 80 rows, some off the data


def test_every_new_model_is_registered_with_a_fit() -> None:
    names = model_names()
    assert names[0] == "gp"
    for name in NEW:
        assert name in names


@pytest.mark.parametrize("name", NEW)
def test_protocol_and_batched_shapes(name: str, models: dict[str, Any], Z: np.ndarray) -> None:
    model = models[name]
    assert isinstance(model, CLASSES[name]) and isinstance(model, UncertainRegressor)
    assert model.n_features == 3
    assert set(model.mde_kinds) <= set(MDE_KINDS) and "variance" in model.mde_kinds
    for n in (1, 7, 60):
        mean, var = model.predict_mean_var(Z[:n], check_input=False)
        assert mean.shape == var.shape == (n,)
        assert np.all(np.isfinite(mean)) and np.all(var >= 0.0)
    mean, var, prior = model.predict_mean_var_prior(Z)
    for mde in model.mde_kinds:
        m, e = model.predict_mean_mde(Z, mde, check_input=False)
        assert np.array_equal(m, mean)
        assert np.array_equal(e, mde_function(mde)(var, prior))
        assert np.array_equal(model.predict_mean_mde(Z, mde)[1], e)
    if "normalized" in model.mde_kinds:
        norm = model.predict_mean_mde(Z, "normalized")[1]
        assert np.all((norm >= 0.0) & (norm <= 1.0))
    # one call for many rows = one call per row
    single = np.array([model.predict_mean_var(Z[i : i + 1])[0][0] for i in range(10)])
    np.testing.assert_allclose(single, mean[:10], rtol=1e-12, atol=1e-9)
    with pytest.raises(ValueError, match=r"Z must have shape \(any, 3\)"):
        model.predict_mean_var(Z[:, :2])
    with pytest.raises(ValueError, match="finite"):
        model.predict_mean_var(np.array([[np.nan, 2.0, 1.0]]))


@pytest.mark.parametrize("name", NEW)
def test_save_load_round_trip_is_bit_for_bit(
    name: str, models: dict[str, Any], Z: np.ndarray, tmp_path: Path
) -> None:
    model = models[name]
    path = tmp_path / f"{name}.json"
    model.save(path)
    loaded = load_model(path)
    assert type(loaded) is type(model)
    for a, b in zip(model.predict_mean_var_prior(Z), loaded.predict_mean_var_prior(Z), strict=True):
        assert np.array_equal(a, b)
    assert document_text(loaded.to_dict()) == path.read_text()
    assert model_from_dict(json.loads(path.read_text())).to_dict() == model.to_dict()


@pytest.mark.parametrize("name", NEW)
def test_a_tampered_file_is_refused(name: str, models: dict[str, Any], tmp_path: Path) -> None:
    text = document_text(models[name].to_dict())
    doc = json.loads(text)
    # change one number deep in the content without updating the checksum
    flat = json.dumps(doc["content"])
    digit = next(i for i, ch in enumerate(flat) if ch in "123456789" and flat[i - 1] == ".")
    changed = flat[:digit] + ("1" if flat[digit] != "1" else "2") + flat[digit + 1 :]
    doc["content"] = json.loads(changed)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(ModelFileError, match="checksum mismatch"):
        load_model(path)
    path.write_text(text[: len(text) // 2])
    with pytest.raises(ModelFileError, match="not valid JSON"):
        load_model(path)


@pytest.mark.parametrize("name", NEW)
def test_fits_are_deterministic_for_a_seed(name: str, data: Any, models: dict[str, Any]) -> None:
    ds = data.train[10]
    again = fit_model(name, ds.features(), ds.targets(), seed=0)
    assert again.to_dict() == models[name].to_dict()


def test_another_seed_gives_other_resamples(data: Any, models: dict[str, Any]) -> None:
    ds = data.train[10]
    other = fit_model("gbr-ensemble", ds.features(), ds.targets(), seed=1)
    assert other.to_dict() != models["gbr-ensemble"].to_dict()
    assert not np.array_equal(bootstrap_indices(10, 5, 0), bootstrap_indices(10, 5, 1))


@pytest.mark.parametrize("name", ["gp-ensemble", "gbr-ensemble", "gp-error", "gp-hetero"])
def test_too_small_data_is_refused_naming_model_and_minimum(name: str, data: Any) -> None:
    ds = data.train[5]
    with pytest.raises(ValueError, match=rf"model '{name}' needs at least 10 rows of data .*got 5"):
        fit_model(name, ds.features(), ds.targets())


def test_gp_paper_is_the_gp_without_our_preprocessing(models: dict[str, Any]) -> None:
    gp = models["gp-paper"]
    p = gp.get_params()
    assert (p["noise"], p["normalize_y"], p["scale_features"]) == ("none", False, False)
    assert p["kernel"] == "dotproduct+rq" and p["n_restarts_optimizer"] == 0
    assert gp.noise_variance_ == 0.0
    np.testing.assert_array_equal(gp.x_scale_, np.ones(3))


def test_gbr_ensemble_predicts_like_scikit_learn(data: Any, models: dict[str, Any], Z) -> None:
    ds = data.train[10]
    X, y = ds.features(), ds.targets()
    ref = np.array(
        [
            GradientBoostingRegressor(random_state=m).fit(X[idx], y[idx]).predict(Z)
            for m, idx in enumerate(bootstrap_indices(10, 5, 0))
        ]
    )
    got = models["gbr-ensemble"].member_predictions(Z)
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-10)
    mean, var = models["gbr-ensemble"].predict_mean_var(Z)
    np.testing.assert_allclose(mean, ref.mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(var, ref.var(axis=0, ddof=1), rtol=1e-9, atol=1e-12)


def test_gbr_file_with_a_cycle_is_refused(models: dict[str, Any]) -> None:
    doc = models["gbr-ensemble"].to_dict()
    content = doc["content"]
    tree = content["members"][0]["trees"][0]
    tree["left"][0] = 0  # the root its own child
    bad = make_document(doc["format"], doc["format_version"], content)
    with pytest.raises(ModelFileError, match=r"trees\[0\]: a node's children must both be -1"):
        model_from_dict(bad, "bad.json")


def test_gp_ensemble_is_the_spread_of_its_members(models: dict[str, Any], Z) -> None:
    ens = models["gp-ensemble"]
    means = np.array([m.predict_mean_var(Z)[0] for m in ens.members_])
    np.testing.assert_allclose(GPMeans(ens.members_)(Z), means, rtol=1e-12, atol=1e-9)
    mean, var, prior = ens.predict_mean_var_prior(Z)
    np.testing.assert_allclose(mean, means.mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(var, means.var(axis=0, ddof=1), rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(prior, np.maximum(var, ens.target_variance_))
    # members are fitted on distinct rows of their resamples
    assert all(len(np.unique(m.X_train_, axis=0)) == len(m.X_train_) for m in ens.members_)
    np.testing.assert_allclose(ens.predict_observation_var(Z), var + ens.noise_variance_)


def test_gp_error_mde_is_the_second_gps_absolute_error(models: dict[str, Any], Z) -> None:
    model = models["gp-error"]
    assert model.mde_kinds == ("variance", "std")
    mean, std = model.predict_mean_mde(Z, "std")
    np.testing.assert_allclose(mean, model.mean_model_.predict_mean_var(Z)[0], rtol=1e-12)
    err = np.maximum(model.error_model_.predict_mean_var(Z)[0], 0.0)
    np.testing.assert_allclose(std, err, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(model.predict_observation_var(Z), math.pi / 2 * std**2)
    with pytest.raises(ValueError, match="mde must be one of 'variance', 'std'"):
        model.predict_mean_mde(Z, "normalized")


def test_gp_hetero_adds_a_noise_of_the_predicted_step(models: dict[str, Any], Z) -> None:
    model = models["gp-hetero"]
    c = model.noise_coefficients_
    assert c.shape == (3,) and np.all(c >= 0.0)
    mean, var, prior = model.predict_mean_var_prior(Z)
    gp_mean, gp_var, gp_prior = model.gp_.predict_mean_var_prior(Z)
    step = np.abs(mean - Z[:, 0])
    noise = c[0] + c[1] * step + c[2] * step**2
    np.testing.assert_array_equal(mean, gp_mean)
    np.testing.assert_allclose(var, gp_var + noise, rtol=1e-12)
    np.testing.assert_allclose(prior, gp_prior + noise, rtol=1e-12)
    assert np.array_equal(model.predict_observation_var(Z), var)


@pytest.mark.parametrize("name", NEW)
def test_a_planner_runs_on_each_model(name: str, models: dict[str, Any]) -> None:
    task = PouringProblem(models[name], PouringProblemConfig(x_ref=50))
    planner = uamcts.make_planner("ua-mcts-1", task, iterations=200, seconds=None, rng=0)
    action = planner.plan([0.0])
    assert action is not None
