"""The mixing task's legal actions: a bottle the state says is empty cannot be chosen."""

from __future__ import annotations

import numpy as np
import pytest

from uamcts import planner_names
from uamcts.engine.planner import make_planner
from uamcts.mixing import MixingPlant, MixingPlantConfig, MixingProblem, MixingProblemConfig
from uamcts.mixing.problem import reachable_concentrations, reachable_levels
from uamcts.pouring.plant import PlantConfig

C = 10.0  # the default concentrate, g/l


class _Volumes:
    """A 2-output stand-in model that pours 40 ml of the chosen bottle (no noise)."""

    n_features, n_outputs = 5, 2

    def __init__(self, receiver) -> None:
        self.rec = receiver

    def predict_mean_var(self, Z, *, check_input=True):
        Z = np.asarray(Z)
        v = self.rec.volume_for_level(Z[:, 0])
        dye = Z[:, 1] * v / C + 40.0 * Z[:, 2]
        v2 = v + 40.0
        mean = np.column_stack([self.rec.level_pct(v2), C * dye / v2])
        return mean, np.tile([0.5, 0.01], (Z.shape[0], 1))


def _task(water_ml=150.0, dye_ml=750.0, **kw):
    plant = MixingPlantConfig(
        water=PlantConfig(initial_volume_ml=water_ml), dye=PlantConfig(initial_volume_ml=dye_ml)
    )
    kw.setdefault("x_ref", 60.0)
    kw.setdefault("y_ref", 7.0)
    cfg = MixingProblemConfig(plant=plant, inflation_signs=(1, 0), **kw)
    return MixingProblem(_Volumes(plant.water.receiver), cfg)


def _state(task, water_ml, dye_ml):
    v = water_ml + dye_ml
    level = float(task.config.plant.water.receiver.level_pct(v))
    return np.array([level, C * dye_ml / v if v else 0.0])


def test_full_bottles_keep_the_fast_path():
    task = _task()
    states = np.array([[0.0, 0.0], [20.0, 3.0], [-0.5, -0.1], [29.0, 9.0]])
    assert task.legal_mask(states) is None
    assert task.legal_mask(states[:1]) is None and task.legal_mask(states[:0]) is None
    # the default bottles (750 ml) cannot empty into the 578 ml receiver
    dflt = MixingProblem(task.model, MixingProblemConfig(x_ref=50.0, y_ref=2.0))
    assert dflt.legal_mask(np.array([[115.0, 5.0], [200.0, 20.0]])) is None


def test_an_empty_water_bottle_forbids_exactly_the_water_actions():
    task = _task()
    states = np.stack(
        [_state(task, 150.0, 50.0), _state(task, 100.0, 50.0), _state(task, 149.0, 1.0)]
    )
    mask = task.legal_mask(states)
    assert mask.shape == (3, 120) and mask.dtype == bool
    water = task.actions[:, 0] == 0
    np.testing.assert_array_equal(mask[0], ~water)
    assert mask[1].all() and mask[2].all()
    np.testing.assert_array_equal(task.empty_bottles(states), [[1, 0], [0, 0], [0, 0]])
    # predicted states beyond the physical range are clipped, not extrapolated
    out = np.array([[130.0, 12.0], [130.0, -1.0]])  # above the brim
    np.testing.assert_array_equal(task.empty_bottles(out), [[False, False], [True, False]])


@pytest.mark.parametrize("name", planner_names())
def test_no_planner_chooses_the_empty_water_bottle(name):
    task = _task()
    root = _state(task, 150.0, 50.0)
    planner = make_planner(name, task, rng=0, iterations=300, w=0.05, keep_tree=True)
    for _ in range(3):
        action, info = planner.plan(root)
        assert action[0] == 1.0
        assert all(c.action[0] == 1.0 for c in info.children)
        tree = info.tree
        # nowhere in the tree does a water pour follow a state with an empty water bottle
        for v in range(tree.n_nodes):
            kids = tree.children(v)
            if kids.size and task.empty_bottles(tree.states[v][None, :])[0, 0]:
                assert (task.actions[tree.action[kids], 0] == 1).all()


def _plant_and_task(water: PlantConfig, dye: PlantConfig):
    plant_cfg = MixingPlantConfig(water=water, dye=dye)
    _, top = reachable_levels(plant_cfg)
    x_ref = 0.5 * top
    c_lo, c_hi = reachable_concentrations(plant_cfg, x_ref)
    cfg = MixingProblemConfig(x_ref=x_ref, y_ref=0.5 * (c_lo + c_hi), plant=plant_cfg)
    return MixingPlant(plant_cfg, seed=0), MixingProblem(_Volumes(plant_cfg.water.receiver), cfg)


def _flags(task, plant):
    return task.empty_bottles(np.array([plant.true_state()]))[0].tolist()


def test_the_rule_agrees_with_the_plant():
    plant, task = _plant_and_task(
        PlantConfig(initial_volume_ml=130.0, noise=False),
        PlantConfig(initial_volume_ml=160.0, noise=False),
    )
    seen = {tuple(_flags(task, plant))}
    for bottle, d in ((0, 0.4), (1, 0.3)):  # short pours: several before each is empty
        for _ in range(40):
            if plant.is_empty(bottle):
                break
            plant.pour(bottle, 2.25, d)
            assert _flags(task, plant) == [plant.is_empty(0), plant.is_empty(1)]
            seen.add(tuple(_flags(task, plant)))
        assert plant.is_empty(bottle)
    assert seen == {(False, False), (True, False), (True, True)}
    assert task.legal_mask(np.array([plant.true_state()])).tolist() == [[False] * 120]


def test_the_rule_counts_the_retained_volume_at_alpha_max():
    # V_ret(1.7 rad) is about 19.6 ml: a 15 ml water bottle is empty from the start
    plant, task = _plant_and_task(
        PlantConfig(initial_volume_ml=15.0, alpha_max=1.7, noise=False),
        PlantConfig(noise=False),
    )
    assert plant.is_empty(0) and not plant.is_empty(1)
    assert _flags(task, plant) == [True, False]
    plant.pour(1, 2.0, 1.0)
    assert _flags(task, plant) == [True, False]
    # a 40 ml one drains towards 19.6 ml but never below: it is never empty
    plant, task = _plant_and_task(
        PlantConfig(initial_volume_ml=40.0, alpha_max=1.7, noise=False),
        PlantConfig(noise=False),
    )
    for _ in range(5):
        plant.pour(0, 1.7, 1.5)
        assert _flags(task, plant) == [False, False] and not plant.is_empty(0)


class _NeverEnds(MixingProblem):
    """Only the depth limit ends a plan: rollouts reach states with no legal action."""

    def reward_and_terminal(self, states, actions, next_states, k):
        n = states.shape[0]
        return np.zeros(n), np.zeros(n, dtype=bool)


def test_a_state_with_both_bottles_empty_has_no_legal_action():
    plant_cfg = MixingPlantConfig(
        water=PlantConfig(initial_volume_ml=100.0), dye=PlantConfig(initial_volume_ml=100.0)
    )
    cfg = MixingProblemConfig(x_ref=30.0, y_ref=5.0, plant=plant_cfg, inflation_signs=(1, 0))
    task = MixingProblem(_Volumes(plant_cfg.water.receiver), cfg)
    both = _state(task, 100.0, 100.0)
    assert not task.legal_mask(both[None, :]).any()
    for name in planner_names():
        with pytest.raises(ValueError, match="state has no legal action"):
            make_planner(name, task, rng=0, iterations=10).plan(both)
    never = _NeverEnds(task.model, cfg)
    # One dye pour from here empties both bottles: every child of the root is a dead end.
    near = _state(task, 100.0, 60.0)
    # Five 40-ml pours from here empty both: each rollout ends by then, not at the depth
    # limit (50): at most 1 expansion call and 5 rollout steps per iteration.
    far = _state(task, 40.0, 0.0)
    for name in planner_names():
        planner = make_planner(name, never, rng=1, iterations=300, w=0.05, keep_tree=True)
        action, info = planner.plan(near)
        assert action[0] == 1.0
        tree = info.tree
        n = tree.n_nodes
        dead = task.empty_bottles(tree.states[:n]).all(axis=1)
        assert dead[tree.children(0)].all(), name
        assert (tree.n_children[:n][dead] == 0).all()
        assert tree.terminal[:n][dead & (tree.N[:n] > 1)].all()  # expansion: a dead end
        _, info = planner.plan(far)
        assert info.model_calls <= 6 * info.iterations, name
