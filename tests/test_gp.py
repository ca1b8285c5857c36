"""Tests of the GP model (uamcts.models.gp): predictor, MDE, save/load, validation."""

from __future__ import annotations

import hashlib
import json
import logging
import math
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.gaussian_process import GaussianProcessRegressor

from uamcts.models import UncertainRegressor
from uamcts.models.gp import (
    FORMAT_VERSION,
    KERNELS,
    NOISE_MODES,
    GPModel,
    ModelFileError,
)
from uamcts.models.mde import MDE_KINDS, mde_function

RTOL = 1e-9  # required agreement with scikit-learn


def make_data(n: int, seed: int, noise_sd: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Synthetic pours: level (%), rotation (rad), duration (s) -> next level (%)."""
    rng = np.random.default_rng(seed)
    level = rng.uniform(0.0, 60.0, n)
    alpha = rng.uniform(0.5, 2.0, n)
    dur = rng.uniform(0.5, 3.0, n)
    flow = 12.0 * (1.0 - np.exp(-(alpha - 0.3))) * dur + 2.0 * np.sin(2.0 * alpha)
    y = level + flow + rng.normal(0.0, noise_sd, n)
    return np.column_stack([level, alpha, dur]), y


def query_rows(X: np.ndarray, m: int, seed: int) -> np.ndarray:
    """Random rows over (and a little beyond) the training box, the training rows, and
    rows very close to them."""
    rng = np.random.default_rng(seed)
    box = np.column_stack(
        [rng.uniform(-10.0, 100.0, m), rng.uniform(0.0, 2.5, m), rng.uniform(0.0, 3.5, m)]
    )
    near = X + rng.normal(0.0, 1e-3, X.shape)
    return np.vstack([box, X, near])


def max_rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / np.abs(b)))


def sklearn_mean_var(model: GPModel, Z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    mean, std = model.to_sklearn().predict(model.transform(Z), return_std=True)
    return mean, std**2


@pytest.fixture(scope="module")
def fitted() -> tuple[GPModel, np.ndarray, np.ndarray]:
    X, y = make_data(20, seed=3)
    return GPModel(n_restarts_optimizer=2).fit(X, y), X, y


# ------------------------------------------------------------ predictor vs sklearn


@pytest.mark.parametrize("n", [5, 10, 20, 40])
def test_predictor_matches_sklearn(n: int) -> None:
    X, y = make_data(n, seed=n)
    model = GPModel(n_restarts_optimizer=2).fit(X, y)
    Z = query_rows(X, 200, seed=100 + n)
    mean, var = model.predict_mean_var(Z)
    sk_mean, sk_var = sklearn_mean_var(model, Z)
    assert mean.shape == var.shape == (Z.shape[0],)
    assert max_rel(mean, sk_mean) <= RTOL
    assert max_rel(var, sk_var) <= RTOL
    # single rows (the rollout step) give the same numbers as sklearn and as the batch
    for i in range(0, Z.shape[0], 17):
        m1, v1 = model.predict_mean_var(Z[i : i + 1])
        assert m1.shape == v1.shape == (1,)
        assert max_rel(m1, sk_mean[i : i + 1]) <= RTOL
        assert max_rel(v1, sk_var[i : i + 1]) <= RTOL
        np.testing.assert_allclose(v1, var[i : i + 1], rtol=RTOL)
    # the log marginal likelihood computed from our own Cholesky factor agrees too
    sk = model.to_sklearn(include_noise=True)
    assert model.log_marginal_likelihood_value_ == pytest.approx(
        sk.log_marginal_likelihood_value_, rel=1e-9
    )


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("noise", NOISE_MODES)
@pytest.mark.parametrize("include_noise", [False, True])
def test_predictor_matches_sklearn_every_setting(
    kernel: str, noise: str, include_noise: bool
) -> None:
    X, y = make_data(12, seed=7)
    model = GPModel(
        kernel=kernel, noise=noise, include_noise=include_noise, n_restarts_optimizer=1
    ).fit(X, y)
    Z = query_rows(X, 100, seed=8)
    mean, var, prior = model.predict_mean_var_prior(Z)
    sk_mean, sk_var = sklearn_mean_var(model, Z)
    assert max_rel(mean, sk_mean) <= RTOL
    # without a noise term the variance vanishes at the training rows, where a relative
    # comparison is meaningless; elsewhere it must agree to RTOL
    np.testing.assert_allclose(var, sk_var, rtol=RTOL, atol=1e-12 * float(prior.max()))
    if noise != "none":
        assert max_rel(var, sk_var) <= RTOL


def test_fitted_optimizer_estimator_agrees_with_latent_and_noisy_variance() -> None:
    X, y = make_data(15, seed=11)
    latent = GPModel(n_restarts_optimizer=1).fit(X, y)
    noisy = GPModel(n_restarts_optimizer=1, include_noise=True).fit(X, y)
    Z = query_rows(X, 50, seed=12)
    m0, v0 = latent.predict_mean_var(Z)
    m1, v1 = noisy.predict_mean_var(Z)
    assert latent.noise_variance_ > 0.0
    np.testing.assert_allclose(m0, m1, rtol=1e-12)
    np.testing.assert_allclose(v1 - v0, latent.noise_variance_, rtol=1e-6)
    # the WhiteKernel variant of the sklearn estimator reports the noisy variance
    sk_mean, sk_std = latent.to_sklearn(include_noise=True).predict(
        latent.transform(Z), return_std=True
    )
    assert max_rel(v1, sk_std**2) <= RTOL
    assert max_rel(m0, sk_mean) <= RTOL


def test_fixed_noise_is_not_optimised() -> None:
    X, y = make_data(10, seed=5)
    model = GPModel(noise="fixed", noise_level=2.5, n_restarts_optimizer=0).fit(X, y)
    assert model.noise_variance_ == pytest.approx(2.5, rel=1e-12)
    assert GPModel(noise="none", n_restarts_optimizer=0).fit(X, y).noise_variance_ == 0.0


def test_empty_batch() -> None:
    model = GPModel(n_restarts_optimizer=0).fit(*make_data(6, seed=1))
    mean, var = model.predict_mean_var(np.empty((0, 3)))
    assert mean.shape == var.shape == (0,)


def test_fit_is_reproducible() -> None:
    X, y = make_data(10, seed=2)
    a = GPModel(n_restarts_optimizer=3, random_state=4).fit(X, y)
    b = GPModel(n_restarts_optimizer=3, random_state=4).fit(X, y)
    assert a.hyperparameters_ == b.hyperparameters_
    Z = query_rows(X, 20, seed=3)
    assert np.array_equal(a.predict_mean_var(Z)[1], b.predict_mean_var(Z)[1])


def test_implements_protocol_and_sklearn_api(
    fitted: tuple[GPModel, np.ndarray, np.ndarray],
) -> None:
    model, X, y = fitted
    assert isinstance(model, UncertainRegressor)
    assert model.n_features == 3
    mean, std = model.predict(X[:4], return_std=True)
    np.testing.assert_allclose(std**2, model.predict_mean_var(X[:4])[1], rtol=1e-15)
    assert np.array_equal(model.predict(X[:4]), mean)
    assert model.score(X, y) > 0.95
    assert clone(model).get_params() == model.get_params()


def test_constant_feature_column_is_not_divided_by_zero() -> None:
    X, y = make_data(8, seed=9)
    X[:, 1] = 1.25  # every pour at the same rotation
    model = GPModel(n_restarts_optimizer=0).fit(X, y)
    assert model.x_scale_[1] == 1.0
    mean, var = model.predict_mean_var(X)
    assert np.all(np.isfinite(mean)) and np.all(np.isfinite(var))


# --------------------------------------------------------------------------- MDE


def test_mde_transforms_by_hand(fitted: tuple[GPModel, np.ndarray, np.ndarray]) -> None:
    model, X, _ = fitted
    Z = query_rows(X, 60, seed=21)
    mean, var, prior = model.predict_mean_var_prior(Z)
    # prior variance k(z, z) of DotProduct + RationalQuadratic: sigma_0^2 + |z|^2 + 1
    zs = (Z - model.x_mean_) / model.x_scale_
    hp = model.hyperparameters_
    by_hand = model.y_scale_**2 * (hp.sigma_0**2 + np.sum(zs**2, axis=1) + 1.0)
    np.testing.assert_allclose(prior, by_hand, rtol=1e-12)
    sk_diag = model.to_sklearn().kernel_.diag(model.transform(Z)) * model.y_scale_**2
    np.testing.assert_allclose(prior, sk_diag, rtol=1e-12)

    m_var, mde_var = model.predict_mean_mde(Z, mde="variance")
    m_std, mde_std = model.predict_mean_mde(Z, mde="std")
    m_nrm, mde_nrm = model.predict_mean_mde(Z, mde="normalized")
    for m in (m_var, m_std, m_nrm):
        assert np.array_equal(m, mean)
    assert np.array_equal(mde_var, var)
    assert np.array_equal(mde_std, np.sqrt(var))
    np.testing.assert_allclose(mde_std**2, var, rtol=1e-14)
    np.testing.assert_allclose(mde_nrm, var / by_hand, rtol=1e-12)
    assert np.all(mde_nrm >= 0.0) and np.all(mde_nrm <= 1.0)
    # default is the paper's MDE, the variance
    assert np.array_equal(model.predict_mean_mde(Z)[1], var)


def test_mde_function() -> None:
    var = np.array([0.0, 1.0, 4.0])
    prior = np.array([2.0, 2.0, 8.0])
    np.testing.assert_array_equal(mde_function("variance")(var, prior), var)
    np.testing.assert_array_equal(mde_function("std")(var, prior), [0.0, 1.0, 2.0])
    np.testing.assert_array_equal(mde_function("normalized")(var, prior), [0.0, 0.5, 0.5])
    assert set(MDE_KINDS) == {"variance", "std", "normalized"}


@pytest.mark.parametrize("bad", ["var", "Variance", ""])
def test_unknown_mde_name_lists_allowed(
    bad: str, fitted: tuple[GPModel, np.ndarray, np.ndarray]
) -> None:
    with pytest.raises(ValueError, match="mde must be one of") as info:
        mde_function(bad)
    for name in MDE_KINDS:
        assert repr(name) in str(info.value)
    model, X, _ = fitted
    with pytest.raises(ValueError, match="mde must be one of"):
        model.predict_mean_mde(X, mde=bad)
    with pytest.raises(TypeError, match="mde must be one of"):
        mde_function(3)  # type: ignore[arg-type]


def test_variance_small_near_data_and_grows_away(
    fitted: tuple[GPModel, np.ndarray, np.ndarray],
) -> None:
    model, X, _ = fitted
    _, var_train = model.predict_mean_var(X)
    centre = X.mean(axis=0)
    spread = X.std(axis=0)
    far = centre + np.array([[3.0], [4.0], [6.0]]) * spread  # 3, 4, 6 std away
    _, var_far = model.predict_mean_var(far)
    assert var_train.max() < var_far.min()
    assert np.all(np.diff(var_far) > 0.0)
    # along a ray leaving the data the normalized MDE rises towards 1
    ray = centre + np.linspace(2.0, 10.0, 6)[:, None] * spread
    _, nrm = model.predict_mean_mde(ray, mde="normalized")
    assert np.all(np.diff(nrm) > 0.0)
    _, nrm_train = model.predict_mean_mde(X, mde="normalized")
    assert nrm_train.max() < nrm.min()


def test_noise_free_model_interpolates() -> None:
    X, y = make_data(10, seed=4)
    model = GPModel(noise="none", n_restarts_optimizer=1).fit(X, y)
    mean, var = model.predict_mean_var(X)
    np.testing.assert_allclose(mean, y, atol=1e-4)
    assert var.max() < 1e-4


# --------------------------------------------------------------------- save/load


def canonical_sha256(doc: dict[str, Any]) -> str:
    """The checksum rule documented in docs/model.md, implemented independently."""
    body = {k: v for k, v in doc.items() if k != "sha256"}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode("ascii")).hexdigest()


def test_save_load_round_trip_is_exact(
    tmp_path: Path, fitted: tuple[GPModel, np.ndarray, np.ndarray], monkeypatch: Any
) -> None:
    model, X, _ = fitted
    path = model.save(tmp_path / "gp.json")

    # loading must not optimise anything
    def no_optimisation(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("load re-optimised the hyperparameters")

    monkeypatch.setattr(GaussianProcessRegressor, "_constrained_optimization", no_optimisation)
    loaded = GPModel.load(path)
    Z = query_rows(X, 100, seed=31)
    for a, b in zip(model.predict_mean_var_prior(Z), loaded.predict_mean_var_prior(Z), strict=True):
        assert np.array_equal(a, b)
    m1, v1 = loaded.predict_mean_var(Z[:1])
    assert np.array_equal(m1, model.predict_mean_var(Z[:1])[0])
    assert np.array_equal(v1, model.predict_mean_var(Z[:1])[1])
    assert loaded.hyperparameters_ == model.hyperparameters_
    assert loaded.get_params() == model.get_params()
    assert loaded.fit_warnings_ == model.fit_warnings_
    assert loaded.log_marginal_likelihood_value_ == model.log_marginal_likelihood_value_
    assert np.array_equal(loaded.X_train_, model.X_train_)
    # the loaded model rebuilds the sklearn estimator (optimizer=None) and agrees with it
    sk = loaded.to_sklearn()
    assert sk.optimizer is None
    sk_mean, sk_std = sk.predict(loaded.transform(Z), return_std=True)
    assert max_rel(loaded.predict_mean_var(Z)[0], sk_mean) <= RTOL
    assert max_rel(loaded.predict_mean_var(Z)[1], sk_std**2) <= RTOL
    # saving is deterministic and the file carries version and a valid checksum
    again = loaded.save(tmp_path / "again.json")
    assert again.read_bytes() == path.read_bytes()
    doc = json.loads(path.read_text())
    assert doc["format_version"] == FORMAT_VERSION
    assert doc["sha256"] == canonical_sha256(doc)


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("noise", NOISE_MODES)
def test_save_load_every_setting(tmp_path: Path, kernel: str, noise: str) -> None:
    X, y = make_data(8, seed=13)
    model = GPModel(kernel=kernel, noise=noise, include_noise=True, n_restarts_optimizer=0)
    model.fit(X, y)
    loaded = GPModel.load(model.save(tmp_path / "m.json"))
    Z = query_rows(X, 30, seed=14)
    assert np.array_equal(model.predict_mean_var(Z)[1], loaded.predict_mean_var(Z)[1])
    assert loaded.noise_variance_ == model.noise_variance_


def test_save_unfitted_raises(tmp_path: Path) -> None:
    with pytest.raises(NotFittedError):
        GPModel().save(tmp_path / "x.json")


Mutator = Callable[[dict[str, Any]], None]


def _set(path: tuple[Any, ...], value: Any) -> Mutator:
    def mutate(doc: dict[str, Any]) -> None:
        node: Any = doc
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value

    return mutate


def _delete(path: tuple[Any, ...]) -> Mutator:
    def mutate(doc: dict[str, Any]) -> None:
        node: Any = doc
        for key in path[:-1]:
            node = node[key]
        del node[path[-1]]

    return mutate


C = "content"
# (mutation, expected words in the message); the checksum is recomputed afterwards so that
# the content check itself is exercised, not only the checksum
CONTENT_CASES: dict[str, tuple[Mutator, str]] = {
    "missing training": (_delete((C, "training")), "missing key(s) 'training'"),
    "missing y": (_delete((C, "training", "y")), "content.training is missing key(s) 'y'"),
    "missing setting": (_delete((C, "settings", "kernel")), "missing key(s) 'kernel'"),
    "missing hyperparameter": (
        _delete((C, "hyperparameters", "length_scale")),
        "missing key(s) 'length_scale'",
    ),
    "extra key": (_set((C, "scaling", "z_mean"), 1.0), "unexpected key(s) 'z_mean'"),
    "content not object": (_set((C,), [1, 2]), "content must be a JSON object"),
    "string in X": (_set((C, "training", "X", 0, 1), "1.0"), "content.training.X"),
    "bool in y": (_set((C, "training", "y", 0), True), "content.training.y"),
    "string y_scale": (_set((C, "scaling", "y_scale"), "2"), "content.scaling.y_scale"),
    "bad normalize_y": (_set((C, "settings", "normalize_y"), "yes"), "normalize_y"),
    "bad kernel name": (_set((C, "settings", "kernel"), "rbf"), "kernel must be one of"),
    "bad restarts": (_set((C, "settings", "n_restarts_optimizer"), -1), "n_restarts_optimizer"),
    "ragged X": (_set((C, "training", "X", 0), [1.0, 2.0]), "different lengths"),
    "short y": (_set((C, "training", "y"), [1.0, 2.0]), "content.training.y must have shape"),
    "x_mean shape": (_set((C, "scaling", "x_mean"), [0.0, 0.0]), "content.scaling.x_mean"),
    "one row": (_set((C, "training", "X"), [[1.0, 2.0, 3.0]]), "at least 2 rows"),
    "overflow number": (_set((C, "training", "X", 2, 0), 1e999), "finite"),
    "zero length scale": (
        _set((C, "hyperparameters", "length_scale"), 0.0),
        "content.hyperparameters.length_scale must be > 0",
    ),
    "negative rq alpha": (
        _set((C, "hyperparameters", "rq_alpha"), -2.0),
        "content.hyperparameters.rq_alpha must be > 0",
    ),
    "negative noise": (
        _set((C, "hyperparameters", "white_noise"), -1e-3),
        "content.hyperparameters.white_noise must be > 0",
    ),
    "zero x_scale": (_set((C, "scaling", "x_scale", 0), 0.0), "x_scale must be > 0"),
    "warnings not strings": (_set((C, "fit_warnings"), [1]), "fit_warnings"),
}


@pytest.fixture()
def saved(tmp_path: Path, fitted: tuple[GPModel, np.ndarray, np.ndarray]) -> Path:
    return fitted[0].save(tmp_path / "model.json")


def _expect_file_error(path: Path, words: str) -> ModelFileError:
    with pytest.raises(ModelFileError) as info:
        GPModel.load(path)
    message = str(info.value)
    assert str(path) in message
    assert words in message
    assert isinstance(info.value, ValueError)
    return info.value


@pytest.mark.parametrize("case", sorted(CONTENT_CASES))
def test_load_rejects_malformed_content(saved: Path, case: str) -> None:
    mutate, words = CONTENT_CASES[case]
    doc = json.loads(saved.read_text())
    mutate(doc)
    doc["sha256"] = canonical_sha256(doc)
    saved.write_text(json.dumps(doc))
    _expect_file_error(saved, words)


def test_load_rejects_tampered_file(saved: Path) -> None:
    doc = json.loads(saved.read_text())
    doc["content"]["training"]["y"][0] += 0.5  # checksum left as it was
    saved.write_text(json.dumps(doc))
    _expect_file_error(saved, "checksum mismatch")
    doc = json.loads(saved.read_text())
    doc["sha256"] = "0" * 64
    doc["content"]["training"]["y"][0] -= 0.5
    saved.write_text(json.dumps(doc))
    _expect_file_error(saved, "checksum mismatch")


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("{not json", "not valid JSON"),
        ("", "not valid JSON"),
        ('{"a": NaN}', "non-finite number 'NaN'"),
        ('{"a": 1, "a": 2}', "duplicate key 'a'"),
        ("[1, 2, 3]", "top level must be a JSON object"),
        ('{"format": "uamcts.models.gp.GPModel"}', "missing key(s)"),
    ],
)
def test_load_rejects_non_model_json(tmp_path: Path, text: str, words: str) -> None:
    path = tmp_path / "bad.json"
    path.write_text(text)
    _expect_file_error(path, words)


def test_load_rejects_nan_inside_content(saved: Path) -> None:
    text = saved.read_text()
    doc = json.loads(text)
    old = json.dumps(doc["content"]["scaling"]["y_mean"])
    saved.write_text(text.replace(f'"y_mean": {old}', '"y_mean": NaN'))
    _expect_file_error(saved, "non-finite number 'NaN'")


def test_load_rejects_non_utf8(tmp_path: Path) -> None:
    path = tmp_path / "bin.json"
    path.write_bytes(b"\xff\xfe\x00garbage")
    _expect_file_error(path, "not UTF-8")


def test_load_rejects_unknown_version_and_format(saved: Path) -> None:
    doc = json.loads(saved.read_text())
    doc["format_version"] = FORMAT_VERSION + 1
    doc["sha256"] = canonical_sha256(doc)
    saved.write_text(json.dumps(doc))
    _expect_file_error(saved, f"unsupported format_version {FORMAT_VERSION + 1}")
    doc["format_version"] = "1"
    saved.write_text(json.dumps(doc))
    _expect_file_error(saved, "format_version must be an integer")
    doc["format_version"] = FORMAT_VERSION
    doc["format"] = "something.else"
    saved.write_text(json.dumps(doc))
    _expect_file_error(saved, "format must be")


def test_load_missing_file_is_os_error(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        GPModel.load(tmp_path / "nope.json")


# -------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    ("params", "exc", "words"),
    [
        ({"kernel": "rbf"}, ValueError, "kernel must be one of 'dotproduct+rq'"),
        ({"kernel": 1}, TypeError, "kernel must be one of"),
        ({"noise": "gaussian"}, ValueError, "noise must be one of 'white', 'fixed', 'none'"),
        ({"noise_level": 0.0}, ValueError, "noise_level must be > 0"),
        ({"noise_level": -1.0}, ValueError, "noise_level must be > 0"),
        ({"noise_level": math.nan}, ValueError, "noise_level must be a finite number"),
        ({"noise_level": "1"}, TypeError, "noise_level must be a real number"),
        ({"noise_level": 1e5}, ValueError, "noise_level must be in noise_bounds"),
        ({"noise_bounds": (1.0,)}, ValueError, "noise_bounds must be a pair"),
        ({"noise_bounds": "ab"}, TypeError, "noise_bounds must be a pair"),
        ({"noise_bounds": (0.0, 1.0)}, ValueError, "noise_bounds[0] must be > 0"),
        ({"noise_bounds": (1.0, 0.5)}, ValueError, "noise_bounds[1] must be > 1"),
        ({"normalize_y": 1}, TypeError, "normalize_y must be a bool"),
        ({"n_restarts_optimizer": -1}, ValueError, "n_restarts_optimizer must be an integer in"),
        ({"n_restarts_optimizer": 2.0}, TypeError, "n_restarts_optimizer must be an integer"),
        ({"random_state": None}, TypeError, "random_state must be an integer"),
        ({"random_state": -3}, ValueError, "random_state must be an integer in [0, "),
        ({"scale_features": "no"}, TypeError, "scale_features must be a bool"),
        ({"include_noise": None}, TypeError, "include_noise must be a bool"),
    ],
)
def test_constructor_validation(params: dict[str, Any], exc: type[Exception], words: str) -> None:
    with pytest.raises(exc) as info:
        GPModel(**params)
    assert words in str(info.value)


def test_fixed_noise_level_need_not_lie_in_bounds() -> None:
    GPModel(noise="fixed", noise_level=1e6)  # bounds only matter for noise="white"


def test_set_params_is_validated_at_fit() -> None:
    X, y = make_data(6, seed=1)
    model = GPModel().set_params(n_restarts_optimizer=-2)
    with pytest.raises(ValueError, match="n_restarts_optimizer"):
        model.fit(X, y)


@pytest.mark.parametrize(
    ("X", "y", "words"),
    [
        (np.ones(5), np.ones(5), "X must be a 2-d array"),
        (np.ones((1, 3)), np.ones(1), "X must have at least 2 rows"),
        (np.ones((4, 0)), np.ones(4), "X must have at least 1 column"),
        (np.array([[1.0, np.nan, 2.0], [1.0, 2.0, 3.0]]), np.ones(2), "X must contain only finite"),
        (np.array([[1.0, np.inf, 2.0], [1.0, 2.0, 3.0]]), np.ones(2), "X must contain only finite"),
        (np.ones((3, 3)), np.ones(4), "y must have shape (3)"),
        (np.ones((3, 3)), np.ones((3, 1)), "y must have shape (3)"),
        (np.ones((3, 3)), np.array([1.0, np.nan, 2.0]), "y must contain only finite"),
    ],
)
def test_fit_input_validation(X: np.ndarray, y: np.ndarray, words: str) -> None:
    with pytest.raises(ValueError) as info:
        GPModel().fit(X, y)
    assert words in str(info.value)


def test_fit_rejects_non_numeric() -> None:
    with pytest.raises(TypeError, match="X must be an array of real numbers"):
        GPModel().fit([["a", "b", "c"], ["d", "e", "f"]], [1.0, 2.0])


def test_predict_input_validation(fitted: tuple[GPModel, np.ndarray, np.ndarray]) -> None:
    model, _, _ = fitted
    with pytest.raises(ValueError, match=r"Z must have shape \(any, 3\)"):
        model.predict_mean_var(np.ones((2, 2)))
    with pytest.raises(ValueError, match="Z must be a 2-d array"):
        model.predict_mean_var(np.ones(3))
    with pytest.raises(ValueError, match="Z must contain only finite"):
        model.predict_mean_var(np.array([[1.0, np.nan, 1.0]]))
    with pytest.raises(ValueError, match="Z must contain only finite"):
        model.predict_mean_mde(np.array([[1.0, 1.0, -np.inf]]), mde="std")
    with pytest.raises(TypeError, match="return_std must be a bool"):
        model.predict(np.ones((1, 3)), return_std="yes")


def test_unfitted_model_raises() -> None:
    model = GPModel()
    with pytest.raises(NotFittedError, match="not fitted"):
        model.predict_mean_var(np.ones((1, 3)))
    with pytest.raises(NotFittedError):
        _ = model.n_features
    with pytest.raises(NotFittedError):
        model.to_sklearn()
    assert not isinstance(model, UncertainRegressor)


# ------------------------------------------------------------------ fit warnings


def test_fit_warnings_are_recorded_and_logged(caplog: pytest.LogCaptureFixture) -> None:
    # noisy data (sd 2 % level) but the noise variance capped at 0.02 (% level)^2: the
    # optimum sits on the upper bound and scikit-learn says so with a ConvergenceWarning
    X, y = make_data(12, seed=17, noise_sd=2.0)
    model = GPModel(noise_level=0.01, noise_bounds=(1e-3, 0.02), n_restarts_optimizer=0)
    with warnings.catch_warnings(record=True) as escaped:
        warnings.simplefilter("always")
        with caplog.at_level(logging.WARNING, logger="uamcts.models.gp"):
            model.fit(X, y)
    assert not escaped, "fit warnings must not escape as raw warnings"
    bound_hits = [w for w in model.fit_warnings_ if "noise_level" in w and "upper bound" in w]
    assert bound_hits and bound_hits[0].startswith("ConvergenceWarning: ")
    logged = [r for r in caplog.records if r.name == "uamcts.models.gp"]
    assert all(r.levelno == logging.WARNING for r in logged)
    # One line per fit, naming the hyperparameter at its bound and saying what it means.
    assert len(logged) == 1
    assert "noise_level at its upper bound" in logged[0].getMessage()
    assert "the data do not determine them" in logged[0].getMessage()


def test_clean_fit_records_no_warning_about_noise(caplog: pytest.LogCaptureFixture) -> None:
    X, y = make_data(30, seed=19)
    with caplog.at_level(logging.WARNING, logger="uamcts.models.gp"):
        model = GPModel(n_restarts_optimizer=1).fit(X, y)
    assert not [w for w in model.fit_warnings_ if "noise_level" in w]
    assert 0.3 < model.noise_variance_ < 3.0  # the data carry noise of variance 1


def test_explain_fit_warnings_is_one_line() -> None:
    from uamcts.models.gp.estimator import explain_fit_warnings

    text = explain_fit_warnings(
        ["ConvergenceWarning: lbfgs failed to converge (status=2):\nABNORMAL: \n\nscale the data"]
    )
    assert "\n" not in text and "1 other warning(s)" in text and "ABNORMAL" in text
