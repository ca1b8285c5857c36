"""Planning on beliefs (``uamcts.engine.risk``): the two-piece normal, the goal and
overshoot probabilities, and the view of a problem that the risk-aware planner plans on."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import norm

from uamcts._two_piece import two_piece_cdf
from uamcts.engine.config import PlannerConfig
from uamcts.engine.examples import ToyFillProblem
from uamcts.engine.planner import Planner
from uamcts.engine.registry import get_planner_spec
from uamcts.engine.risk import RiskView, box_probabilities
from uamcts.pouring import PouringProblem, PouringProblemConfig

pos = st.floats(0.05, 20.0)


@given(st.floats(-50, 50), st.floats(-50, 50), pos)
def test_with_equal_spreads_it_is_the_normal(y: float, loc: float, sd: float) -> None:
    assert two_piece_cdf(y, loc, sd, sd) == pytest.approx(norm.cdf(y, loc, sd), abs=1e-12)


@given(st.lists(st.floats(-50, 50), min_size=2, max_size=8), st.floats(-10, 10), pos, pos)
def test_the_cdf_is_monotone_and_puts_its_share_below_the_mode(
    ys: list[float], loc: float, lo: float, hi: float
) -> None:
    f = two_piece_cdf(np.sort(ys), loc, lo, hi)
    assert np.all(np.diff(f) >= -1e-15) and np.all((f >= 0) & (f <= 1))
    assert two_piece_cdf(loc, loc, lo, hi) == pytest.approx(lo / (lo + hi))


@settings(max_examples=50)
@given(st.floats(0, 100), pos, pos)
def test_a_one_dimensional_goal_and_its_overshoot_exclude_each_other(
    loc: float, lo: float, hi: float
) -> None:
    one = np.array([[loc]])
    p_goal, p_over = box_probabilities(
        one, one * 0 + lo**2, one * 0 + hi**2, np.array([47.5]), np.array([52.5]), np.array([True])
    )
    assert p_goal[0] >= 0.0 and p_over[0] >= 0.0 and p_goal[0] + p_over[0] <= 1.0 + 1e-12


def test_a_wider_spread_above_raises_the_overshoot() -> None:
    loc = np.array([[51.0]])
    args = (np.array([47.5]), np.array([52.5]), np.array([True]))
    _, narrow = box_probabilities(loc, np.array([[1.0]]), np.array([[1.0]]), *args)
    _, wide = box_probabilities(loc, np.array([[1.0]]), np.array([[9.0]]), *args)
    assert wide[0] > narrow[0] > 0.0


class _Linear:
    """level after = level + 10 alpha d, variance 4 (2 % level of spread per pour)."""

    n_features = 3
    mde_kinds = ("variance",)

    def predict_mean_var(self, Z, *, check_input=True):  # type: ignore[no-untyped-def]
        Z = np.asarray(Z, dtype=float)
        return Z[:, 0] + 10.0 * Z[:, 1] * Z[:, 2], np.full(len(Z), 4.0)

    def predict_mean_mde(self, Z, mde="variance", *, check_input=True):  # type: ignore[no-untyped-def]
        return self.predict_mean_var(Z)

    def predict_mean_var_prior(self, Z, *, check_input=True):  # type: ignore[no-untyped-def]
        m, v = self.predict_mean_var(Z)
        return m, v, v


def _pouring(x_ref: float = 50.0) -> PouringProblem:
    from uamcts.models import UncertainRegressor

    UncertainRegressor.register(_Linear)  # type: ignore[attr-defined]
    return PouringProblem(_Linear(), PouringProblemConfig(x_ref=x_ref))


def test_the_variances_add_up_along_a_path() -> None:
    view = RiskView(_pouring(), delta=1.0)
    b = view.lift(np.array([10.0]))
    assert b.tolist() == [10.0, 0.0, 0.0]
    a = view.actions[:1]
    b1, _ = view.step(b[None, :], a)
    b2, _ = view.step(b1, a)
    assert b2[0, 1] == pytest.approx(8.0) and b2[0, 2] == pytest.approx(8.0)
    assert b2[0, 0] == pytest.approx(10.0 + 2 * 10.0 * a[0, 0] * a[0, 1])


def test_delta_cuts_the_pours_likely_to_overshoot() -> None:
    view = RiskView(_pouring(), delta=0.1)
    here = np.array([[46.5, 0.0, 0.0]])
    small = np.array([[1.5, 0.1]])  # +1.5 % level: mostly inside the band
    big = np.array([[2.25, 0.5]])  # +11 % level: far beyond x_ref + 2.5
    for action, cut in ((small, False), (big, True)):
        nxt, _ = view.step(here, action)
        r, t = view.reward_and_terminal(here, action, nxt, 0)
        assert bool(t[0])
        assert bool(r[0] == 0.0) is cut
    loose = RiskView(_pouring(), delta=1.0)
    nxt, _ = loose.step(here, small)
    r, _ = loose.reward_and_terminal(here, small, nxt, 0)
    assert r[0] == pytest.approx(2.0 * box_probabilities(
        nxt[:, :1], nxt[:, 1:2], nxt[:, 2:], np.array([47.5]), np.array([52.5]), np.array([True])
    )[0][0])  # fmt: skip


def test_a_planner_on_the_view_is_deterministic_and_takes_the_users_state() -> None:
    phases = replace(
        get_planner_spec("mcts").phases(PlannerConfig()), view=lambda p: RiskView(p, 0.2)
    )
    runs = []
    for _ in range(2):
        planner = Planner(_pouring(), PlannerConfig(iterations=300), phases, rng=3)
        action, info = planner.plan(np.array([20.0]))
        runs.append((action.tolist(), info.iterations))
    assert runs[0] == runs[1] and runs[0][1] == 300
    with pytest.raises(ValueError, match="state"):
        Planner(_pouring(), PlannerConfig(iterations=10), phases, rng=0).plan(np.zeros(3))


def test_a_problem_without_a_predictive_distribution_says_what_it_lacks() -> None:
    phases = replace(
        get_planner_spec("mcts").phases(PlannerConfig()), view=lambda p: RiskView(p, 0.2)
    )
    toy = ToyFillProblem(delta=[1.0, 5.0], mde=[0.0, 1.0], low=8.0, high=12.0)
    planner = Planner(toy, PlannerConfig(iterations=20), phases, rng=0)
    with pytest.raises(NotImplementedError, match="predictive"):
        planner.plan(np.array([0.0]))


@pytest.mark.parametrize("delta", [0.0, -0.1, 1.5, float("nan")])
def test_a_bad_delta_is_refused_with_its_range(delta: float) -> None:
    with pytest.raises(ValueError, match="delta"):
        RiskView(_pouring(), delta)


def test_ua_risk_runs_through_reproduce_on_calibrated_models(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """The reproduction calibrates the models for ua-risk (and only for it) and its
    episodes are the same in a second folder; a bad delta is one line, exit 2."""
    import json
    import subprocess
    import sys

    from uamcts.experiments.reproduce import ReproduceSettings, run_reproduction

    s = ReproduceSettings(
        trials=2, iterations=60, seconds=None, planners=("mcts", "ua-risk"), sizes=(5,)
    )
    runs = []
    for name in ("a", "b"):
        out = tmp_path / name
        run_reproduction(s, out, progress=False, report=False, on_message=lambda m: None)
        runs.append(sorted((out / "results.jsonl").read_text().splitlines()))
        doc = json.loads((out / "models" / "gp_5_calibrated.json").read_text())
        assert doc["format"].endswith("CalibratedModel")

    def strip(line: str) -> dict:  # type: ignore[type-arg]
        r = json.loads(line)
        for k in ("wall_s", "environment"):
            r.pop(k, None)
        for step in r["steps"]:
            step.pop("elapsed_s", None)
        return r

    assert [strip(x) for x in runs[0]] == [strip(x) for x in runs[1]]
    bad = subprocess.run(
        [sys.executable, "-m", "uamcts", "reproduce", "--planners", "ua-risk", "--delta", "0",
         "--trials", "1", "--iterations", "10", "--out", str(tmp_path / "c")],
        capture_output=True, text=True,
    )  # fmt: skip
    assert bad.returncode == 2 and "--delta" in bad.stderr and len(bad.stderr.splitlines()) == 1
    # a model file's pours are not at hand: ua-risk plans on its own variance, and says so
    from_file = subprocess.run(
        [sys.executable, "-m", "uamcts", "reproduce", "--planners", "ua-risk", "--model",
         str(tmp_path / "a" / "models" / "gp_5.json"), "--trials", "1", "--iterations", "20",
         "--out", str(tmp_path / "d")],
        capture_output=True, text=True,
    )  # fmt: skip
    assert from_file.returncode == 0, from_file.stderr
    assert "cannot be calibrated here" in from_file.stderr
    assert not list((tmp_path / "d" / "models").glob("*_calibrated.json"))
