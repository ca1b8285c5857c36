"""The mixing task's data sets and its 2-output model."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from uamcts.mixing import MixingPlant, MixingPlantConfig, MixingProblem, MixingProblemConfig
from uamcts.mixing.data import collect_mixing_pours, make_mixing_datasets
from uamcts.mixing.model import MIXING_GP_NAME, PerOutputGP
from uamcts.models import GPModel, fit_model, load_model, model_names
from uamcts.models.fileformat import ModelFileError
from uamcts.pouring.plant import PlantConfig


@pytest.fixture(scope="module")
def data():
    return make_mixing_datasets(0)


@pytest.fixture(scope="module")
def model(data):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return PerOutputGP.fit(data.train[40].features, data.train[40].targets, 0)


def test_datasets_are_nested_seeded_and_use_both_bottles(data):
    assert {k: len(v) for k, v in data.train.items()} == {40: 40, 20: 20, 10: 10, 5: 5}
    assert len(data.test) == 20
    full = data.train[40].features
    for n in (20, 10, 5):
        np.testing.assert_array_equal(data.train[n].features, full[data.train_indices[n]])
    assert set(data.train_indices[5]) <= set(data.train_indices[10]) <= set(data.train_indices[20])
    assert set(np.unique(full[:, 2])) == {0.0, 1.0}
    again = make_mixing_datasets(0)
    np.testing.assert_array_equal(again.test.targets, data.test.targets)
    assert not np.array_equal(make_mixing_datasets(1).test.targets, data.test.targets)
    # within a sequence, the measured state after a pour is the state before the next
    f, t = data.train[40].features, data.train[40].targets
    same = f[1:, 0] > 5.0  # not a new sequence (those start at 0 +- the 1 % noise)
    np.testing.assert_array_equal(f[1:][same, :2], t[:-1][same])


def test_collection_skips_an_empty_bottle():
    cfg = MixingPlantConfig(dye=PlantConfig(initial_volume_ml=120.0))
    pours = collect_mixing_pours(MixingPlant(cfg, seed=0), 30, 1)
    assert len(pours) == 30  # never raises EmptyBottleError


def test_model_predicts_both_outputs_with_uncertainty(model, data):
    mean, var = model.predict_mean_var(data.test.features)
    assert mean.shape == var.shape == (20, 2) and (var > 0).all()
    mse = ((mean - data.test.targets) ** 2).mean(axis=0)
    spread = data.test.targets.var(axis=0)
    assert (mse < spread).all()  # better than the test set's mean
    far = data.test.features.copy()
    far[:, 0] += 80.0
    assert (model.predict_mean_var(far)[1][:, 0] > var[:, 0]).all()


def test_model_saves_and_loads_with_its_checksum(model, data, tmp_path):
    path = model.save(tmp_path / "mix.json")
    back = load_model(path)
    assert isinstance(back, PerOutputGP)
    np.testing.assert_array_equal(
        back.predict_mean_var(data.test.features)[0], model.predict_mean_var(data.test.features)[0]
    )
    doc = model.to_dict()
    doc["content"]["outputs"] = doc["content"]["outputs"][:1]
    with pytest.raises(ModelFileError, match="checksum mismatch"):
        PerOutputGP.from_dict(doc, "edited")
    with pytest.raises(ModelFileError, match=r"format must be 'uamcts\.mixing\.PerOutputGP'"):
        PerOutputGP.from_dict(model.outputs[0].to_dict(), "a gp")


def test_registry_entry_is_the_mixing_task_s(data):
    assert MIXING_GP_NAME in model_names(task="mixing")
    assert MIXING_GP_NAME not in model_names()  # the pouring models' list
    assert MIXING_GP_NAME in model_names(task=None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = fit_model(MIXING_GP_NAME, data.train[10].features, data.train[10].targets, seed=1)
    assert isinstance(m, PerOutputGP)


def test_a_planner_plans_on_the_fitted_model(model):
    from uamcts import planner_names
    from uamcts.engine.planner import make_planner

    cfg = MixingProblemConfig(x_ref=60.0, y_ref=3.0, inflation_signs=(1, 0))
    task = MixingProblem(model, cfg)
    for name in planner_names():
        action, _ = make_planner(name, task, rng=0, iterations=30).plan(np.array([0.0, 0.0]))
        assert action.shape == (3,)


def test_targets_are_drawn_reachable_and_seeded():
    from uamcts.mixing.episode import draw_mixing_targets

    cfg = MixingPlantConfig()
    draws = [draw_mixing_targets(s, cfg) for s in range(20)]
    assert draws[3] == draw_mixing_targets(3, cfg)
    for x, y in draws:
        MixingProblemConfig(x_ref=x, y_ref=y, plant=cfg)  # reachable: not refused
        assert 20.0 <= x <= 80.0


def test_closed_loop_episodes_on_the_plant(model):
    from uamcts import planner_names
    from uamcts.engine.planner import make_planner
    from uamcts.mixing.episode import run_mixing_episode

    cfg = MixingProblemConfig(x_ref=60.0, y_ref=4.0, inflation_signs=(1, 0))
    task = MixingProblem(model, cfg)
    wins = 0
    for name in planner_names():
        planner = make_planner(name, task, rng=0, iterations=100, w=0.05)
        res = run_mixing_episode(planner, task, MixingPlant(cfg.plant), plant_seed=1)
        assert 1 <= res.n_actions <= 10 and not res.empty_bottle
        assert res.n_actions == len(res.actions)
        assert res.hit_action_limit or res.final_measured_state[0] >= 57.5
        wins += res.success
    assert wins >= 1  # at least one planner mixes into the box with the 40-point model


def test_an_episode_reports_a_planned_pour_from_an_empty_bottle():
    from uamcts.mixing.episode import run_mixing_episode

    class _AlwaysDye:  # a planner that always pours the longest dye pour
        def plan(self, state):
            return np.array([1.0, 2.25, 1.5]), None

    plant_cfg = MixingPlantConfig(dye=PlantConfig(initial_volume_ml=120.0))
    cfg = MixingProblemConfig(x_ref=30.0, y_ref=5.0, plant=plant_cfg)
    task = MixingProblem(_Stub(), cfg)
    res = run_mixing_episode(_AlwaysDye(), task, MixingPlant(plant_cfg), plant_seed=0)
    # the first pour drains the 120 ml bottle (about 24 % level), the second finds it empty
    assert res.empty_bottle and not res.success and res.n_actions == 1


class _Stub:
    n_features, n_outputs = 5, 2

    def predict_mean_var(self, Z, check_input=True):  # the episode records a prediction
        return np.asarray(Z)[:, :2].copy(), np.ones((len(Z), 2))


def test_importing_the_package_registers_the_model_for_load_model(model, tmp_path):
    import subprocess
    import sys

    path = model.save(tmp_path / "m.json")
    code = (
        "import uamcts.mixing, uamcts.models as m; "
        f"print(type(m.load_model({str(path)!r})).__name__, m.model_names(task='mixing'))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split()[0] == "PerOutputGP" and "mixing-gp" in out.stdout


def test_mixing_table1(data):
    from uamcts.mixing.evaluate import mixing_table1

    rows = mixing_table1(data)
    assert [r.size for r in rows] == [40, 20, 10, 5]
    assert all(np.isfinite([r.mse_level, r.mse_concentration]).all() for r in rows)
    # more data, a better level model (the 5-point GP barely knows the actions)
    assert rows[0].mse_level < rows[-1].mse_level
    with pytest.raises(ValueError, match="model 'gp' is a model of the pouring task"):
        mixing_table1(data, "gp")


def test_the_joint_prediction_is_each_gps_bit_for_bit(model, data):
    from uamcts.models.gp import shared_input_predictor

    assert model._joint is not None  # both GPs are fitted on the same features
    rng = np.random.default_rng(0)
    for b in (1, 3, 120):
        Z = data.test.features[rng.integers(0, 20, b)] + rng.normal(0.0, 5.0, (b, 5))
        joint = model.predict_mean_var_prior(Z, check_input=False)
        for j, g in enumerate(model.outputs):
            for got, ref in zip(joint, g.predict_mean_var_prior(Z), strict=True):
                assert got[:, j].tobytes() == ref.tobytes()
    with pytest.raises(ValueError, match=r"Z must have shape \(any, 5\)"):
        model.predict_mean_var(np.zeros((2, 4)))
    other = GPModel(n_restarts_optimizer=0).fit(
        data.train[20].features, data.train[20].targets[:, 0]
    )
    assert shared_input_predictor([model.outputs[0], other]) is None
    split = PerOutputGP([model.outputs[0], other])  # falls back to one call per GP
    mean, _ = split.predict_mean_var(data.test.features)
    np.testing.assert_array_equal(mean[:, 1], other.predict_mean_var(data.test.features)[0])


def test_an_episode_stops_when_the_measured_state_leaves_no_bottle():
    from uamcts.mixing.episode import run_mixing_episode

    class _NoBottle(MixingProblem):
        def legal_mask(self, states):
            return np.zeros((states.shape[0], self.actions.shape[0]), dtype=bool)

    class _NeverAsked:
        def plan(self, state):
            raise AssertionError("the episode must not plan without a legal action")

    cfg = MixingProblemConfig(x_ref=40.0, y_ref=5.0)
    res = run_mixing_episode(_NeverAsked(), _NoBottle(_Stub(), cfg), MixingPlant(cfg.plant))
    assert res.no_legal_action and not res.empty_bottle and not res.success
    assert res.n_actions == 0 and res.to_dict()["steps"] == []
