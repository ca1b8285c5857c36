"""Invariants of every planner on random small problems (hypothesis)."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import uamcts
from uamcts.engine import scores
from uamcts.engine.examples import ToyFillProblem


@st.composite
def problems(draw):
    n = draw(st.integers(1, 5))
    delta = draw(
        st.lists(st.floats(0.25, 10.0, allow_nan=False), min_size=n, max_size=n, unique=True)
    )
    mde = draw(st.lists(st.floats(0.0, 5.0, allow_nan=False), min_size=n, max_size=n))
    low = draw(st.floats(0.5, 20.0))
    width = draw(st.floats(0.0, 5.0))
    n_max = draw(st.integers(0, 4))
    return ToyFillProblem(delta=delta, mde=mde, low=low, high=low + width, n_max=n_max)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    problem=problems(),
    name=st.sampled_from(uamcts.planner_names(paper=True)),
    iterations=st.integers(1, 60),
    seed=st.integers(0, 2**32 - 1),
    x0=st.floats(0.0, 5.0),
)
def test_planner_invariants(problem, name, iterations, seed, x0):
    planner = uamcts.make_planner(
        name, problem, iterations=iterations, seconds=None, rng=seed, keep_tree=True, tau=0.5
    )
    action, info = planner.plan([x0])
    tree = info.tree

    # The action is a row of the action table, and the one the info names.
    assert any(np.array_equal(action, row) for row in problem.actions)
    np.testing.assert_array_equal(action, problem.actions[info.action_index])

    # The iteration budget is met exactly and every iteration passed through the root.
    assert info.iterations == iterations
    assert tree.N[0] == iterations

    # Visit counts add up: an expanded node was visited once before its expansion
    # (UA-MCTS-0 expands the root before the first iteration instead).
    for v in range(tree.size):
        kids = tree.children(v)
        if kids.size == 0:
            continue
        before = 0 if (name == "ua-mcts-0" and v == 0) else min(1, int(tree.N[v]))
        assert tree.N[v] == tree.N[kids].sum() + before

    # Values stay within the reward bounds [0, 2].
    n = tree.N[: tree.size]
    visited = n > 0
    mean = tree.Q[: tree.size][visited] / n[visited]
    assert np.all(mean >= -1e-12) and np.all(mean <= 2.0 + 1e-12)
    if name == "ua-mcts-0":
        vbar = scores.ua0_weighted_value(
            tree.Q[: tree.size],
            n,
            tree.weighted_child_visits[: tree.size],
            tree.terminal[: tree.size],
        )
        assert np.all(vbar >= -1e-12) and np.all(vbar <= 2.0 + 1e-12)

    # The same seed reproduces the same tree.
    again = uamcts.make_planner(
        name, problem, iterations=iterations, seconds=None, rng=seed, keep_tree=True, tau=0.5
    )
    action2, info2 = again.plan([x0])
    np.testing.assert_array_equal(action, action2)
    assert info2.tree.size == tree.size
    np.testing.assert_array_equal(info2.tree.N[: tree.size], tree.N[: tree.size])
    np.testing.assert_array_equal(info2.tree.Q[: tree.size], tree.Q[: tree.size])
    np.testing.assert_array_equal(info2.tree.action[: tree.size], tree.action[: tree.size])
