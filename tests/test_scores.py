"""Hand-computed values of the score functions (eq. 3, eq. 4, Alg. 3, UA-MCTS-0)."""

import numpy as np
import pytest

from uamcts.engine import scores


def test_uct_hand_computed():
    # Q/N + c sqrt(ln N / N_i) with Q = [3, 1], N_i = [4, 2], N = 6, c = 1.
    s = scores.uct_scores(np.array([3.0, 1.0]), np.array([4.0, 2.0]), 6.0, 1.0)
    assert s == pytest.approx([1.419283099522925, 1.4465092364124228], rel=1e-12)


def test_uct_unvisited_is_infinite():
    s = scores.uct_scores(np.array([3.0, 0.0]), np.array([4.0, 0.0]), 4.0, 1.0)
    assert np.isinf(s[1]) and np.isfinite(s[0])


def test_softmax_hand_computed_and_stable():
    d = scores.softmax(np.array([0.0, 0.1]), 0.1)
    assert d == pytest.approx([0.2689414213699951, 0.7310585786300049], rel=1e-12)
    big = scores.softmax(np.array([1e6, 0.0, -1e6]), 0.1)
    assert np.all(np.isfinite(big)) and big == pytest.approx([1.0, 0.0, 0.0])


def test_ua_uct_hand_computed():
    # eq. 4: UCT * (1 - softmax(MDE / tau)), MDE = [0, 0.1], tau = 0.1.
    s = scores.ua_uct_scores(
        np.array([3.0, 1.0]), np.array([4.0, 2.0]), 6.0, np.array([0.0, 0.1]), 1.0, 0.1
    )
    assert s == pytest.approx([1.0375790854108173, 0.3890262500655833], rel=1e-12)


def test_ua_uct_very_large_mde_no_overflow():
    q = np.array([1.0, 1.0, 1.0])
    n = np.array([2.0, 2.0, 2.0])
    s = scores.ua_uct_scores(q, n, 6.0, np.array([1e300, 0.0, 5.0]), 1.0, 0.1)
    assert np.all(np.isfinite(s))
    assert s[0] == 0.0  # delta = 1: the most uncertain child is switched off
    assert s[1] == pytest.approx(0.5 + np.sqrt(np.log(6.0) / 2.0))
    # An unvisited child whose delta rounds to 1 scores 0, not NaN.
    s2 = scores.ua_uct_scores(q, np.array([0.0, 2.0, 2.0]), 4.0, np.array([1e6, 0, 0]), 1.0, 0.1)
    assert s2[0] == 0.0 and not np.isnan(s2).any()


def test_ua_uct_equal_mde_preserves_uct_ranking():
    q = np.array([3.0, 1.0, 2.0])
    n = np.array([4.0, 2.0, 3.0])
    uct = scores.uct_scores(q, n, 9.0, 1.0)
    ua = scores.ua_uct_scores(q, n, 9.0, np.full(3, 7.5), 1.0, 0.1)
    assert ua == pytest.approx(uct * (1.0 - 1.0 / 3.0), rel=1e-12)


def test_keep_probability_hand_computed():
    # theta = mean = 2; p = 1 / (1 + exp(h (MDE - theta))) with h = 1.
    p = scores.keep_probability(np.array([1.0, 3.0]), 1.0)
    assert p == pytest.approx([0.7310585786300049, 0.2689414213699951], rel=1e-12)
    p10 = scores.keep_probability(np.array([0.0, 0.1, 0.2]), 10.0)
    assert p10 == pytest.approx([0.7310585786300049, 0.5, 0.2689414213699951], rel=1e-12)


def test_keep_probability_intended_sign_and_extremes():
    p = scores.keep_probability(np.array([0.0, 1e6]), 10.0)
    assert p == pytest.approx([1.0, 0.0]) and np.all(np.isfinite(p))
    assert scores.keep_probability(np.array([4.0, 4.0]), 10.0) == pytest.approx([0.5, 0.5])
    assert scores.keep_probability(np.array([0.0, 9.0]), 0.0) == pytest.approx([0.5, 0.5])


def test_ua0_rollout_weights_and_value():
    w = scores.ua0_rollout_weights(np.array([0.0, 0.1]), 0.1)
    assert w == pytest.approx([0.7310585786300049, 0.2689414213699951], rel=1e-12)
    assert w @ np.array([2.0, 0.0]) == pytest.approx(1.4621171572600098, rel=1e-12)


def test_ua0_weighted_value_cases():
    v = scores.ua0_weighted_value(
        np.array([3.0, 3.0, 3.0]),
        np.array([3.0, 1.0, 3.0]),
        np.array([1.5, 0.0, 1.5]),
        np.array([False, False, True]),
    )
    assert v == pytest.approx([3.0 / 2.5, 3.0, 0.0])


def test_ua0_selection_scores_hand_computed():
    # q = [1, 2] -> normalised [0, 1]; bonus sqrt(ln 4 / 2); factor 1 - softmax(u / tau).
    q = np.array([1.0, 2.0])
    n = np.array([2.0, 2.0])
    s = scores.ua0_selection_scores(q, n, 4.0, np.array([0.0, 0.1]), 1.0, 0.1)
    bonus = np.sqrt(np.log(4.0) / 2.0)
    assert s == pytest.approx(
        [(0.0 + bonus) * 0.7310585786300049, (1.0 + bonus) * 0.2689414213699951], rel=1e-12
    )
    equal = scores.ua0_selection_scores(np.array([1.0, 1.0]), n, 4.0, np.zeros(2), 1.0, 0.1)
    assert equal == pytest.approx([(0.5 + bonus) * 0.5] * 2)


def test_keep_probability_of_huge_equal_mdes_is_one_half():
    # The plain mean of [1e308, 1e308] overflows to inf; theta must still be 1e308.
    p = scores.keep_probability(np.array([1e308, 1e308]), 10.0)
    assert p == pytest.approx([0.5, 0.5])
    q = scores.keep_probability(np.array([1e308, 1.7e308]), 1.0)
    assert np.all(np.isfinite(q)) and q[0] > q[1]


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: scores.softmax(np.array([0.0, 1.0]), 0.0), r"tau must be > 0"),
        (lambda: scores.softmax(np.array([0.0, 1.0]), -0.1), r"tau must be > 0"),
        (lambda: scores.softmax(np.array([0.0, np.nan]), 0.1), r"x must contain only finite"),
        (lambda: scores.keep_probability(np.array([0.1, 0.2]), -1.0), r"h must be >= 0"),
        (lambda: scores.keep_probability(np.array([0.1, np.nan]), 1.0), r"mde must contain"),
        (lambda: scores.keep_probability(np.array([0.1, -0.2]), 1.0), r"mde must be >= 0"),
        (
            lambda: scores.ua_uct_scores(np.ones(3), np.ones(2), 4.0, np.ones(3), 1.0, 0.1),
            r"q, n, mde must have the same length; q has 3, n has 2, mde has 3",
        ),
        (
            lambda: scores.ua_uct_scores(np.ones(2), np.ones(2), 4.0, np.ones(2), 1.0, 0.0),
            r"tau must be > 0",
        ),
        (lambda: scores.uct_scores(np.ones(2), np.ones(2), -1.0, 1.0), r"n_parent must be >= 0"),
        (lambda: scores.uct_scores(np.ones(2), -np.ones(2), 1.0, 1.0), r"n must be >= 0"),
        (lambda: scores.uct_scores(np.ones((2, 2)), np.ones(2), 1.0, 1.0), r"q must be a 1-d"),
        (
            lambda: scores.ua0_selection_scores(np.ones(2), np.ones(2), 4.0, np.ones(2), 1.0, -1),
            r"tau must be > 0",
        ),
        (lambda: scores.ua0_rollout_weights(np.array([np.inf, 0.0]), 0.1), r"uncertainty must"),
        (
            lambda: scores.ua0_weighted_value(np.ones(2), np.ones(3), np.ones(2), [False] * 2),
            r"must have the same length",
        ),
    ],
)
def test_public_scores_validate_their_arguments(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_scores_refuse_text():
    with pytest.raises(TypeError, match="q must be a 1-d array of real numbers"):
        scores.uct_scores(["a", "b"], np.ones(2), 1.0, 1.0)
    with pytest.raises(TypeError, match="tau must be a real number"):
        scores.softmax(np.ones(2), "0.1")
