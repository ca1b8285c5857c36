"""Progressive widening on a continuous action space (``uamcts.engine.widening``)."""

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import uamcts
from uamcts.engine import _kernels, registry, scores
from uamcts.engine.actions import ActionBox, UniformBoxSampler, check_sampled
from uamcts.engine.examples import ToyFillBox
from uamcts.engine.planners import _mcts
from uamcts.engine.problem import ModelOutputError
from uamcts.engine.registry import Phases, PlannerSpec, register_planner
from uamcts.engine.tree import ROOT
from uamcts.engine.wide_tree import WideTree
from uamcts.engine.widening import widen_table

PAPER = uamcts.planner_names(paper=True)


def _trap(**kw):
    """Reach [8, 12] from 0 with delta in [0.5, 12]: a single large pour lands in the
    window but is untrusted beyond 6."""
    return ToyFillBox(0.5, 12.0, 8.0, 12.0, trusted=6.0, mde_slope=2.0, **kw)


def _reachable(tree):
    out, stack = [], [ROOT]
    while stack:
        v = stack.pop()
        out.append(v)
        stack.extend(int(c) for c in tree.children(v))
    return out


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    name=st.sampled_from(PAPER),
    k=st.floats(0.2, 6.0),
    alpha=st.floats(0.1, 0.9),
    iterations=st.integers(1, 120),
    seed=st.integers(0, 2**32 - 1),
    slope=st.floats(0.0, 3.0),
)
def test_widening_invariants(name, k, alpha, iterations, seed, slope):
    problem = ToyFillBox(0.5, 12.0, 8.0, 12.0, n_max=3, trusted=6.0, mde_slope=slope)
    kw = dict(iterations=iterations, seconds=None, k_action=k, alpha_action=alpha, tau=0.5)
    planner = uamcts.make_planner(name, problem, rng=seed, keep_tree=True, **kw)
    action, info = planner.plan([0.0])
    tree = info.tree
    assert isinstance(tree, WideTree)
    box = problem.action_space

    # The action is inside the box, and it is the action of the root child the info names.
    assert box.contains(action[None, :]).all()
    best = [c for c in info.children if c.action_index == info.action_index]
    assert len(best) == 1 and np.array_equal(np.asarray(best[0].action), action)
    assert info.iterations == iterations and tree.N[ROOT] == iterations

    nodes = _reachable(tree)
    assert info.tree_size == len(nodes) == tree.n_nodes
    for v in nodes:
        kids = tree.children(v)
        n = int(tree.N[v])
        # Widening never exceeds ceil(k N^alpha) candidates (N after the search; the
        # root of UA-MCTS-0 and a root left unexpanded by a one-iteration budget get the
        # candidates of one visit, ceil(k), up front).
        cap = math.ceil(k * n**alpha - 1e-9)
        if v == ROOT:
            cap = max(cap, math.ceil(k - 1e-9))
        assert kids.size <= tree.n_tried[v] <= cap, (v, kids.size, tree.n_tried[v], n)
        # Every child links back, lies one level deeper and has its action in the box.
        assert np.all(tree.parent[kids] == v)
        assert np.all(tree.depth[kids] == tree.depth[v] + 1)
        if kids.size:
            assert box.contains(tree.action_values[kids]).all()
            assert not tree.terminal[v]
            # Visits add up: the first visit simulated from the node (UA-MCTS-0's root
            # was expanded before the first iteration).
            first = 0 if (v == ROOT and name == "ua-mcts-0") else 1
            assert n == tree.N[kids].sum() + first
        # A node that was visited more than once has a child unless it is terminal or
        # at the depth limit.
        if n >= 2 and not tree.terminal[v] and tree.depth[v] < planner.config.max_depth:
            assert kids.size >= 1
        if name == "ua-mcts-0" and kids.size:
            w = scores.ua0_sibling_weights(tree.mde[kids], 0.5)
            assert tree.weighted_child_visits[v] == pytest.approx(float(w @ tree.N[kids]))

    # The same seed and budget give the same tree and action.
    again = uamcts.make_planner(name, problem, rng=seed, keep_tree=True, **kw)
    action2, info2 = again.plan([0.0])
    np.testing.assert_array_equal(action, action2)
    for field in WideTree.FIELDS:
        x = getattr(tree, field)[: tree.size]
        y = getattr(info2.tree, field)[: tree.size]
        assert x.tobytes() == y.tobytes(), field


@settings(max_examples=30, deadline=None)
@given(
    low=st.lists(st.floats(-5, 5), min_size=1, max_size=3),
    width=st.lists(st.floats(1e-3, 10), min_size=3, max_size=3),
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 50),
)
def test_uniform_sampler_stays_inside_the_box(low, width, seed, n):
    box = ActionBox(tuple(low), tuple(lo + w for lo, w in zip(low, width, strict=False)))
    sampler = UniformBoxSampler(box)
    out = sampler(np.zeros((n, 1)), np.random.default_rng(seed))
    assert check_sampled(sampler, out, box, n) is out
    assert box.contains(out).all()


@pytest.mark.skipif(not _kernels.HAVE_NUMBA, reason="numba is not installed")
@pytest.mark.parametrize("name", PAPER)
@pytest.mark.parametrize("seed", [0, 1])
def test_compiled_wide_tree_is_bit_identical_to_numpy_tree(name, seed):
    infos = []
    for compiled in (False, True):
        previous = _kernels.set_enabled(compiled)
        try:
            planner = uamcts.make_planner(
                name, _trap(), rng=seed, iterations=3000, seconds=None, keep_tree=True, tau=0.5
            )
            infos.append(planner.plan([1.0])[1])
        finally:
            _kernels.set_enabled(previous)
    a, b = infos
    assert a.tree.size == b.tree.size
    for field in WideTree.FIELDS:
        x, y = getattr(a.tree, field)[: a.tree.size], getattr(b.tree, field)[: b.tree.size]
        assert x.tobytes() == y.tobytes(), field
    assert (a.action_index, a.model_calls, a.model_rows) == (
        b.action_index,
        b.model_calls,
        b.model_rows,
    )


@pytest.mark.parametrize("seed", range(4))
def test_trap_uncertainty_aware_planners_avoid_the_untrusted_pours(seed):
    chosen = {}
    for name in PAPER:
        planner = uamcts.make_planner(name, _trap(), rng=seed, iterations=3000, seconds=None)
        chosen[name] = float(planner.plan([0.0])[0][0])
    # Plain MCTS goes for one large, untrusted pour into the window; UA-MCTS-1 stays
    # where the model is trusted (up to an MDE of a fraction of the largest one).
    assert chosen["mcts"] >= 8.0
    assert chosen["ua-mcts-1"] <= 7.0


def test_widening_follows_the_schedule_and_batches_the_model():
    class Counting(ToyFillBox):
        def __init__(self):
            super().__init__(0.5, 1.0, 0.1, 2000.0)  # every pour is terminal
            self.batches = []

        def step(self, states, actions):
            self.batches.append(states.shape[0])
            return super().step(states, actions)

    problem = Counting()
    planner = uamcts.make_planner(
        "mcts", problem, rng=0, iterations=50, seconds=None, keep_tree=True, k_action=3.0
    )
    _, info = planner.plan([0.0])
    tree = info.tree
    # The root is the only widened node (every child is terminal): on its 50th visit it
    # had been visited 49 times, so it has ceil(3 * 49 ** 0.5) = 21 children. Its first
    # visit only simulated (a rollout of one terminal step).
    assert tree.n_children[ROOT] == 21 == tree.n_tried[ROOT]
    # A node without waiting candidates samples those it takes until its visits have
    # grown four-fold: at N = 1 those of N = 8 (ceil(3 sqrt 8) = 9), at N = 10 up to
    # N = 44 (20, so 11 more), at N = 45 up to N = 184 (41, so 21 more).
    assert problem.batches == [1, 9, 11, 21]
    assert info.model_calls == 4 and info.model_rows == 42


def test_ua_mcts_1_first_candidate_is_kept_and_theta_is_the_running_mean():
    # h huge: a candidate above the running mean MDE is dropped, one below it kept.
    planner = uamcts.make_planner(
        "ua-mcts-1", _trap(), rng=3, iterations=400, seconds=None, keep_tree=True, h=1e6
    )
    tree = planner.plan([0.0])[1].tree
    for v in _reachable(tree):
        if tree.n_tried[v] >= 1 and not tree.terminal[v]:
            assert tree.n_children[v] >= 1
    root_kids = tree.children(ROOT)
    assert tree.n_children[ROOT] < tree.n_tried[ROOT]  # some were dropped
    assert tree.cand_mde_mean[ROOT] > 0.0
    # Every kept child (but a lone first one) had an MDE at most the running mean then.
    assert tree.mde[root_kids].min() == 0.0


@pytest.mark.parametrize(
    ("params", "match"),
    [
        ({"k_action": 0.0}, r"k_action must be in \(0, 10000\], got 0.0"),
        ({"k_action": -1}, r"k_action must be in \(0, 10000\]"),
        ({"alpha_action": 0.0}, r"alpha_action must be in \(0, 1\), got 0.0"),
        ({"alpha_action": 1.0}, r"alpha_action must be in \(0, 1\), got 1.0"),
        ({"alpha_action": float("nan")}, r"alpha_action must be a finite number in \(0, 1\)"),
    ],
)
def test_widening_parameters_are_validated(params, match):
    with pytest.raises(ValueError, match=match):
        uamcts.make_planner("mcts", _trap(), **params)


def _outside(states, rng):
    return np.full((states.shape[0], 1), 99.0)


class _WrongShape:
    def __call__(self, states, rng):
        return np.zeros((states.shape[0] + 1, 1))


def _nan(states, rng):
    return np.full((states.shape[0], 1), np.nan)


@pytest.mark.parametrize(
    ("sampler", "match"),
    [
        (_outside, r"action sampler _outside returned the action \[99.0\] outside the box"),
        (_WrongShape(), r"action sampler _WrongShape returned shape \(\d+, 1\); expected"),
        (_nan, r"action sampler _nan returned a non-finite action"),
    ],
)
@pytest.mark.parametrize("name", PAPER)
def test_bad_sampler_output_names_the_sampler(sampler, match, name):
    planner = uamcts.make_planner(name, _trap(sampler=sampler), iterations=20, seconds=None)
    with pytest.raises(ModelOutputError, match=match):
        planner.plan([0.0])


def test_bad_action_space_and_sampler_types():
    problem = _trap()
    problem.action_space = ((0.0,), (1.0,))
    with pytest.raises(TypeError, match=r"action_space must be an uamcts\.engine"):
        uamcts.make_planner("mcts", problem, iterations=5, seconds=None)
    with pytest.raises(TypeError, match="action_sampler must be a callable"):
        uamcts.make_planner("mcts", _trap(sampler=3), iterations=5, seconds=None)
    with pytest.raises(ValueError, match="low must be < high in every component"):
        ActionBox((1.0, 0.0), (2.0, 0.0))
    with pytest.raises(ValueError, match="low has 2 components and high 1"):
        ActionBox((1.0, 0.0), (2.0,))


def test_a_planner_without_widening_is_refused_on_a_continuous_problem():
    def phases(cfg):
        p = _mcts(cfg)
        return Phases(p.model_step, p.selection, p.expansion, p.simulation, p.backup)

    register_planner(
        PlannerSpec("no-widening-test", "NW", phases, ("c_uct",), "no widening"),
        replace=True,
    )
    try:
        with pytest.raises(ValueError, match="'no-widening-test' has no widening strategy"):
            uamcts.make_planner("no-widening-test", _trap(), iterations=5, seconds=None)
    finally:
        registry.unregister_planner("no-widening-test")


def test_widen_table_is_the_ceiling_of_k_n_alpha():
    tab = widen_table(2.0, 0.5, 10_000)
    n = np.arange(tab.size)
    assert tab[0] == 0 and tab[1] == 2 and tab[4] == 4 and tab[5] == 5
    assert np.all(np.diff(tab) >= 0)
    assert np.all(np.abs(tab - np.ceil(2.0 * np.sqrt(n))) <= 1)


def test_blocks_move_and_keep_their_subtrees():
    # Many widenings of the root move its block several times; every subtree follows.
    planner = uamcts.make_planner(
        "mcts", _trap(), rng=0, iterations=4000, seconds=None, keep_tree=True, k_action=1.0
    )
    tree = planner.plan([0.0])[1].tree
    assert tree.block_cap[ROOT] >= tree.n_children[ROOT] > 32
    assert tree.size > tree.n_nodes  # dead slots of the moved blocks
    for v in _reachable(tree):
        for c in tree.children(v):
            assert tree.parent[c] == v


def test_continuous_tree_export_and_printer_show_the_actions():
    planner = uamcts.make_planner(
        "ua-mcts-1", _trap(), rng=0, iterations=300, seconds=None, keep_tree=True
    )
    _, info = planner.plan([0.0])
    tree = info.tree
    d = tree.to_dict(max_depth=1)
    kid = d["children"][0]
    assert len(kid["action_values"]) == 1 and 0.5 <= kid["action_values"][0] <= 12.0
    json.loads(tree.to_json(max_depth=2))
    text = planner.render_tree(tree, max_depth=1)
    assert "delta=" in text and "root N=300" in text
    dot = tree.to_dot(max_depth=1, describe_values=lambda row: f"u={row[0]:.2f}")
    assert "u=" in dot
    labelled = tree.to_dict(max_depth=1, describe_action=lambda row: f"{row[0]:.1f}")
    assert labelled["children"][0]["action_label"] == f"{kid['action_values'][0]:.1f}"
