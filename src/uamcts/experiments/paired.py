"""Paired comparison of two planners on the same trials (``docs/results.md``).

Trials are paired: every planner of a run gets the same target and the same plant noise
stream in trial ``t``. :func:`paired_difference` compares two planners' successes trial
by trial: the difference of their success rates with a 95 % interval from a paired
bootstrap (fixed seed, so the numbers are reproducible) and the exact McNemar test on
the discordant pairs. :func:`pooled_difference` pools such comparisons over several data
seeds (each its own training data, models and trials): a two-stage paired bootstrap
(resample the data seeds, then the trials within each) and the spread over data seeds.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

__all__ = [
    "PairedDifference",
    "PooledDifference",
    "paired_difference",
    "paired_successes",
    "pooled_difference",
]

#: Bootstrap resamples of :func:`paired_difference`.
RESAMPLES = 10_000


@dataclass(frozen=True)
class PairedDifference:
    """Success of ``a`` minus success of ``b`` over ``n`` paired trials."""

    n: int
    rate_a: float
    rate_b: float
    difference: float
    ci95: tuple[float, float]
    only_a: int  #: trials that ``a`` won and ``b`` lost
    only_b: int  #: trials that ``b`` won and ``a`` lost
    mcnemar_p: float

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["ci95"] = list(self.ci95)
        return d

    def text(self) -> str:
        """``+10 [-3, +23] (p 0.18)``: the difference in percentage points, McNemar's p."""
        lo, hi = self.ci95
        diff = f"{100 * self.difference:+.0f} [{100 * lo:+.0f}, {100 * hi:+.0f}]"
        return f"{diff} (p {self.mcnemar_p:.2g})"


def paired_difference(
    a: Sequence[bool], b: Sequence[bool], *, seed: int = 0, resamples: int = RESAMPLES
) -> PairedDifference:
    """Compare paired successes ``a[i]`` and ``b[i]`` of the same trial ``i``."""
    x = np.asarray(a, dtype=bool)
    y = np.asarray(b, dtype=bool)
    if x.shape != y.shape or x.ndim != 1:
        raise ValueError(f"a and b must be paired 1-d sequences, got {x.shape} and {y.shape}")
    n = int(x.size)
    if n == 0:
        raise ValueError("a and b must hold at least one trial")
    d = x.astype(float) - y.astype(float)
    rng = np.random.default_rng(seed)
    boot = d[rng.integers(0, n, size=(resamples, n))].mean(axis=1)
    lo, hi = np.quantile(boot, [0.025, 0.975])
    only_a, only_b = int((x & ~y).sum()), int((~x & y).sum())
    return PairedDifference(
        n=n,
        rate_a=float(x.mean()),
        rate_b=float(y.mean()),
        difference=float(d.mean()),
        ci95=(float(lo), float(hi)),
        only_a=only_a,
        only_b=only_b,
        mcnemar_p=_mcnemar_exact(only_a, only_b),
    )


def _mcnemar_exact(b: int, c: int) -> float:
    """Two-sided exact McNemar p-value: the discordant pairs as Binomial(b + c, 1/2)."""
    if b + c == 0:
        return 1.0
    from scipy.stats import binomtest

    return float(binomtest(min(b, c), b + c, 0.5).pvalue)


def paired_successes(
    records: Sequence[Mapping[str, Any]], a: str, b: str, size: int
) -> tuple[list[bool], list[bool]]:
    """The successes of planners ``a`` and ``b`` with the ``size``-point model on the
    trials both have, in trial order."""
    by = {
        (r["planner"], int(r["trial"])): bool(r["success"])
        for r in records
        if int(r["dataset_size"]) == size
    }
    trials = sorted({t for p, t in by if p == a} & {t for p, t in by if p == b})
    return [by[(a, t)] for t in trials], [by[(b, t)] for t in trials]


@dataclass(frozen=True)
class PooledDifference:
    """Success of ``a`` minus success of ``b`` pooled over data seeds: the mean over
    the data seeds of their paired differences (each data seed weighs the same, as each
    is one draw of the data a user might collect)."""

    seeds: int
    n: int  #: paired trials over all data seeds
    difference: float
    ci95: tuple[float, float]  #: two-stage paired bootstrap (data seeds, then trials)
    per_seed: dict[int, float]  #: each data seed's paired difference
    below_zero: float  #: the share of data seeds on which ``a`` falls below ``b``
    only_a: int
    only_b: int
    mcnemar_p: float  #: exact McNemar on every discordant pair of every data seed

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["ci95"] = list(self.ci95)
        d["per_seed"] = {str(k): v for k, v in self.per_seed.items()}
        return d


def pooled_difference(
    per_seed: Mapping[int, tuple[Sequence[bool], Sequence[bool]]],
    *,
    seed: int = 0,
    resamples: int = RESAMPLES,
) -> PooledDifference:
    """Pool the paired successes ``per_seed[s] = (a, b)`` of data seeds ``s``.

    The interval resamples the data seeds with replacement, then the paired trials
    within each resampled data seed, and takes the mean of the per-seed differences: it
    holds the spread between data draws as well as the trials' own. The test is exact
    McNemar on all the discordant pairs: with every pair its own stratum, the
    Cochran-Mantel-Haenszel test stratified by data seed is this McNemar test."""
    if not per_seed:
        raise ValueError("per_seed must hold at least one data seed")
    diffs: list[np.ndarray] = []
    pairs = {}
    only_a = only_b = 0
    for s in sorted(per_seed):
        a, b = per_seed[s]
        one = paired_difference(a, b, resamples=1)
        pairs[s] = one.difference
        only_a += one.only_a
        only_b += one.only_b
        diffs.append(np.asarray(a, dtype=float) - np.asarray(b, dtype=float))
    k = len(diffs)
    sizes = np.array([d.size for d in diffs])
    table = np.zeros((k, int(sizes.max())))
    for j, d in enumerate(diffs):
        table[j, : d.size] = d
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, k, size=(resamples, k))  # stage 1: the data seeds
    n_pick = sizes[picks][..., None]
    draws = np.floor(rng.random((resamples, k, table.shape[1])) * n_pick).astype(np.intp)
    used = np.arange(table.shape[1]) < n_pick  # stage 2: that data seed's own trials
    sums = np.where(used, table[picks[..., None], draws], 0.0).sum(axis=2)
    boot = (sums / sizes[picks]).mean(axis=1)
    lo, hi = np.quantile(boot, [0.025, 0.975])
    values = np.array(list(pairs.values()))
    return PooledDifference(
        seeds=k,
        n=int(sum(d.size for d in diffs)),
        difference=float(values.mean()),
        ci95=(float(lo), float(hi)),
        per_seed=pairs,
        below_zero=float((values < 0).mean()),
        only_a=only_a,
        only_b=only_b,
        mcnemar_p=_mcnemar_exact(only_a, only_b),
    )
