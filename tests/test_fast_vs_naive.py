"""The engine's fast path builds the same tree as the straightforward reference.

Three implementations of each planner on the pouring task, for the same seed and
iteration budget:

* the naive reference (:mod:`uamcts.bench.naive`): node objects, scores with
  ``math``, one scikit-learn ``predict`` per child and per rollout step;
* the engine with its numpy strategies (``_kernels.set_enabled(False)``);
* the engine with its compiled kernels (when numba is installed).

The two engine paths must agree bit for bit; the naive tree must have the same
nodes, actions, visit counts and terminal flags, with values equal to the last bits
of the two GP implementations.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import uamcts
from uamcts.bench.naive import NaivePouringPlanner, naive_tree_arrays
from uamcts.engine import _kernels
from uamcts.engine.registry import planner_names
from uamcts.engine.tree import Tree
from uamcts.models.gp import GPModel
from uamcts.pouring.problem import PouringProblem, PouringProblemConfig


@pytest.fixture(scope="module")
def model():
    rng = np.random.default_rng(4)
    n = 12
    level = rng.uniform(0.0, 60.0, n)
    alpha = rng.choice([1.5, 1.75, 2.0, 2.25], n)
    d = rng.choice(np.round(np.arange(1, 16) * 0.1, 1), n)
    gain = np.clip(alpha - 1.4, 0.0, None) * 25.0 * d
    X = np.column_stack([level, alpha, d])
    y = level + gain + rng.normal(0.0, 0.5, n)
    return GPModel(n_restarts_optimizer=0).fit(X, y)


def _engine_tree(model, cfg, name, seed, level, iterations, compiled):
    task = PouringProblem(model, cfg)
    previous = _kernels.set_enabled(compiled)
    try:
        planner = uamcts.make_planner(
            name, task, rng=seed, iterations=iterations, seconds=None, keep_tree=True
        )
        _, info = planner.plan(np.array([level]))
    finally:
        _kernels.set_enabled(previous)
    return info


@pytest.mark.parametrize("name", planner_names(paper=True))
@pytest.mark.parametrize(
    ("seed", "level", "x_ref", "mde"),
    [(0, 0.0, 45.0, "variance"), (1, 20.0, 70.0, "std"), (2, 5.0, 30.0, "variance")],
)
def test_fast_tree_equals_naive_tree(model, name, seed, level, x_ref, mde):
    cfg = PouringProblemConfig(x_ref=x_ref, mde=mde)
    iterations = 60 if name == "ua-mcts-0" else 150
    info = _engine_tree(model, cfg, name, seed, level, iterations, compiled=False)
    tree = info.tree
    naive = NaivePouringPlanner(name, model, cfg, rng=seed)
    ninfo = naive.plan(level, iterations=iterations)
    ref = naive_tree_arrays(ninfo.root)
    n = tree.size
    assert ninfo.n_nodes == n and ninfo.iterations == info.iterations
    for field in ("parent", "action", "depth", "N", "terminal"):
        np.testing.assert_array_equal(getattr(tree, field)[:n], ref[field], err_msg=field)
    np.testing.assert_allclose(tree.states[:n, 0], ref["state"], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(tree.mde[:n], ref["mde"], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(tree.Q[:n], ref["Q"], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(tree.reward[:n], ref["reward"], rtol=0, atol=0)
    assert ninfo.action_index == info.action_index


@pytest.mark.skipif(not _kernels.HAVE_NUMBA, reason="numba is not installed")
@pytest.mark.parametrize("name", planner_names(paper=True))
@pytest.mark.parametrize("seed", [0, 1])
def test_compiled_tree_is_bit_identical_to_numpy_tree(model, name, seed):
    cfg = PouringProblemConfig(x_ref=40.0 + 10 * seed)
    a = _engine_tree(model, cfg, name, seed, 2.0, 3000, compiled=False)
    b = _engine_tree(model, cfg, name, seed, 2.0, 3000, compiled=True)
    assert a.tree.size == b.tree.size
    n = a.tree.size
    for field in Tree.FIELDS:  # every statistic, the states included
        x, y = getattr(a.tree, field)[:n], getattr(b.tree, field)[:n]
        assert x.tobytes() == y.tobytes(), field
    assert (a.action_index, a.model_calls, a.model_rows) == (
        b.action_index,
        b.model_calls,
        b.model_rows,
    )


def test_log_table_matches_numpy_scalar_log():
    table = _kernels.log_table(70000)
    ks = np.concatenate([np.arange(1, 5000), np.arange(5000, 70000, 7)])
    assert all(table[k] == np.log(np.float64(k)) for k in ks)
    assert table[0] == 0.0


@pytest.mark.skipif(not _kernels.HAVE_NUMBA, reason="numba is not installed")
@settings(max_examples=1000, deadline=None)
@given(
    kind=st.sampled_from(["uct", "ua1", "ua0"]),
    m=st.integers(1, 12),
    data=st.data(),
)
def test_compiled_selection_equals_numpy_selection_with_ties(kind, m, data):
    """Each selection kernel picks the child its numpy strategy picks, on child blocks
    drawn from a few values so that exact ties of scores, keys and visit counts (and
    unvisited children) are common."""
    from uamcts.engine.strategies import (
        UA0Selection,
        UCTSelection,
        UncertaintyAwareSelection,
    )
    from uamcts.engine.tree import TableTree

    few = st.sampled_from
    n = np.array(data.draw(st.lists(few([0.0, 1.0, 2.0, 5.0]), min_size=m, max_size=m)))
    w = np.array(data.draw(st.lists(few([0.0, 0.5, 1.0, 1.5]), min_size=m, max_size=m)))
    mde = np.array(data.draw(st.lists(few([0.0, 0.1, 1e4]), min_size=m, max_size=m)))
    key = np.array(data.draw(st.lists(few([0.1, 0.2, 0.7]), min_size=m, max_size=m)))
    reward = np.array(data.draw(st.lists(few([0.0, 1.5]), min_size=m, max_size=m)))
    term = np.array(data.draw(st.lists(st.booleans(), min_size=m, max_size=m)))
    tree = TableTree(np.zeros(1))
    tree.add_children(0, np.arange(m), np.zeros((m, 1)), mde, reward, term, key)
    tree.N[1 : m + 1] = n
    tree.Q[1 : m + 1] = w
    tree.weighted_child_visits[1 : m + 1] = np.array(
        data.draw(st.lists(few([0.0, 0.5, 2.0]), min_size=m, max_size=m))
    )
    tree.N[0] = max(float(n.sum()), data.draw(few([0.0, 1.0, 7.0])))
    c, tau = data.draw(few([0.0, 1.0, 1.41])), data.draw(few([0.5, 1.0, 100.0]))
    if kind == "ua0" and (n == 0).any() and data.draw(st.booleans()):
        tree.N[1 : m + 1][n == 0] = 1.0  # UA-MCTS-0 reaches the scores only with all visited
    strategy = {
        "uct": UCTSelection(c_uct=c),
        "ua1": UncertaintyAwareSelection(c_uct=c, tau=tau),
        "ua0": UA0Selection(c_uct=c, tau=tau),
    }[kind]
    expected = strategy.select_child(tree, 0)  # fills the factor cache it needs
    _kernels.warm_up()
    npar = tree.N[0]
    lg = float(_kernels.log_table(int(npar) + 2)[int(npar)]) if npar > 0 else 0.0
    if kind == "uct":
        got = _kernels._select_uct(tree.ints, tree.floats, 0, c, lg)
    elif kind == "ua1":
        got = _kernels._select_ua1(tree.ints, tree.floats, 0, c, lg)
    else:
        got = _kernels._select_ua0(tree.ints, tree.floats, tree.terminal, 0, c, lg)
    assert got == expected


def test_a_strategy_that_overrides_its_method_loses_its_kernel():
    """A kernel reproduces one strategy method: a subclass that overrides it runs on
    numpy unless it names a kernel itself; one that only adds fields keeps it."""
    from uamcts.engine.strategies import SumBackup, UA0Backup, UCTSelection

    class Greedy(UCTSelection):
        def select_child(self, tree, node):
            return int(tree.first_child[node])

    class Counting(SumBackup):
        def backup(self, tree, path, value):
            super().backup(tree, path, value)

    class Named(UCTSelection):
        pass

    assert UCTSelection(1.5).kernel() == _kernels.Kernel(_kernels.SELECT_UCT, 1.5)
    assert Named(1.5).kernel() == _kernels.Kernel(_kernels.SELECT_UCT, 1.5)
    assert Greedy(1.5).kernel() is None
    assert Counting().kernel() is None
    ua0 = UA0Backup(0.1, 0.9).kernel()
    assert ua0 is not None and (ua0.kind, ua0.constant) == (_kernels.BACKUP_UA0, 0.9)


@pytest.mark.skipif(not _kernels.HAVE_NUMBA, reason="numba is not installed")
@pytest.mark.parametrize("pair", ["uct+ua0-backup", "ua0-selection+sum"])
def test_a_new_pair_of_kernels_builds_the_numpy_tree(model, pair):
    """Selection and backup bring their kernels separately, so a planner that pairs
    them anew runs compiled and builds the numpy tree bit for bit."""
    from uamcts.engine.config import PlannerConfig
    from uamcts.engine.planner import Planner
    from uamcts.engine.registry import Phases
    from uamcts.engine.strategies import (
        FullExpansion,
        ModelStep,
        SumBackup,
        UA0Backup,
        UA0Selection,
        UCTSelection,
        UniformRollout,
    )

    first = pair.startswith("uct")
    sel = UCTSelection(1.4) if first else UA0Selection(1.4, 0.1)
    bak = UA0Backup(0.1, 0.9) if first else SumBackup()
    assert sel.kernel() is not None and bak.kernel() is not None
    phases = Phases(ModelStep(), sel, FullExpansion(), UniformRollout(), bak)
    config = PlannerConfig(name="mcts", iterations=1500, seconds=None, keep_tree=True)
    trees = []
    for compiled in (False, True):
        previous = _kernels.set_enabled(compiled)
        try:
            task = PouringProblem(model, PouringProblemConfig(x_ref=50.0))
            trees.append(Planner(task, config, phases, rng=3).plan(np.array([2.0]))[1].tree)
        finally:
            _kernels.set_enabled(previous)
    a, b = trees
    assert a.size == b.size and a.size > 50
    for field in Tree.FIELDS:
        assert getattr(a, field)[: a.size].tobytes() == getattr(b, field)[: b.size].tobytes()
