"""Paired comparison of two planners on the same trials (``docs/results.md``).

Trials are paired: every planner of a run gets the same target and the same plant noise
stream in trial ``t``. :func:`paired_difference` compares two planners' successes trial
by trial: the difference of their success rates with a 95 % interval from a paired
bootstrap (fixed seed, so the numbers are reproducible) and the exact McNemar test on
the discordant pairs.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

__all__ = ["PairedDifference", "paired_difference", "paired_successes"]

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
