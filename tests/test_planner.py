"""The planner loop, the phase strategies and the trap problem."""

import json

import numpy as np
import pytest

import uamcts
from uamcts.engine import scores
from uamcts.engine.context import TableContext
from uamcts.engine.examples import ToyFillProblem, trap_problem
from uamcts.engine.problem import Problem
from uamcts.engine.strategies import (
    FullExpansion,
    ModelStep,
    SigmoidExpansion,
    UA0Backup,
    UA0Expansion,
)
from uamcts.engine.tree import TableTree, Tree


def _ctx(problem, max_depth=50):
    return TableContext(problem, ModelStep(), max_depth)


@pytest.mark.parametrize("seed", range(5))
def test_trap_uncertainty_aware_planners_prefer_accurate_action(seed):
    problem = trap_problem()
    chosen = {}
    for name in uamcts.planner_names(paper=True):
        planner = uamcts.make_planner(name, problem, iterations=400, seconds=None, rng=seed)
        action, info = planner.plan([0.0])
        chosen[name] = float(action[0])
        assert info.iterations == 400
    assert chosen["mcts"] == 10.0
    assert chosen["mcts-inflated"] == 5.0
    assert chosen["ua-mcts-1"] == 5.0
    assert chosen["ua-mcts-0"] == 5.0


def test_alg1_first_iteration_simulates_from_root_then_expands():
    problem = trap_problem()
    planner = uamcts.make_planner("mcts", problem, iterations=1, seconds=None, rng=0)
    _, info = planner.plan([0.0])
    # The single iteration simulated from the unvisited root; the decision then had to
    # expand it, so every child has N = 0 and the random keys pick the action.
    assert all(c.N == 0 for c in info.children)
    picks = {
        uamcts.make_planner("mcts", problem, iterations=1, seconds=None, rng=s)
        .plan([0.0])[1]
        .action_index
        for s in range(40)
    }
    assert picks == {0, 1, 2}
    planner2 = uamcts.make_planner("mcts", problem, iterations=2, seconds=None, rng=0)
    _, info2 = planner2.plan([0.0])
    assert sum(c.N for c in info2.children) == 1


def test_sigmoid_expansion_keep_frequency_matches_probability():
    mde = np.array([0.0, 0.05, 0.1, 0.15, 0.2])
    problem = ToyFillProblem(delta=[1, 2, 3, 4, 5], mde=mde, low=100.0, high=200.0)
    p = scores.keep_probability(mde, 10.0)
    none_kept = np.prod(1.0 - p)
    expected = p.copy()
    expected[0] += none_kept  # the fallback keeps the lowest-MDE child
    ctx = _ctx(problem)
    rng = np.random.default_rng(123)
    trials = 4000
    counts = np.zeros(5)
    exp = SigmoidExpansion(h=10.0)
    for _ in range(trials):
        tree = TableTree(np.array([0.0]))
        exp.expand(tree, 0, ctx, rng)
        counts[tree.action[tree.children(0)]] += 1
        assert tree.n_children[0] >= 1
    freq = counts / trials
    half_width = 3.29 * np.sqrt(expected * (1 - expected) / trials)  # 99.9 % binomial
    assert np.all(np.abs(freq - expected) <= half_width), (freq, expected)


def test_sigmoid_expansion_never_leaves_node_childless():
    problem = ToyFillProblem(delta=[1, 2], mde=[0.0, 1e9], low=100.0, high=200.0)
    ctx = _ctx(problem)
    rng = np.random.default_rng(0)
    for _ in range(200):
        tree = TableTree(np.array([0.0]))
        child = SigmoidExpansion(h=1e6).expand(tree, 0, ctx, rng)
        assert tree.n_children[0] >= 1
        assert tree.action[child] == 0


def test_ua0_expansion_drop_frequency():
    u = np.array([1.0, 3.0, 0.0])
    problem = ToyFillProblem(delta=[1, 2, 3], mde=u, low=100.0, high=200.0)
    tau = 0.2
    ctx = _ctx(problem)
    rng = np.random.default_rng(7)
    trials = 4000
    dropped = np.zeros(3)
    for _ in range(trials):
        tree = TableTree(np.array([0.0]))
        first = UA0Expansion(tau).expand(tree, 0, ctx, rng)
        assert first == int(tree.first_child[0])
        kept = set(tree.action[tree.children(0)].tolist())
        for a in range(3):
            dropped[a] += a not in kept
    expected = (1 - tau) * u / u.sum()
    freq = dropped / trials
    half_width = 3.29 * np.sqrt(expected * (1 - expected) / trials) + 1e-12
    assert np.all(np.abs(freq - expected) <= half_width), (freq, expected)


def test_ua0_backup_hand_computed():
    tree = TableTree(np.array([0.0]))
    tree.add_children(
        0,
        np.array([0, 1]),
        np.array([[1.0], [2.0]]),
        np.array([0.0, 0.1]),
        np.array([0.0, 2.0]),
        np.array([False, True]),
        np.zeros(2),
    )
    UA0Backup(tau=0.1, gamma=1.0).backup(tree, [0, 2], 1.0)
    w = 0.2689414213699951  # softmax(-[0, 0.1] / 0.1)[1]
    assert tree.Q[2] == pytest.approx(1.0) and tree.N[2] == 1
    assert tree.Q[0] == pytest.approx((1.0 + 2.0) * w, rel=1e-12) and tree.N[0] == 1
    assert tree.weighted_child_visits[0] == pytest.approx(w, rel=1e-12)


def test_sum_backup_includes_edge_rewards():
    planner = uamcts.make_planner("mcts", trap_problem(), iterations=50, seconds=None, rng=3)
    _, info = planner.plan([0.0])
    for c in info.children:
        if c.terminal and c.N:
            assert c.mean_value == pytest.approx(c.reward)


def test_inflated_step_shifts_prediction():
    problem = trap_problem()
    planner = uamcts.make_planner(
        "mcts-inflated", problem, w=2.0, iterations=20, seconds=None, rng=0, keep_tree=True
    )
    _, info = planner.plan([0.0])
    tree = info.tree
    kids = tree.children(0)
    xs = {int(tree.action[c]): float(tree.states[c, 0]) for c in kids}
    assert xs == {0: 1.0, 1: 5.0, 2: 10.0 + 2.0 * 5.0}


def test_time_budget_stops_and_reports():
    planner = uamcts.make_planner("ua-mcts-1", trap_problem(), seconds=0.05, rng=0)
    _, info = planner.plan([0.0])
    assert info.elapsed_s >= 0.05  # stopped by the clock (how many iterations fit: the machine's)
    both = uamcts.make_planner("mcts", trap_problem(), iterations=7, seconds=30.0, rng=0)
    _, info2 = both.plan([0.0])
    assert info2.iterations == 7


def test_plan_budget_override_and_rng_sequence():
    planner = uamcts.make_planner("mcts", trap_problem(), iterations=10, seconds=None, rng=5)
    _, a = planner.plan([0.0], iterations=33)
    assert a.iterations == 33
    again = uamcts.make_planner("mcts", trap_problem(), iterations=10, seconds=None, rng=5)
    _, b = again.plan([0.0], iterations=33)
    assert (a.children, a.action_index, a.tree_size) == (b.children, b.action_index, b.tree_size)


def _tree_arrays(tree):
    n = tree.size
    return [getattr(tree, f)[:n].copy() for f in Tree.FIELDS]


@pytest.mark.parametrize("name", uamcts.planner_names(paper=True))
def test_same_seed_same_tree(name):
    problem = ToyFillProblem(delta=[0.5, 1.5, 3, 4], mde=[0.1, 0.0, 2.0, 0.7], low=6, high=8)
    trees = []
    for _ in range(2):
        planner = uamcts.make_planner(
            name, problem, iterations=120, seconds=None, rng=42, keep_tree=True
        )
        _, info = planner.plan([0.0])
        trees.append(_tree_arrays(info.tree))
    for x, y in zip(*trees, strict=True):
        np.testing.assert_array_equal(x, y)
    planner = uamcts.make_planner(
        name, problem, iterations=120, seconds=None, rng=43, keep_tree=True
    )
    _, other = planner.plan([0.0])
    assert any(
        x.shape != y.shape or not np.array_equal(x, y)
        for x, y in zip(trees[0], _tree_arrays(other.tree), strict=True)
    )


def test_tree_export_json_dot_and_text():
    planner = uamcts.make_planner(
        "ua-mcts-1", trap_problem(), iterations=200, seconds=None, rng=0, keep_tree=True
    )
    _, info = planner.plan([0.0])
    tree = info.tree
    d = tree.to_dict()
    json.dumps(d)

    def count(node):
        return 1 + sum(count(c) for c in node["children"])

    assert count(d) == tree.size
    shallow = tree.to_dict(max_depth=1)
    assert count(shallow) == 1 + tree.n_children[0]
    assert json.loads(tree.to_json(max_depth=1)) == shallow
    dot = tree.to_dot(max_depth=None)
    assert dot.startswith("digraph") and dot.count("->") == tree.size - 1
    text = planner.render_tree(tree, max_depth=1, min_visits=0)
    assert len(text.splitlines()) == 1 + tree.n_children[0]
    assert "delta=5" in text and text.splitlines()[0].startswith("root N=200")
    assert json.dumps(info.to_dict())


class _BadProblem(Problem):
    state_dim = 1

    def __init__(self, kind):
        self.kind = kind
        self.actions = np.array([[1.0], [2.0]])

    def step(self, states, actions):
        b = states.shape[0]
        nxt = states + actions
        mde = np.zeros(b)
        if self.kind == "nan":
            nxt = nxt * np.nan
        elif self.kind == "inf-mde":
            mde = mde + np.inf
        elif self.kind == "neg-mde":
            mde = mde - 1.0
        elif self.kind == "shape":
            nxt = nxt[:, 0]
        elif self.kind == "mde-shape":
            mde = np.zeros((b, 2))
        return nxt, mde

    def is_terminal(self, states, actions, next_states, k):
        return next_states[:, 0] > 3

    def reward(self, states, actions, next_states, k):
        return np.where(next_states[:, 0] > 3, 1.0, 0.0)


@pytest.mark.parametrize(
    ("kind", "match"),
    [
        ("nan", "non-finite next_states"),
        ("inf-mde", "mde outside"),
        ("neg-mde", "mde outside"),
        ("shape", "next_states of shape"),
        ("mde-shape", "mde of shape"),
    ],
)
def test_bad_model_output_raises_clear_error(kind, match):
    planner = uamcts.make_planner("mcts", _BadProblem(kind), iterations=5, seconds=None, rng=0)
    with pytest.raises(uamcts.ModelOutputError, match=match):
        planner.plan([0.0])


@pytest.mark.parametrize(
    ("params", "match"),
    [
        ({"tau": 0.0}, r"tau must be > 0"),
        ({"tau": -1.0}, r"tau must be > 0"),
        ({"tau": float("nan")}, r"tau must be a finite number > 0"),
        ({"h": -0.5}, r"h must be >= 0"),
        ({"w": -2.0}, r"w must be >= 0"),
        ({"c_uct": 0.0}, r"c_uct must be > 0"),
        ({"iterations": 0}, r"iterations must be an integer in \[1, 1000000000\]"),
        ({"iterations": -5}, r"iterations must be an integer in \[1, 1000000000\]"),
        ({"iterations": 10**10}, r"iterations must be an integer in \[1, 1000000000\]"),
        ({"seconds": -0.5}, r"seconds must be in \(0, 3600\]"),
        ({"seconds": 1e5}, r"seconds must be in \(0, 3600\]"),
        ({"seconds": None, "iterations": None}, r"a budget is required"),
        ({"max_depth": 0}, r"max_depth must be an integer >= 1"),
        ({"n_rollouts": 0}, r"n_rollouts must be an integer >= 1"),
        ({"gamma": 1.5}, r"gamma must be in \(0, 1\]"),
    ],
)
def test_parameter_validation_names_parameter_and_range(params, match):
    with pytest.raises(ValueError, match=match):
        uamcts.make_planner("ua-mcts-1", trap_problem(), **params)


def test_other_validation_errors():
    with pytest.raises(ValueError, match="planner must be one of mcts"):
        uamcts.make_planner("uct", trap_problem())
    with pytest.raises(TypeError, match="unknown planner parameter"):
        uamcts.make_planner("mcts", trap_problem(), temperature=1.0)
    with pytest.raises(TypeError, match="iterations must be an integer"):
        uamcts.make_planner("mcts", trap_problem(), iterations=2.5)
    planner = uamcts.make_planner("mcts", trap_problem(), iterations=5, seconds=None)
    with pytest.raises(ValueError, match=r"state must have shape \(1\)"):
        planner.plan([0.0, 1.0])
    with pytest.raises(ValueError, match="state must contain only finite"):
        planner.plan([float("nan")])
    with pytest.raises(ValueError, match=r"seconds must be in \(0, 3600\]"):
        planner.plan([0.0], seconds=0.0)
    with pytest.raises(TypeError, match="rng must be"):
        uamcts.make_planner("mcts", trap_problem(), rng="seed")
    empty = _BadProblem("ok")
    empty.actions = np.zeros((0, 1))
    with pytest.raises(ValueError, match=r"problem\.actions is empty"):
        uamcts.make_planner("mcts", empty)
    with pytest.raises(TypeError, match="problem must be an instance"):
        uamcts.make_planner("mcts", object())


class _MaskedProblem(_BadProblem):
    def __init__(self):
        super().__init__("ok")

    def legal_mask(self, states):
        # Only action 0 is legal below 2; nothing is legal at or above 10.
        b = states.shape[0]
        m = np.ones((b, 2), dtype=bool)
        m[states[:, 0] < 2, 1] = False
        m[states[:, 0] >= 10] = False
        return m


def test_legal_mask_respected_everywhere():
    planner = uamcts.make_planner(
        "mcts", _MaskedProblem(), iterations=100, seconds=None, rng=0, keep_tree=True
    )
    action, info = planner.plan([0.0])
    assert float(action[0]) == 1.0
    assert [c.action_index for c in info.children] == [0]
    with pytest.raises(ValueError, match="no legal action"):
        planner.plan([10.0])


def test_full_expansion_batches_model_calls():
    problem = ToyFillProblem(delta=np.arange(1, 31), mde=np.zeros(30), low=1e9, high=2e9, n_max=3)
    ctx = _ctx(problem)
    tree = TableTree(np.array([0.0]))
    FullExpansion().expand(tree, 0, ctx, np.random.default_rng(0))
    assert ctx.model_calls == 1 and ctx.model_rows == 30


@pytest.mark.parametrize("name", uamcts.planner_names(paper=True))
def test_growth_tally_counts_the_iterations_that_call_the_model(name):
    """``growth_iterations`` are the iterations that expanded or simulated: every one of
    them on a problem whose plans never end early, fewer once a tree has terminal
    leaves; the same count with and without the compiled kernels; their time lies within
    the search time."""
    from uamcts.engine import _kernels

    counts = []
    for compiled in (False, True):
        previous = _kernels.set_enabled(compiled)
        try:
            # The trap problem ends every plan after one action: most iterations of 300
            # revisit a terminal child and call no model.
            planner = uamcts.make_planner(name, trap_problem(), iterations=300, seconds=None, rng=1)
            _, info = planner.plan([0.0])
        finally:
            _kernels.set_enabled(previous)
        assert 0 < info.growth_iterations < info.iterations
        assert 0.0 < info.growth_s <= info.elapsed_s
        counts.append(info.growth_iterations)
    assert counts[0] == counts[1]
    # The toy fill problem with a depth limit far away: the first iterations all grow.
    problem = ToyFillProblem([1.0, 2.0], [0.1, 0.2], low=1000.0, high=2000.0)
    toy = uamcts.make_planner(name, problem, iterations=5, seconds=None, rng=0)
    _, info = toy.plan([0.0])
    assert info.growth_iterations == 5


@pytest.mark.parametrize("name", uamcts.planner_names(paper=True))
def test_compiled_chunk_sizes_change_no_tree(name, monkeypatch):
    """The compiled loop runs model-free iterations in chunks; their size (fixed for an
    iteration budget, adaptive for a time budget) must not change the tree."""
    from uamcts.engine import _kernels
    from uamcts.engine import planner as planner_module

    if not _kernels.HAVE_NUMBA:
        pytest.skip("numba is not installed")
    trees = []
    for chunk_max in (1, 3, 1 << 16):
        monkeypatch.setattr(planner_module, "_CHUNK_MAX", chunk_max)
        p = uamcts.make_planner(
            name, trap_problem(), iterations=500, seconds=None, rng=2, keep_tree=True
        )
        _, info = p.plan([0.0])
        t = info.tree
        trees.append((t.N[: t.size].tobytes(), t.Q[: t.size].tobytes(), info.action_index))
    assert trees[0] == trees[1] == trees[2]


class _TwoSteps(Problem):
    """+1 per step with MDE 1; the transition to 2 is terminal and earns 2."""

    actions = np.array([[1.0]])

    def step(self, states, actions):
        return states + actions, np.ones(states.shape[0])

    def is_terminal(self, states, actions, next_states, k):
        return next_states[:, 0] >= 2.0

    def reward(self, states, actions, next_states, k):
        return np.where(next_states[:, 0] >= 2.0, 2.0, 0.0)


@pytest.mark.parametrize("n_rollouts", [1, 3])
def test_ua0_rollouts_discount_only_the_uncertainty(n_rollouts):
    # The baseline: G_j = sum_t r_t (undiscounted), U_j = sum_t gamma^t u_t.
    from uamcts.engine.strategies import UA0Rollout, _rollouts

    ctx = _ctx(_TwoSteps())
    G, U = _rollouts(ctx, np.array([0.0]), 0, n_rollouts, 0.5, np.random.default_rng(0))
    assert pytest.approx([2.0] * n_rollouts) == G  # 0 then 2; discounted it would be 1.0
    assert pytest.approx([1.0 + 0.5] * n_rollouts) == U
    value = UA0Rollout(n_rollouts, 0.1, 0.5).simulate(
        ctx, np.array([0.0]), 0, np.random.default_rng(0)
    )
    assert value == pytest.approx(2.0)
