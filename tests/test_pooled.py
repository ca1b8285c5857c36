"""Pooling paired comparisons over data seeds (``uamcts.experiments.paired``)."""

from __future__ import annotations

import numpy as np
import pytest

from uamcts.experiments.paired import paired_difference, pooled_difference


def _draws(seed: int, p_a: float, p_b: float, n: int = 30) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.random(n) < p_a, rng.random(n) < p_b


def test_one_data_seed_is_the_paired_comparison() -> None:
    a, b = _draws(0, 0.7, 0.4)
    one, pooled = paired_difference(a, b), pooled_difference({3: (a, b)})
    assert pooled.difference == one.difference and pooled.mcnemar_p == one.mcnemar_p
    assert pooled.per_seed == {3: one.difference} and pooled.seeds == 1 and pooled.n == 30
    assert pooled.ci95[0] <= pooled.difference <= pooled.ci95[1]


def test_the_spread_between_data_seeds_widens_the_interval() -> None:
    same = {s: _draws(s, 0.7, 0.5) for s in range(8)}
    mixed = {s: _draws(s, 0.9 if s % 2 else 0.3, 0.5) for s in range(8)}
    w_same = np.diff(pooled_difference(same).ci95)[0]
    w_mixed = np.diff(pooled_difference(mixed).ci95)[0]
    assert w_mixed > w_same
    assert pooled_difference(mixed).below_zero == pytest.approx(0.5)


def test_unequal_trial_counts_weigh_each_data_seed_the_same() -> None:
    per = {0: ([True] * 10, [False] * 10), 1: ([False] * 40, [False] * 40)}
    r = pooled_difference(per)
    assert r.difference == pytest.approx(0.5) and r.n == 50 and r.only_a == 10
    assert r.ci95 == (pytest.approx(0.0), pytest.approx(1.0))  # a resample of seed 0 or 1
    assert pooled_difference(per) == r  # the bootstrap has a fixed seed


def test_nothing_to_pool_is_refused() -> None:
    with pytest.raises(ValueError, match="per_seed"):
        pooled_difference({})
