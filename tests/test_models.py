"""Tests of the models layer (uamcts.models): the interface, the MDEs, the registry, the
file format, and a model from outside the package plugged in through them."""

from __future__ import annotations

import json
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import uamcts.models
from uamcts.models import (
    MDE_KINDS,
    GPModel,
    ModelFileError,
    ModelSpec,
    UncertainRegressor,
    VarianceMDEMixin,
    check_mde_name,
    fit_model,
    get_model_spec,
    load_model,
    mde_description,
    mde_function,
    model_from_dict,
    model_names,
    register_model,
    unregister_model,
)
from uamcts.models.fileformat import (
    expect_keys,
    json_array,
    make_document,
    read_document,
    read_header,
    write_document,
)
from uamcts.models.mde import MDE_FUNCTIONS
from uamcts.pouring.oracle import NominalPlantModel

# A GP file written by the code before the models layer was split into modules (5 rows,
# n_restarts_optimizer=1). It must keep loading, predicting and re-saving bit for bit.
# The backslashes only wrap long lines here; the text has none.
GP_FILE_V1 = """\
{
 "content": {
  "fit_warnings": [
   "ConvergenceWarning: The optimal value found for dimension 0 of parameter\
 k1__k1__sigma_0 is close to the specified lower bound 1e-05. Decreasing the bound and\
 calling fit again may find a better value.",
   "ConvergenceWarning: The optimal value found for dimension 0 of parameter\
 k2__noise_level is close to the specified lower bound 2.9111234025210326e-05. Decreasing\
 the bound and calling fit again may find a better value."
  ],
  "hyperparameters": {
   "length_scale": 8.220340798381663,
   "rq_alpha": 38119.07722612561,
   "sigma_0": 9.999999999999997e-06,
   "white_noise": 2.9111234025210302e-05
  },
  "scaling": {
   "x_mean": [
    23.0,
    1.8,
    0.76
   ],
   "x_scale": [
    17.776388834631177,
    0.291547594742265,
    0.3261901286060018
   ],
   "y_mean": 32.45,
   "y_scale": 18.53402276895116
  },
  "settings": {
   "include_noise": false,
   "kernel": "dotproduct+rq",
   "n_restarts_optimizer": 1,
   "noise": "white",
   "noise_bounds": [
    0.01,
    10000.0
   ],
   "noise_level": 1.0,
   "normalize_y": true,
   "random_state": 0,
   "scale_features": true
  },
  "training": {
   "X": [
    [
     0.0,
     1.5,
     0.5
    ],
    [
     10.0,
     1.75,
     1.0
    ],
    [
     20.0,
     2.0,
     0.3
    ],
    [
     35.0,
     2.25,
     0.8
    ],
    [
     50.0,
     1.5,
     1.2
    ]
   ],
   "y": [
    6.5,
    22.25,
    27.0,
    48.5,
    58.0
   ]
  }
 },
 "format": "uamcts.models.gp.GPModel",
 "format_version": 1,
 "sha256": "018df7703536ca754d1cedf0f83adc5c66c17fca752d9e2a78041d8ec5941fad"
}
"""
# the "sha256" field of the file (a hash of its content, not of the file)
GP_FILE_V1_SHA256 = "018df7703536ca754d1cedf0f83adc5c66c17fca752d9e2a78041d8ec5941fad"
# predict_mean_var_prior of the rows below by the code that wrote the file, as float.hex
# (exact values of one build; another BLAS or SIMD level changes the last bits)
GP_FILE_V1_ROWS = [[5.0, 1.75, 0.5], [40.0, 2.0, 1.0], [80.0, 2.25, 1.5]]
GP_FILE_V1_PREDICTION = (
    ["0x1.a36036f433ddep+3", "0x1.a2cf94066b04cp+5", "0x1.85adebc3910c2p+6"],
    ["0x1.2d450d5d5a000p-4", "0x1.31a96ccc1c000p-3", "0x1.ca379f7814400p+2"],
    ["0x1.ce084a425e971p+9", "0x1.f6a40917fc246p+9", "0x1.93da2668137a1p+12"],
)


def test_old_gp_file_loads_predicts_and_resaves_byte_identically(tmp_path: Path) -> None:
    """The file's content (its hash and its bytes when saved again) is exact; its
    predictions are values, equal to the writer's within round-off of any build."""
    old = tmp_path / "old.json"
    old.write_bytes(GP_FILE_V1.encode("ascii"))
    model = GPModel.load(old)
    assert model.to_dict()["sha256"] == GP_FILE_V1_SHA256
    predicted = model.predict_mean_var_prior(np.array(GP_FILE_V1_ROWS))
    for values, expected in zip(predicted, GP_FILE_V1_PREDICTION, strict=True):
        np.testing.assert_allclose(values, [float.fromhex(h) for h in expected], rtol=1e-9)
    again = model.save(tmp_path / "again.json")
    assert again.read_bytes() == old.read_bytes()


# ---------------------------------------------------------------------- helpers


def make_data(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = np.column_stack(
        [rng.uniform(0, 60, n), rng.uniform(1.5, 2.25, n), rng.uniform(0.1, 1.5, n)]
    )
    return X, X[:, 0] + 12.0 * X[:, 2] + rng.normal(0.0, 1.0, n)


def quiet_fit(name: str, X: np.ndarray, y: np.ndarray, seed: int = 0) -> Any:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fit_model(name, X, y, seed=seed)


@pytest.fixture(scope="module")
def gp() -> GPModel:
    X, y = make_data(12, seed=1)
    model: GPModel = quiet_fit("gp", X, y)
    return model


@pytest.fixture(scope="module")
def oracle() -> NominalPlantModel:
    return NominalPlantModel(alphas=(1.75, 2.0), durations=(0.5, 1.0), level_step=10.0)


# -------------------------------------------------- a model from outside the package

TOY_FORMAT = "tests.test_models.NearestNeighbour"


class NearestNeighbour(VarianceMDEMixin):
    """The target of the nearest training row; variance: squared distance to it."""

    mde_kinds = ("variance", "std")  # no meaningful prior variance, so no "normalized"

    def __init__(self, X: np.ndarray, y: np.ndarray) -> None:
        self.X, self.y = np.asarray(X, dtype=float), np.asarray(y, dtype=float)

    @property
    def n_features(self) -> int:
        return int(self.X.shape[1])

    def predict_mean_var_prior(
        self, Z: Any, *, check_input: bool = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        Z = np.asarray(Z, dtype=float)
        if check_input and (Z.ndim != 2 or Z.shape[1] != self.n_features):
            raise ValueError(f"Z must have shape (any, {self.n_features}), got {Z.shape}")
        d2 = ((Z[:, None, :] - self.X[None, :, :]) ** 2).sum(axis=2)
        i = d2.argmin(axis=1)
        var = d2[np.arange(Z.shape[0]), i]
        return self.y[i], var, np.full(Z.shape[0], np.inf)

    def to_dict(self) -> dict[str, Any]:
        return make_document(TOY_FORMAT, 1, {"X": self.X.tolist(), "y": self.y.tolist()})

    @classmethod
    def from_dict(cls, doc: Any, source: str = "<dict>") -> NearestNeighbour:
        def fail(problem: str) -> ModelFileError:
            return ModelFileError(source, problem)

        content = expect_keys(read_header(doc, source, TOY_FORMAT, 1), ("X", "y"), "content", fail)
        return cls(json_array(content["X"], "X", 2, fail), json_array(content["y"], "y", 1, fail))


@pytest.fixture()
def toy_registered() -> Iterator[ModelSpec]:
    spec = register_model(
        ModelSpec(
            name="nearest",
            help="nearest neighbour, variance = squared distance",
            fit=lambda X, y, seed: NearestNeighbour(X, y),
            from_dict=NearestNeighbour.from_dict,
            format=TOY_FORMAT,
        )
    )
    yield spec
    unregister_model("nearest")


def test_third_party_model_fits_saves_and_loads_through_the_registry(
    tmp_path: Path, toy_registered: ModelSpec
) -> None:
    X, y = make_data(8, seed=2)
    model = fit_model("nearest", X, y)
    assert isinstance(model, UncertainRegressor)
    assert model_names()[-1] == "nearest"
    path = write_document(tmp_path / "nn.json", model.to_dict())
    loaded = load_model(path)
    assert isinstance(loaded, NearestNeighbour)
    Z = X[:3] + 0.5
    for a, b in zip(model.predict_mean_var(Z), loaded.predict_mean_var(Z), strict=True):
        assert np.array_equal(a, b)
    mean, std = loaded.predict_mean_mde(Z, "std", check_input=False)
    assert np.array_equal(mean, y[:3]) and np.allclose(std, np.sqrt(3 * 0.25))
    with pytest.raises(ValueError, match="mde must be one of 'variance', 'std', got 'normalized'"):
        loaded.predict_mean_mde(Z, "normalized")
    # the file is refused once the model is gone from the registry
    unregister_model("nearest")
    with pytest.raises(ModelFileError, match=f"unknown format '{TOY_FORMAT}'"):
        load_model(path)
    register_model(toy_registered)


def test_mixin_refuses_unknown_mde_kinds() -> None:
    with pytest.raises(TypeError, match=r"Bad.mde_kinds names unknown MDE\(s\) \['var'\]"):

        class Bad(VarianceMDEMixin):
            mde_kinds = ("variance", "var")


def test_mixin_without_predict_mean_var_prior_says_so() -> None:
    class Empty(VarianceMDEMixin):
        n_features = 1

    with pytest.raises(NotImplementedError, match="Empty must define predict_mean_var_prior"):
        Empty().predict_mean_mde(np.zeros((1, 1)))


# ------------------------------------------------------------ the interface


@pytest.mark.parametrize("which", ["gp", "oracle"])
def test_models_support_the_tasks_call(which: str, request: pytest.FixtureRequest) -> None:
    """The pouring task's call: isinstance, ``mde in mde_kinds``, then predict_mean_mde
    with the name positional and ``check_input=False``."""
    model = request.getfixturevalue(which)
    assert isinstance(model, UncertainRegressor)
    assert model.n_features == 3
    assert model.mde_kinds == MDE_KINDS
    Z = np.array([[10.0, 1.75, 0.5], [40.0, 2.0, 1.0]])
    mean, var = model.predict_mean_var(Z, check_input=False)
    assert mean.shape == var.shape == (2,)
    for mde in model.mde_kinds:
        m, e = model.predict_mean_mde(Z, mde, check_input=False)
        assert np.array_equal(m, mean) and e.shape == (2,)
        assert np.array_equal(model.predict_mean_mde(Z, mde)[1], e)
    with pytest.raises(ValueError, match="mde must be one of 'variance', 'std', 'normalized'"):
        model.predict_mean_mde(Z, "var")


def test_oracle_mde_is_zero_and_input_is_checked(oracle: NominalPlantModel) -> None:
    Z = np.array([[10.0, 1.75, 0.5], [40.0, 2.0, 1.0]])
    for mde in MDE_KINDS:
        assert np.array_equal(oracle.predict_mean_mde(Z, mde)[1], np.zeros(2))
    with pytest.raises(ValueError, match=r"Z must have shape \(any, 3\)"):
        oracle.predict_mean_var(Z[:, :2])
    with pytest.raises(ValueError, match="Z must contain only finite"):
        oracle.predict_mean_var(np.array([[np.nan, 1.75, 0.5]]))


def test_gp_mde_is_the_mde_module_transform(gp: GPModel) -> None:
    Z = np.array([[10.0, 1.75, 0.5], [80.0, 2.25, 1.5]])
    mean, var, prior = gp.predict_mean_var_prior(Z)
    for mde in MDE_KINDS:
        m, e = gp.predict_mean_mde(Z, mde, check_input=False)
        assert np.array_equal(m, mean)
        assert np.array_equal(e, mde_function(mde)(var, prior))


# --------------------------------------------------------------------- MDEs


def test_mde_names_functions_and_descriptions() -> None:
    assert MDE_KINDS == ("variance", "std", "normalized") == tuple(MDE_FUNCTIONS)
    var, prior = np.array([0.0, 1.0, 4.0]), np.array([2.0, 2.0, 8.0])
    np.testing.assert_array_equal(mde_function("variance")(var, prior), var)
    np.testing.assert_array_equal(mde_function("std")(var, prior), [0.0, 1.0, 2.0])
    np.testing.assert_array_equal(mde_function("normalized")(var, prior), [0.0, 0.5, 0.5])
    for name in MDE_KINDS:
        text = mde_description(name)
        assert text and "\n" not in text and "%" not in text
    assert "unit squared" in mde_description("variance")
    assert "dimensionless" in mde_description("normalized")
    assert check_mde_name("std") == "std"
    with pytest.raises(ValueError, match="mde must be one of 'variance', got 'std'"):
        check_mde_name("std", ("variance",))
    with pytest.raises(TypeError, match="mde must be one of"):
        check_mde_name(None)
    with pytest.raises(ValueError, match="'normalized', got 'var'"):
        mde_description("var")


def test_models_layer_knows_no_pouring_unit() -> None:
    root = Path(uamcts.models.__file__).parent
    files = sorted(root.rglob("*.py"))
    assert len(files) >= 9
    for path in files:
        assert "% level" not in path.read_text(encoding="utf-8"), path


# ----------------------------------------------------------------- registry


def test_registry_lists_the_gp_first_and_the_oracle() -> None:
    names = model_names()
    assert names[0] == "gp" and "oracle" in names
    assert get_model_spec("gp").format == "uamcts.models.gp.GPModel"
    assert get_model_spec("oracle").make is NominalPlantModel


def test_fit_model_gp_is_the_callers_gp() -> None:
    X, y = make_data(10, seed=3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        direct = GPModel().fit(X, y)
        seeded = GPModel(random_state=4).fit(X, y)
    assert quiet_fit("gp", X, y).to_dict() == direct.to_dict()
    assert quiet_fit("gp", X, y, seed=4).to_dict() == seeded.to_dict()


def test_registry_errors() -> None:
    spec = get_model_spec("gp")
    assert register_model(spec) is spec  # the same spec again: nothing happens
    with pytest.raises(ValueError, match="a different model named 'gp' is registered already"):
        register_model(ModelSpec(name="gp", help="another", make=list))
    with pytest.raises(
        ValueError, match=r"format 'uamcts\.models\.gp\.GPModel' is registered already"
    ):
        register_model(
            ModelSpec(name="gp2", help="x", from_dict=GPModel.from_dict, format=spec.format)
        )
    assert "gp2" not in model_names()
    with pytest.raises(ValueError, match=r"model must be one of gp, gp-paper, .*; got 'rbf'"):
        get_model_spec("rbf")
    with pytest.raises(
        ValueError, match=r"model 'oracle' is not fitted from data; models that are: 'gp'"
    ):
        fit_model("oracle", np.zeros((2, 3)), np.zeros(2))
    with pytest.raises(TypeError, match="register_model takes a ModelSpec"):
        register_model("gp")  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"name": "", "help": "x", "make": list}, "non-empty"),
        ({"name": "a", "help": "two\nlines", "make": list}, "help must be one non-empty line"),
        ({"name": "a", "help": "x"}, "at least one of fit, from_dict, make"),
        ({"name": "a", "help": "x", "make": list, "format": "f"}, "format exactly when"),
        ({"name": "a", "help": "x", "from_dict": dict}, "format exactly when"),
    ],
)
def test_model_spec_validation(kwargs: dict[str, Any], words: str) -> None:
    with pytest.raises(ValueError, match=words):
        ModelSpec(**kwargs)


def test_load_model_by_name_makes_the_oracle(monkeypatch: pytest.MonkeyPatch) -> None:
    made: list[Any] = []
    spec = get_model_spec("oracle")
    monkeypatch.setitem(
        uamcts.models.registry.MODELS._entries,
        "oracle",
        ModelSpec(name="oracle", help=spec.help, make=lambda: made.append(1) or "made"),
    )
    assert load_model("oracle") == "made" and made == [1]


def test_load_model_file_errors(tmp_path: Path, gp: GPModel) -> None:
    path = gp.save(tmp_path / "gp.json")
    loaded = load_model(str(path))
    assert isinstance(loaded, GPModel) and loaded.to_dict() == gp.to_dict()
    assert model_from_dict(gp.to_dict()).to_dict() == gp.to_dict()

    cases: list[tuple[Path | str, str]] = [
        (tmp_path / "nope.json", "the file does not exist"),
        (tmp_path, "it is a folder, not a model file"),
    ]
    doc = json.loads(path.read_text())
    doc["content"]["training"]["y"][0] += 1.0
    (tmp_path / "tampered.json").write_text(json.dumps(doc))
    cases.append((tmp_path / "tampered.json", "checksum mismatch"))
    (tmp_path / "other.json").write_text(json.dumps({**doc, "format": "acme.Model"}))
    cases.append((tmp_path / "other.json", "unknown format 'acme.Model'; known formats: 'uamcts"))
    (tmp_path / "list.json").write_text("[1]")
    cases.append((tmp_path / "list.json", 'no "format" string'))
    (tmp_path / "nan.json").write_text('{"format": NaN}')
    cases.append((tmp_path / "nan.json", "non-finite number 'NaN'"))
    for source, words in cases:
        with pytest.raises(ModelFileError) as info:
            load_model(source)
        message = str(info.value)
        assert words in message and str(source) in message
        assert "\n" not in message
    with pytest.raises(
        ModelFileError, match=r"one of 'oracle'(, 'mixing-oracle')?; model 'gp' needs data"
    ):
        load_model("gp")


# -------------------------------------------------------------- file format


def test_write_document_errors_name_the_file_and_folder(tmp_path: Path, gp: GPModel) -> None:
    missing = tmp_path / "no" / "such"
    with pytest.raises(ModelFileError) as info:
        gp.save(missing / "gp.json")
    message = str(info.value)
    assert f"cannot save a model to '{missing / 'gp.json'}'" in message
    assert f"the folder '{missing}' does not exist" in message and ".tmp" not in message
    (tmp_path / "file").write_text("x")
    with pytest.raises(ModelFileError, match="is not a folder"):
        gp.save(tmp_path / "file" / "gp.json")
    with pytest.raises(ModelFileError, match="it is a folder"):
        gp.save(tmp_path)
    # a successful save leaves the file and nothing else, replacing an old one
    gp.save(tmp_path / "gp.json")
    gp.save(tmp_path / "gp.json")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "gp.json"]
    assert read_document(tmp_path / "gp.json") == gp.to_dict()
