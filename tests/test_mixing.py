"""The mixing task: plant, targets, problem, MDE rules, inflation."""

from __future__ import annotations

import numpy as np
import pytest

from uamcts.mixing import (
    EmptyBottleError,
    MixingPlant,
    MixingPlantConfig,
    MixingProblem,
    MixingProblemConfig,
)
from uamcts.mixing.problem import (
    mixing_action_table,
    mixing_mde,
    reachable_concentrations,
    reachable_levels,
)
from uamcts.pouring.plant import PlantConfig


def _quiet() -> MixingPlantConfig:
    return MixingPlantConfig(water=PlantConfig(noise=False), dye=PlantConfig(noise=False))


def test_plant_mixes_volumes_and_measures_concentration_exactly_without_noise():
    plant = MixingPlant(_quiet(), seed=0)
    assert plant.reset() == (0.0, 0.0)
    a = plant.pour(0, 2.0, 1.0)
    b = plant.pour(1, 2.0, 1.0)
    water, dye = plant.received_ml
    assert water == pytest.approx(a.poured_ml) and dye == pytest.approx(b.poured_ml)
    assert b.true_concentration == pytest.approx(10.0 * dye / (water + dye))
    assert b.measured_concentration == b.true_concentration
    rec = plant.config.water.receiver
    assert b.true_level_pct == pytest.approx(float(rec.level_pct(water + dye)))
    assert plant.bottle_ml(0) == pytest.approx(750.0 - a.poured_ml)


def test_each_bottle_pours_as_the_pouring_plant():
    from uamcts.pouring.plant import PouringPlant

    ref = PouringPlant(PlantConfig(noise=False)).pour(1.75, 0.7).poured_ml
    plant = MixingPlant(_quiet())
    assert plant.pour(1, 1.75, 0.7).poured_ml == pytest.approx(ref)


def test_noise_is_seeded_and_measured():
    r1 = [MixingPlant(seed=3).pour(1, 2.0, 1.0) for _ in range(2)]
    assert r1[0] == r1[1]
    assert r1[0].measured_concentration != r1[0].true_concentration


def test_markov_the_received_volumes_follow_from_the_state():
    plant = MixingPlant(_quiet(), seed=0)
    rng = np.random.default_rng(5)
    rec = plant.config.water.receiver
    for _ in range(3):
        plant.pour(int(rng.integers(2)), 2.0, float(rng.uniform(0.1, 1.0)))
        level, conc = plant.true_state()
        total = float(rec.volume_for_level(level))
        dye = conc * total / plant.config.concentrate
        water_ml, dye_ml = plant.received_ml
        assert dye == pytest.approx(dye_ml) and total - dye == pytest.approx(water_ml)
        assert plant.bottle_ml(1) == pytest.approx(750.0 - dye_ml)
        assert plant.bottle_ml(0) == pytest.approx(750.0 - water_ml)


def test_an_empty_bottle_refuses_to_pour_and_changes_nothing():
    cfg = MixingPlantConfig(
        dye=PlantConfig(initial_volume_ml=120.0, noise=False), water=PlantConfig(noise=False)
    )
    plant = MixingPlant(cfg, seed=0)
    assert not plant.is_empty(1)
    plant.pour(1, 2.25, 1.5)  # V_ret(2.25) = 0: the bottle drains completely
    assert plant.is_empty(1) and not plant.is_empty(0)
    before = plant.received_ml
    state = plant.rng.bit_generator.state
    with pytest.raises(EmptyBottleError, match="bottle 1 \\(dye\\) is empty"):
        plant.pour(1, 2.0, 1.0)
    assert plant.received_ml == before and plant.rng.bit_generator.state == state


def test_bad_actions_name_the_parameter():
    plant = MixingPlant()
    with pytest.raises(ValueError, match="bottle must be an integer in"):
        plant.pour(2, 2.0, 1.0)
    with pytest.raises(ValueError, match="alpha"):
        plant.pour(0, 3.0, 1.0)


def test_targets_outside_reach_are_refused_with_the_range():
    assert reachable_levels(MixingPlantConfig()) == (0.0, pytest.approx(100.0))
    with pytest.raises(ValueError, match="y_ref must be in \\[0, 10\\]"):
        MixingProblemConfig(x_ref=50.0, y_ref=12.0)
    small = MixingPlantConfig(
        water=PlantConfig(initial_volume_ml=200.0), dye=PlantConfig(initial_volume_ml=200.0)
    )
    _, hi = reachable_levels(small)
    assert 0 < hi < 100
    with pytest.raises(ValueError, match="x_ref must be in"):
        MixingProblemConfig(x_ref=hi + 1.0, y_ref=1.0, plant=small)
    c_lo, c_hi = reachable_concentrations(small, hi - 1.0)
    assert 0 < c_lo < c_hi < 10
    with pytest.raises(ValueError, match="y_ref"):
        MixingProblemConfig(x_ref=hi - 1.0, y_ref=c_lo / 2, plant=small)
    MixingProblemConfig(x_ref=hi - 1.0, y_ref=0.5 * (c_lo + c_hi), plant=small)


def test_task_config_checks():
    with pytest.raises(ValueError, match="mde must be one of normalized-variance"):
        MixingProblemConfig(x_ref=50.0, y_ref=2.0, mde="variance")
    with pytest.raises(ValueError, match="inflation_signs"):
        MixingProblemConfig(x_ref=50.0, y_ref=2.0, inflation_signs=(2, 0))


class _Linear2:
    """A 2-output stand-in model: each pour adds 10 % level; dye pours add 1 g/l."""

    n_features = 5
    n_outputs = 2

    def __init__(self, var=(1.0, 0.01)):
        self.var = np.asarray(var)

    def predict_mean_var(self, Z, *, check_input=True):
        Z = np.asarray(Z)
        mean = np.column_stack([Z[:, 0] + 10.0, Z[:, 1] + Z[:, 2]])
        return mean, np.tile(self.var, (Z.shape[0], 1))


def test_action_table_is_two_bottles_times_the_pouring_grid():
    task = MixingProblem(_Linear2(), MixingProblemConfig(x_ref=50.0, y_ref=2.0))
    assert task.actions.shape == (120, 3)
    assert (task.actions[:60, 0] == 0).all() and (task.actions[60:, 0] == 1).all()
    np.testing.assert_array_equal(task.actions[:60, 1:], task.actions[60:, 1:])
    assert mixing_action_table((1.5,), (0.1, 0.2)).tolist() == [
        [0, 1.5, 0.1],
        [0, 1.5, 0.2],
        [1, 1.5, 0.1],
        [1, 1.5, 0.2],
    ]


def test_step_and_goal_box_reward():
    task = MixingProblem(_Linear2(), MixingProblemConfig(x_ref=50.0, y_ref=2.0))
    states = np.array([[40.0, 1.0], [40.0, 1.0], [40.0, 1.0], [10.0, 2.0]])
    acts = task.actions[[0, 60, 60, 60]]
    nxt, mde = task.step(states, acts)
    np.testing.assert_allclose(nxt, [[50, 1], [50, 2], [50, 2], [20, 3]])
    np.testing.assert_allclose(mde, 1.0 / 2.5**2 + 0.01 / 0.25**2)
    r, t = task.reward_and_terminal(states, acts, nxt, 1)
    # level in the box but concentration 1 (outside 2 +- 0.25): terminal, no reward
    assert t.tolist() == [True, True, True, False]
    assert r.tolist() == [0.0, 1.5, 1.5, 0.0]
    r9, t9 = task.reward_and_terminal(states, acts, nxt, 9)  # k > n_max: all terminal
    assert t9.all() and r9[3] == 0.0  # concentration 3 is outside the box
    np.testing.assert_array_equal(task.reward(states, acts, nxt, 1), r)
    np.testing.assert_array_equal(task.is_terminal(states, acts, nxt, 1), t)


def test_mde_rules():
    tol = np.array([2.5, 0.25])
    var = np.array([[0.0, 0.0], [2.5**2, 0.0], [2.5**2, 0.25**2]])
    np.testing.assert_allclose(mixing_mde(var, tol, "normalized-variance"), [0.0, 1.0, 2.0])
    p = mixing_mde(var, tol, "exceed-tolerance")
    # one sigma = the tolerance: P(|e| > tol) = 1 - erf(1/sqrt 2) = 0.3173 per dimension
    np.testing.assert_allclose(p, [0.0, 0.31731, 1 - (1 - 0.31731) ** 2], atol=1e-4)
    big = mixing_mde(np.array([[1e6, 1e6]]), tol, "exceed-tolerance")
    assert 0.99 < big[0] <= 1.0
    with pytest.raises(ValueError, match="mde must be one of"):
        mixing_mde(var, tol, "variance")


def test_the_task_refuses_a_one_output_model():
    from uamcts.models import GPModel

    with pytest.raises(ValueError, match="5 features"):
        MixingProblem(GPModel(), MixingProblemConfig(x_ref=50.0, y_ref=2.0))


def test_inflation_direction_must_be_chosen():
    task = MixingProblem(_Linear2(), MixingProblemConfig(x_ref=50.0, y_ref=2.0))
    with pytest.raises(ValueError, match="needs inflation_signs"):
        _ = task.inflation_direction
    signed = MixingProblem(
        _Linear2(), MixingProblemConfig(x_ref=50.0, y_ref=2.0, inflation_signs=(1, -1))
    )
    np.testing.assert_allclose(signed.inflation_direction, [2.5, -0.25])


def test_directed_inflation_in_the_engine():
    from uamcts.engine.examples import ToyFillProblem
    from uamcts.engine.strategies import DirectedInflatedModelStep, InflatedModelStep

    plain = InflatedModelStep(0.5)
    assert (
        plain.for_problem(ToyFillProblem([1.0], [0.0], 5.0, 6.0)) is plain
    )  # the 1-d path is unchanged
    task = MixingProblem(
        _Linear2(), MixingProblemConfig(x_ref=50.0, y_ref=2.0, inflation_signs=(1, -1))
    )
    step = plain.for_problem(task)
    assert isinstance(step, DirectedInflatedModelStep)
    out = step.next_states(np.array([[10.0, 1.0]]), np.array([2.0]))
    np.testing.assert_allclose(out, [[10.0 + 0.5 * 2 * 2.5, 1.0 - 0.5 * 2 * 0.25]])
    unsigned = MixingProblem(_Linear2(), MixingProblemConfig(x_ref=50.0, y_ref=2.0))
    with pytest.raises(ValueError, match="needs inflation_signs"):
        plain.for_problem(unsigned)


@pytest.mark.parametrize("name", __import__("uamcts").planner_names())
def test_every_planner_plans_on_the_mixing_task(name):
    from uamcts.engine.planner import make_planner

    cfg = MixingProblemConfig(x_ref=50.0, y_ref=2.0, inflation_signs=(1, 0))
    planner = make_planner(name, MixingProblem(_Linear2(), cfg), rng=0, w=0.1, iterations=50)
    action, _ = planner.plan(np.array([0.0, 0.0]))
    assert any((row == action).all() for row in planner.problem.actions)


def test_the_other_mde_rule_through_the_task_and_a_planner():
    from uamcts.engine.planner import make_planner

    cfg = MixingProblemConfig(x_ref=50.0, y_ref=2.0, mde="exceed-tolerance")
    task = MixingProblem(_Linear2(var=(2.5**2, 0.0)), cfg)
    _, mde = task.step(np.zeros((3, 2)), task.actions[:3])
    np.testing.assert_allclose(mde, 0.31731, atol=1e-4)
    action, _ = make_planner("ua-mcts-1", task, rng=0, iterations=30).plan(np.zeros(2))
    assert action.shape == (3,)


@pytest.mark.parametrize("reward", ["paper", "goal-only"])
def test_reward_of_one_row_is_the_batch_rule(reward):
    task = MixingProblem(_Linear2(), MixingProblemConfig(x_ref=50.0, y_ref=2.0, reward=reward))
    rng = np.random.default_rng(0)
    nxt = np.column_stack([rng.uniform(40.0, 60.0, 400), rng.uniform(1.0, 3.0, 400)])
    nxt[:4] = [[47.5, 1.75], [52.5, 2.25], [47.4999, 2.0], [50.0, 2.2501]]  # the edges
    s, a = np.zeros((400, 2)), task.actions[np.zeros(400, dtype=int)]
    for k in (1, 8, 9):
        r, t = task.reward_and_terminal(s, a, nxt, k)
        assert r.any() and not r.all()
        for i in range(400):
            r1, t1 = task.reward_and_terminal(s[i : i + 1], a[i : i + 1], nxt[i : i + 1], k)
            assert r1.tolist() == [r[i]] and t1.tolist() == [t[i]] and t1.dtype == bool
