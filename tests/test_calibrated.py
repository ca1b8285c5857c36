"""The calibrated predictive distribution (``uamcts.models.calibrated``): the two-piece
normal's arithmetic, the scale fit, coverage on data whose truth is known, every
registered pouring model, bad input and the saved document (``docs/model.md``,
"Calibrated predictive distributions")."""

from __future__ import annotations

import copy
import itertools
import logging
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize
from scipy.stats import norm

from uamcts._two_piece import two_piece_cdf, two_piece_moments, two_piece_ppf, two_piece_sf
from uamcts.models import (
    GPModel,
    ModelFileError,
    ModelSpec,
    UncertainRegressor,
    VarianceMDEMixin,
    get_model_spec,
    model_names,
)
from uamcts.models.calibrated import (
    PRIOR_RESIDUALS,
    CalibratedModel,
    fit_calibrated,
    loo_residuals,
    two_piece_scales,
)
from uamcts.pouring.data import make_paper_datasets

logging.getLogger("uamcts").setLevel(logging.ERROR)  # the GPs' fit warnings would only repeat

# ------------------------------------------------------------ a known truth

TRUE_INTERCEPT, TRUE_SLOPE = 1.0, 2.0


def true_sd(x: np.ndarray) -> np.ndarray:
    return 0.5 + x


class LineModel(VarianceMDEMixin):
    """A least-squares line whose std is the true one times ``sd_factor``."""

    mde_kinds = ("variance", "std")
    n_features = 1

    def __init__(self, coef: np.ndarray, sd_factor: float) -> None:
        self.coef, self.sd_factor = coef, sd_factor

    def predict_mean_var_prior(self, Z: Any, *, check_input: bool = True) -> Any:
        x = np.asarray(Z, dtype=float)[:, 0]
        var = (self.sd_factor * true_sd(x)) ** 2
        return self.coef[0] + self.coef[1] * x, var, var


def line_spec(sd_factor: float, *, least_squares: bool = True) -> ModelSpec:
    """A spec fitting the line by least squares, or (``least_squares=False``) knowing the
    true line: a model whose mean is the mode of the noise, whatever its skew."""

    def fit(X: np.ndarray, y: np.ndarray, seed: int) -> LineModel:
        if not least_squares:
            return LineModel(np.array([TRUE_INTERCEPT, TRUE_SLOPE]), sd_factor)
        A = np.column_stack([np.ones(len(y)), X[:, 0]])
        return LineModel(np.linalg.lstsq(A, y, rcond=None)[0], sd_factor)

    return ModelSpec(name="line", help="a least-squares line", fit=fit)


def draw_two_piece(rng: np.random.Generator, n: int, below: float, above: float) -> np.ndarray:
    """Standardised draws of the two-piece normal of scales ``below`` and ``above``."""
    side_below = rng.random(n) < below / (below + above)
    return np.abs(rng.standard_normal(n)) * np.where(side_below, -below, above)


def line_data(
    rng: np.random.Generator, n: int, below: float = 1.0, above: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    x = rng.uniform(0.0, 2.0, n)
    y = TRUE_INTERCEPT + TRUE_SLOPE * x + true_sd(x) * draw_two_piece(rng, n, below, above)
    return x[:, None], y


def coverage(model: Any, X: np.ndarray, y: np.ndarray, level: float) -> float:
    lo, hi = model.interval(X, level)
    return float(np.mean((lo <= y) & (y <= hi)))


#: 400 training rows: a scale fitted on 400 residuals has a relative standard error of
#: about 1 / sqrt(2 * 400) = 0.035 (0.05 for each side of the two-piece fit), which moves
#: the coverage of a 90 % interval by 2 * 1.645 * phi(1.645) = 0.34 times that: a standard
#: error of about 0.017; the 20000 fresh draws add 0.002. TOLERANCE is over 2 of them.
N_TRAIN, N_FRESH, TOLERANCE = 400, 20_000, 0.04


def test_a_std_three_times_too_small_is_recovered_and_covers_90_percent() -> None:
    X, y = line_data(np.random.default_rng(1), N_TRAIN)
    X_new, y_new = line_data(np.random.default_rng(2), N_FRESH)
    cal = fit_calibrated(line_spec(1.0 / 3.0), X, y, seed=0)
    assert cal.scale_below_ == pytest.approx(3.0, rel=0.1)
    assert cal.scale_above_ == pytest.approx(3.0, rel=0.1)
    for level in (0.8, 0.9, 0.95):
        assert coverage(cal, X_new, y_new, level) == pytest.approx(level, abs=TOLERANCE)
    # The raw Gaussian's 90 % interval covers P(|Z| < 1.645 / 3) = 0.42.
    mean, var = cal.model_.predict_mean_var(X_new)
    half = norm.ppf(0.95) * np.sqrt(var)
    assert np.mean(np.abs(y_new - mean) <= half) == pytest.approx(0.42, abs=0.02)
    width = np.subtract(*cal.interval(X_new, 0.9)[::-1])
    assert np.mean(width) == pytest.approx(3.0 * 2.0 * np.mean(half), rel=0.1)


def test_a_right_std_stays_about_right() -> None:
    X, y = line_data(np.random.default_rng(3), N_TRAIN)
    cal = fit_calibrated(line_spec(1.0), X, y, seed=0)
    assert cal.scale_below_ == cal.scale_above_ == pytest.approx(1.0, rel=0.1)
    X_new, y_new = line_data(np.random.default_rng(4), N_FRESH)
    assert coverage(cal, X_new, y_new, 0.9) == pytest.approx(0.9, abs=TOLERANCE)


def test_skewed_residuals_give_the_two_scales_and_both_tails() -> None:
    # Errors 1 std below the model's mean, 3 above: it under-predicts by more.
    X, y = line_data(np.random.default_rng(5), N_TRAIN, below=1.0, above=3.0)
    X_new, y_new = line_data(np.random.default_rng(6), N_FRESH, below=1.0, above=3.0)
    cal = fit_calibrated(line_spec(1.0, least_squares=False), X, y, seed=0, asymmetric=True)
    # About 100 residuals fall below, 300 above: relative standard errors near 0.07 and
    # 0.04; 0.2 is over 2.5 of them.
    assert cal.scale_below_ == pytest.approx(1.0, rel=0.2)
    assert cal.scale_above_ == pytest.approx(3.0, rel=0.2)
    lo, hi = cal.interval(X_new, 0.9)
    assert np.mean(y_new < lo) == pytest.approx(0.05, abs=0.02)
    assert np.mean(y_new > hi) == pytest.approx(0.05, abs=0.02)
    # One scale for both sides puts about 11 % above the 90 % interval, none below it.
    sym = CalibratedModel(cal.model_, cal.residuals_)  # one scale, the default
    lo, hi = sym.interval(X_new, 0.9)
    assert np.mean(y_new > hi) > 0.08 and np.mean(y_new < lo) < 0.01
    # The distribution's mean moves toward the longer side, its variance is the draws'.
    mean, var = cal.predict_mean_var(X_new)
    err = y_new - mean
    assert np.mean(err / np.sqrt(var)) == pytest.approx(0.0, abs=0.1)
    assert np.mean(err**2 / var) == pytest.approx(1.0, abs=0.15)


# ------------------------------------------------------------ the scale fit


def _mle_ratio(below: float, above: float) -> float:
    """The two-piece normal's maximum-likelihood ``s_above / s_below`` for sums of squares
    ``below`` and ``above`` (any count), found numerically."""

    def nll(log_s: np.ndarray) -> float:
        sb, sa = np.exp(log_s)
        return float(10 * math.log(sb + sa) + below / (2 * sb**2) + above / (2 * sa**2))

    sb, sa = np.exp(minimize(nll, [0.0, 0.0], method="Nelder-Mead", tol=1e-12).x)
    return float(sa / sb)


@pytest.mark.parametrize(
    "z", [np.full(5, 1.5), np.array([-0.3, 0.2, 2.5, -1.0, 0.1]), np.linspace(-2, 1, 40)]
)
def test_scales_match_the_second_moment_and_the_likelihoods_ratio(z: np.ndarray) -> None:
    n = len(z)
    s2 = (PRIOR_RESIDUALS + np.sum(z**2)) / (n + PRIOR_RESIDUALS - 2)
    sym = two_piece_scales(z, asymmetric=False)
    assert sym[0] == sym[1] == pytest.approx(math.sqrt(s2))
    sb, sa = two_piece_scales(z, asymmetric=True)
    pseudo = PRIOR_RESIDUALS / 2 * np.mean(z**2)
    assert sa / sb == pytest.approx(
        _mle_ratio(pseudo + np.sum(z[z < 0] ** 2), pseudo + np.sum(z[z > 0] ** 2)), rel=1e-5
    )
    mean, var = two_piece_moments(np.array(0.0), np.array(sb), np.array(sa))
    assert float(var + mean**2) == pytest.approx(s2)  # the second moment about the mode


def test_few_residuals_are_pulled_toward_the_models_own_std() -> None:
    # Five residuals of 0: the prior's two keep the scale at sqrt(2 / 5), not 0.
    assert two_piece_scales(np.zeros(5)) == pytest.approx((math.sqrt(0.4),) * 2)
    # Five under-predictions of 1.5 std: the side that saw none keeps a scale.
    below, above = two_piece_scales(np.full(5, 1.5), asymmetric=True)
    assert 0.8 < below < 1.1 and 1.8 < above < 2.2
    # With 400 the data decide.
    rng = np.random.default_rng(0)
    z = 2.0 * rng.standard_normal(400)
    assert two_piece_scales(z, asymmetric=True) == pytest.approx((2.0, 2.0), rel=0.1)


# ------------------------------------------------------- the distribution


def test_two_piece_arithmetic() -> None:
    mode, below, above = 1.0, 0.5, 2.0
    y = np.linspace(-3.0, 12.0, 301)
    cdf = two_piece_cdf(y, mode, below, above)
    np.testing.assert_allclose(cdf + two_piece_sf(y, mode, below, above), 1.0, atol=1e-15)
    w = below / (below + above)
    np.testing.assert_allclose(
        cdf,
        np.where(
            y <= mode,
            2 * w * norm.cdf(y, mode, below),
            w + 2 * (1 - w) * (norm.cdf(y, mode, above) - 0.5),
        ),
        atol=1e-15,
    )
    p = np.linspace(0.0005, 0.9995, 1999)
    q = two_piece_ppf(p, mode, below, above)
    np.testing.assert_allclose(two_piece_cdf(q, mode, below, above), p, atol=1e-13)
    assert two_piece_ppf(w, mode, below, above) == pytest.approx(mode)
    # The far upper tail is computed, not 1 - cdf.
    assert two_piece_sf(mode + 30 * above, mode, below, above) > 0.0
    # Equal scales: the normal.
    np.testing.assert_allclose(two_piece_cdf(y, mode, 2.0, 2.0), norm.cdf(y, mode, 2.0))
    # Moments by sampling a million draws.
    draws = mode + draw_two_piece(np.random.default_rng(0), 1_000_000, below, above)
    mean, var = two_piece_moments(np.array(mode), np.array(below), np.array(above))
    assert float(mean) == pytest.approx(draws.mean(), abs=0.005)
    assert float(var) == pytest.approx(draws.var(), rel=0.005)


# ------------------------------------------------------ the pouring models

DATA = make_paper_datasets(0)
FITTED = [n for n in model_names() if get_model_spec(n).fit is not None]


def _smallest_data(name: str) -> tuple[np.ndarray, np.ndarray]:
    """The built-in 10 pours, or 11 for a model that fits on at least 10 (its
    leave-one-out fits need one row more): the first 11 of the 20."""
    ds = DATA.train[10] if get_model_spec(name).min_rows <= 9 else DATA.train[20].subset(range(11))
    return ds.features(), ds.targets()


@pytest.mark.parametrize("name", FITTED)
def test_every_fitted_pouring_model_calibrates(name: str) -> None:
    X, y = _smallest_data(name)
    cal = fit_calibrated(name, X, y, seed=0)
    assert isinstance(cal, UncertainRegressor) and cal.n_features == 3
    assert cal.residuals_.shape == (len(y),) and np.all(np.isfinite(cal.residuals_))
    Z = DATA.test.features()
    for rows in (Z[:1], Z[:7], Z):
        mode, below, above = cal.predict_dist(rows)
        for a in (mode, below, above):
            assert a.shape == (len(rows),) and np.all(np.isfinite(a))
        assert np.all(below > 0.0) and np.all(above > 0.0)
        lo, hi = cal.interval(rows, 0.9)
        assert np.all(lo < mode) and np.all(mode < hi)
    _, var = cal.predict_mean_var(Z)
    np.testing.assert_array_equal(cal.predict_mean_mde(Z, "std")[1], np.sqrt(var))
    with pytest.raises(ValueError, match="mde must be one of 'variance', 'std'"):
        cal.predict_mean_mde(Z, "normalized")
    again = CalibratedModel.from_dict(copy.deepcopy(cal.to_dict()), "m.json")
    for a, b in zip(again.predict_dist(Z), cal.predict_dist(Z), strict=True):
        np.testing.assert_array_equal(a, b)
    two = CalibratedModel(cal.model_, cal.residuals_, asymmetric=True)
    _, below, above = two.predict_dist(Z)
    assert np.all(below > 0.0) and np.all(above > 0.0) and np.all(np.isfinite(two.sf(Z, 50.0)))
    if len(y) == 11:
        ten = DATA.train[10]
        with pytest.raises(ValueError, match=f"calibrating model '{name}' needs at least 11 rows"):
            fit_calibrated(name, ten.features(), ten.targets())


def test_leave_one_out_is_deterministic_for_a_seed() -> None:
    ds = DATA.train[5]
    X, y = ds.features(), ds.targets()
    z = loo_residuals("gp", X, y, seed=7)
    np.testing.assert_array_equal(loo_residuals("gp", X, y, seed=7), z)
    # Row i's residual is the GP fitted with seed 7 on the other rows, on row i.
    keep = np.arange(len(y)) != 3
    gp = GPModel(random_state=7).fit(X[keep], y[keep])
    mean, var = gp.predict_mean_var(X[3:4])
    assert z[3] == pytest.approx((y[3] - mean[0]) / math.sqrt(var[0] + gp.noise_variance_))
    cal = fit_calibrated("gp", X, y, seed=7)
    np.testing.assert_array_equal(cal.residuals_, z)
    np.testing.assert_array_equal(cal.model_.to_dict()["content"]["training"]["y"], y)


def test_the_saved_document_is_checked(tmp_path: Any) -> None:
    cal = CalibratedModel(GPModel().fit(*_smallest_data("gp")), [0.5, -1.0, 2.0], asymmetric=True)
    assert CalibratedModel.from_dict(cal.to_dict()).scale_above_ == cal.scale_above_
    path = cal.save(tmp_path / "cal.json")
    assert path.read_bytes() == CalibratedModel.load(path).save(tmp_path / "b.json").read_bytes()
    doc = cal.to_dict()
    bad = copy.deepcopy(doc)
    bad["content"]["residuals"] = [1.0]
    with pytest.raises(ModelFileError, match="checksum mismatch"):
        CalibratedModel.from_dict(bad, "m.json")
    from uamcts.models.fileformat import make_document

    for key, value, words in [
        ("residuals", [1.0], "content.residuals must hold at least 2 numbers"),
        ("asymmetric", 1, "content.asymmetric must be true or false"),
        ("prior_residuals", 0.0, "content.prior_residuals must be > 0"),
    ]:
        content = {**doc["content"], key: value}
        with pytest.raises(ModelFileError, match=f"'m.json': {words}"):
            CalibratedModel.from_dict(make_document(cal.FORMAT, 1, content), "m.json")
    content = {**doc["content"], "model": {"format": "nope"}}
    with pytest.raises(ModelFileError, match=r"m\.json, content\.model.*unknown format 'nope'"):
        CalibratedModel.from_dict(make_document(cal.FORMAT, 1, content), "m.json")


# -------------------------------------------------------------- bad input


@pytest.fixture(scope="module")
def cal() -> CalibratedModel:
    return CalibratedModel(GPModel().fit(*_smallest_data("gp")), [0.5, -1.0, 2.0, 0.1])


@pytest.mark.parametrize(
    ("call", "error", "words"),
    [
        (lambda m, Z: m.interval(Z, 0.0), ValueError, r"level must be in \(0, 1\), got 0.0"),
        (lambda m, Z: m.interval(Z, 1.0), ValueError, r"level must be in \(0, 1\), got 1.0"),
        (lambda m, Z: m.interval(Z, 90), ValueError, r"level must be in \(0, 1\), got 90.0"),
        (lambda m, Z: m.interval(Z, math.nan), ValueError, "level must be a finite number"),
        (lambda m, Z: m.interval(Z, "0.9"), TypeError, "level must be a real number"),
        (lambda m, Z: m.predict_dist(Z[:, :2]), ValueError, r"Z must have shape \(any, 3\)"),
        (lambda m, Z: m.cdf(Z[0], 1.0), ValueError, "Z must be a 2-d array"),
        (lambda m, Z: m.cdf(Z, np.ones(3)), ValueError, r"y must be a number or have shape \(20"),
        (lambda m, Z: m.sf(Z, [math.nan] * 20), ValueError, "y must not contain NaN"),
        (lambda m, Z: m.cdf(Z, "high"), TypeError, "y must be an array of real numbers"),
    ],
)
def test_bad_input_is_refused_in_one_line(
    cal: CalibratedModel, call: Any, error: type, words: str
) -> None:
    with pytest.raises(error, match=words) as info:
        call(cal, DATA.test.features())
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("kw", "error", "words"),
    [
        ({"model": "nope"}, ValueError, "model must be one of gp, "),
        ({"model": "oracle"}, ValueError, "model 'oracle' is not fitted from data"),
        ({"model": 3}, TypeError, "model must be a registered model name or a ModelSpec"),
        ({"rows": 2}, ValueError, "calibrating model 'gp' needs at least 3 rows of data"),
        ({"seed": -1}, ValueError, "seed must be an integer in"),
        ({"asymmetric": "yes"}, TypeError, "asymmetric must be True or False"),
        ({"prior_residuals": 0}, ValueError, r"prior_residuals must be in \(0, 1e\+06\]"),
    ],
)
def test_bad_fit_arguments_are_refused(kw: dict[str, Any], error: type, words: str) -> None:
    X, y = _smallest_data("gp")
    n = kw.pop("rows", len(y))
    model = kw.pop("model", "gp")
    with pytest.raises(error, match=words):
        fit_calibrated(model, X[:n], y[:n], **kw)


def test_bad_construction_is_refused() -> None:
    with pytest.raises(TypeError, match="model must be a fitted model"):
        CalibratedModel(GPModel(), [1.0, 2.0])  # not fitted
    with pytest.raises(ValueError, match="z must hold at least 2 residuals, got 1"):
        CalibratedModel(GPModel().fit(*_smallest_data("gp")), [1.0])
    with pytest.raises(TypeError, match="fit_calibrated"):
        CalibratedModel.fit(np.zeros((3, 3)), np.zeros(3))


# -------------------------------------------------------------- properties


@settings(max_examples=60, deadline=None)
@given(
    residuals=st.lists(st.floats(-5.0, 5.0), min_size=2, max_size=20),
    asymmetric=st.booleans(),
    percents=st.lists(st.integers(1, 99), min_size=2, max_size=5, unique=True),
    ys=st.lists(st.floats(-50.0, 150.0), min_size=2, max_size=8),
)
def test_wider_for_a_higher_level_and_cdf_monotone(
    cal: CalibratedModel,
    residuals: list[float],
    asymmetric: bool,
    percents: list[int],
    ys: list[float],
) -> None:
    levels = [p / 100 for p in percents]
    model = CalibratedModel(cal.model_, residuals, asymmetric=asymmetric)
    Z = DATA.test.features()
    widths = [np.subtract(*model.interval(Z, level)[::-1]) for level in sorted(levels)]
    for narrow, wide in itertools.pairwise(widths):
        assert np.all(wide > narrow)
    y = np.tile(np.sort(ys), (len(Z), 1))
    cdf = model.cdf(Z, y)
    assert cdf.shape == y.shape and np.all((cdf >= 0.0) & (cdf <= 1.0))
    assert np.all(np.diff(cdf, axis=1) >= 0.0)
    np.testing.assert_allclose(model.sf(Z, y), 1.0 - cdf, atol=1e-12)
    lo, hi = model.interval(Z, levels[0])
    np.testing.assert_allclose(model.cdf(Z, lo), 0.5 - levels[0] / 2, atol=1e-9)
    np.testing.assert_allclose(model.sf(Z, hi), 0.5 - levels[0] / 2, atol=1e-9)


# -------------------------------------------- docs/model.md: what few rows allow

#: The residual distributions of the table, as (cdf, sampler): the standardised errors
#: of a model, their truth known.
TRUTHS: dict[str, tuple[Any, Any]] = {
    "N(0, 1)": (norm(0.0, 1.0).cdf, lambda rng, n: rng.standard_normal(n)),
    "N(0, 3^2)": (norm(0.0, 3.0).cdf, lambda rng, n: 3.0 * rng.standard_normal(n)),
    "two-piece (1, 3)": (
        lambda y: two_piece_cdf(y, 0.0, 1.0, 3.0),
        lambda rng, n: draw_two_piece(rng, n, 1.0, 3.0),
    ),
    "N(3, 3^2)": (norm(3.0, 3.0).cdf, lambda rng, n: 3.0 + 3.0 * rng.standard_normal(n)),
}


def few_rows_coverage(truth: str, n: int, asymmetric: bool) -> tuple[float, float, float]:
    """The mean, over 4000 sets of ``n`` residuals drawn from ``truth``, of the exact
    coverage of the calibrated 90 % interval for a new residual, and of the shares below
    and above it."""
    cdf, draw = TRUTHS[truth]
    rng = np.random.default_rng(0)
    below, above = [], []
    for _ in range(4000):
        sb, sa = two_piece_scales(draw(rng, n), asymmetric=asymmetric)
        below.append(cdf(two_piece_ppf(0.05, 0.0, sb, sa)))
        above.append(1.0 - cdf(two_piece_ppf(0.95, 0.0, sb, sa)))
    low, high = float(np.mean(below)), float(np.mean(above))
    return 1.0 - low - high, low, high


def test_the_docs_table_of_what_few_rows_allow() -> None:
    text = (Path(__file__).parents[1] / "docs" / "model.md").read_text(encoding="utf-8")
    rows = re.findall(r"^\| `([^`]+)` \| (two-piece|one scale) \|(.*)\|$", text, flags=re.M)
    assert [(t, kind) for t, kind, _ in rows] == [
        (t, kind) for t in TRUTHS for kind in ("two-piece", "one scale")
    ]
    for truth, kind, cells in rows:
        for n, cell in zip((5, 10, 40), cells.split("|"), strict=True):
            got = "{:.2f} ({:.2f} / {:.2f})".format(
                *few_rows_coverage(truth, n, kind == "two-piece")
            )
            assert cell.strip() == got, (truth, kind, n)
    # "from 5 residuals it is anywhere from 1.6 to 4.5 (90 % of the sets)"
    rng = np.random.default_rng(0)
    s = [two_piece_scales(3.0 * rng.standard_normal(5))[0] for _ in range(4000)]
    assert np.round(np.quantile(s, [0.05, 0.95]), 1).tolist() == [1.6, 4.5]
    # "the ratio s_above / s_below of 5 or 10 lies anywhere from 0.6 to 1.8"
    for n in (5, 10):
        pairs = [two_piece_scales(rng.standard_normal(n), asymmetric=True) for _ in range(4000)]
        ratio = [above / below for below, above in pairs]
        assert np.round(np.quantile(ratio, [0.05, 0.95]), 1).tolist() == [0.6, 1.8]
