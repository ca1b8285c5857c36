"""The pouring task's reward, terminal check, grid and validation (Sec. V-A)."""

import numpy as np
import pytest

import uamcts
from uamcts.models import VarianceMDEMixin
from uamcts.pouring.problem import PouringProblem, PouringProblemConfig, action_grid

ALPHAS = (1.0, 1.25, 1.5)
DURATIONS = (0.1, 0.2)


class LinearModel(VarianceMDEMixin):
    """x_next = x + 10 alpha d, variance = alpha (a stand-in for a GP)."""

    n_features = 3

    def predict_mean_var_prior(self, Z, *, check_input=True):
        Z = np.asarray(Z)
        return Z[:, 0] + 10.0 * Z[:, 1] * Z[:, 2], Z[:, 1].copy(), np.full(len(Z), 4.0)


def _task(**kw):
    cfg = dict(x_ref=50.0, alphas=ALPHAS, durations=DURATIONS)
    cfg.update(kw)
    return PouringProblem(LinearModel(), PouringProblemConfig(**cfg))


def test_action_grid_alpha_major():
    g = action_grid([1.0, 2.0], [0.1, 0.2, 0.3])
    assert g.shape == (6, 2)
    np.testing.assert_array_equal(g[:3, 0], [1.0, 1.0, 1.0])
    np.testing.assert_array_equal(g[:3, 1], [0.1, 0.2, 0.3])


def test_reward_and_terminal_hand_computed():
    task = _task(n_max=8)
    s = np.zeros((4, 1))
    a = task.actions[:4]
    nxt = np.array([[48.0], [53.0], [40.0], [52.5]])
    np.testing.assert_array_equal(task.is_terminal(s, a, nxt, 0), [True, True, False, True])
    np.testing.assert_allclose(task.reward(s, a, nxt, 0), [2.0, 0.0, 0.0, 2.0])
    np.testing.assert_allclose(task.reward(s, a, nxt, 2), [4 / 3, 0.0, 0.0, 4 / 3])
    # k > N_max: every transition is terminal; the paper's reward pays below the goal too.
    np.testing.assert_array_equal(task.is_terminal(s, a, nxt, 9), [True] * 4)
    np.testing.assert_allclose(task.reward(s, a, nxt, 9), [1.1, 0.0, 1.1, 1.1])
    np.testing.assert_array_equal(task.is_terminal(s, a, nxt, 8), [True, True, False, True])
    goal_only = _task(n_max=8, reward="goal-only")
    np.testing.assert_allclose(goal_only.reward(s, a, nxt, 9), [1.1, 0.0, 0.0, 1.1])


def test_step_uses_model_and_monotone_option():
    task = _task()
    s = np.array([[30.0], [30.0]])
    a = np.array([[1.0, 0.1], [1.5, 0.2]])
    nxt, mde = task.step(s, a)
    np.testing.assert_allclose(nxt[:, 0], [31.0, 33.0])
    np.testing.assert_allclose(mde, [1.0, 1.5])

    class Backflow(LinearModel):
        def predict_mean_var_prior(self, Z, *, check_input=True):
            m, v, p = super().predict_mean_var_prior(Z)
            return m - 5.0, v, p

    raw = PouringProblem(
        Backflow(), PouringProblemConfig(x_ref=50.0, alphas=ALPHAS, durations=DURATIONS)
    )
    clip = PouringProblem(
        Backflow(),
        PouringProblemConfig(x_ref=50.0, alphas=ALPHAS, durations=DURATIONS, monotone=True),
    )
    assert raw.step(s, a)[0][0, 0] == pytest.approx(26.0)
    assert clip.step(s, a)[0][0, 0] == pytest.approx(30.0)


def test_mde_kind_needs_capable_model():
    class NoPrior(LinearModel):
        mde_kinds = ("variance", "std")

    assert _task(mde="std").step(np.zeros((1, 1)), np.array([[2.0, 0.1]]))[1] == pytest.approx(
        [np.sqrt(2.0)]
    )
    with pytest.raises(ValueError, match="mde='normalized' is not offered by NoPrior"):
        PouringProblem(NoPrior(), PouringProblemConfig(x_ref=50.0, mde="normalized"))


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"x_ref": 0.0}, r"x_ref must be in \(0, 100\)"),
        ({"x_ref": 100.0}, r"x_ref must be in \(0, 100\)"),
        ({"tolerance": 0.0}, r"tolerance must be in \(0, 50\]"),
        ({"n_max": -1}, r"n_max must be an integer >= 0"),
        ({"reward": "dense"}, r"reward must be one of paper, goal-only"),
        ({"mde": "var"}, r"mde must be one of variance, std, normalized"),
        ({"alphas": ()}, r"alphas and durations must each hold"),
        ({"alphas": (1.0, 1.0)}, r"alphas must hold distinct values"),
        ({"durations": (0.1, float("nan"))}, r"durations must contain only finite"),
    ],
)
def test_config_validation(kw, match):
    with pytest.raises(ValueError, match=match):
        _task(**kw)


def test_model_validation():
    with pytest.raises(TypeError, match=r"model must be a uamcts\.models\.UncertainRegressor"):
        PouringProblem(object(), PouringProblemConfig(x_ref=50, alphas=ALPHAS, durations=DURATIONS))

    class TwoFeatures(LinearModel):
        n_features = 2

    with pytest.raises(ValueError, match="model must take 3 features"):
        PouringProblem(
            TwoFeatures(), PouringProblemConfig(x_ref=50, alphas=ALPHAS, durations=DURATIONS)
        )


@pytest.mark.parametrize("name", uamcts.planner_names(paper=True))
def test_planners_run_on_the_task(name):
    task = _task(x_ref=40.0)
    planner = uamcts.make_planner(name, task, iterations=200, seconds=None, rng=1)
    action, info = planner.plan([30.0])
    assert any(np.array_equal(action, row) for row in task.actions)
    assert info.iterations == 200
    assert "alpha=" in task.describe_action(info.action_index)


def test_continuous_task_has_the_plant_limits_and_plans_inside_them():
    task = _task(actions="continuous")
    box = task.action_space
    assert box.low == (1.5, 0.1) and box.high == (2.25, 1.5) and box.names == ("alpha", "d")
    for name in uamcts.planner_names(paper=True):
        planner = uamcts.make_planner(name, task, rng=0, iterations=200, seconds=None)
        action, info = planner.plan(np.array([10.0]))
        assert box.contains(action[None, :]).all()
        assert info.action_index >= 0 and len(info.children) >= 1
    narrow = _task(actions="continuous", alpha_box=(1.6, 1.7), d_box=(0.2, 0.3))
    assert narrow.action_space.low == (1.6, 0.2) and narrow.with_target(30.0).action_space


def test_continuous_task_takes_a_sampler_and_refuses_one_on_the_grid():
    def near_data(states, rng):
        return np.column_stack([np.full(len(states), 2.0), rng.uniform(0.4, 0.6, len(states))])

    task = _task(actions="continuous")
    task = PouringProblem(task.model, task.config, sampler=near_data)
    planner = uamcts.make_planner("ua-mcts-1", task, rng=0, iterations=100, seconds=None)
    action, _ = planner.plan(np.array([0.0]))
    assert action[0] == 2.0 and 0.4 <= action[1] <= 0.6
    assert task.with_target(40.0).action_sampler is near_data
    with pytest.raises(ValueError, match="sampler proposes continuous actions"):
        PouringProblem(LinearModel(), PouringProblemConfig(x_ref=50.0), sampler=near_data)


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"actions": "box"}, "actions must be one of grid, continuous; got 'box'"),
        ({"alpha_box": (2.0, 1.5)}, r"alpha_box must be \(low, high\) with low < high"),
        ({"d_box": (0.1,)}, "d_box must have shape"),
    ],
)
def test_continuous_config_validation(kw, match):
    with pytest.raises(ValueError, match=match):
        PouringProblemConfig(x_ref=50.0, **kw)


def test_the_oracle_refuses_continuous_actions():
    from uamcts.pouring.oracle import NominalPlantModel

    oracle = NominalPlantModel.__new__(NominalPlantModel)  # the check needs no table
    with pytest.raises(ValueError, match="NominalPlantModel predicts the actions of its grid"):
        PouringProblem(oracle, PouringProblemConfig(x_ref=50.0, actions="continuous"))
