"""What a compiled GP prediction would buy, and what it would change (needs numba).

    .venv/bin/python scripts/compiled_gp_probe.py [--size 40] [--repeats 20000]

The package does not compile the GP: a compiled predictor rounds differently from
numpy's BLAS products, so the search trees would depend on whether numba is installed
(docs/performance.md, "Not done"). This probe measures that trade-off on the
benchmark's GP: the time of one prediction (mean and variance) of a batch of 1, 10
and 60 rows, numpy's predictor against a numba transcription of the same formulas,
both called from Python, side by side in one run; and the largest difference between
the two, relative to the values.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

import numpy as np


def _compiled_predictor() -> Any:
    import numba

    @numba.njit(cache=False, nogil=True)
    def predict(Z, x_mean, x_scale, xs, s0sq, rq_denom, neg_alpha, rq_amp, dot_amp,
                alpha_y, y_mean, gain, dp_var, prior_const):  # fmt: skip
        b, d = Z.shape
        n = xs.shape[0]
        mean = np.empty(b)
        var = np.empty(b)
        zs = np.empty(d)
        k = np.empty(n)
        v = np.empty(n)
        for i in range(b):
            zz = 0.0
            for c in range(d):
                zs[c] = (Z[i, c] - x_mean[c]) / x_scale[c]
                zz += zs[c] * zs[c]
            m = y_mean
            for j in range(n):
                sq = 0.0
                dot = 0.0
                for c in range(d):
                    diff = zs[c] - xs[j, c]
                    sq += diff * diff
                    dot += zs[c] * xs[j, c]
                k[j] = dot_amp * (dot + s0sq) + rq_amp * (1.0 + sq / rq_denom) ** neg_alpha
                m += k[j] * alpha_y[j]
            v[:] = 0.0
            for j in range(n):  # v = k @ gain, row by row (contiguous)
                kj = k[j]
                for c2 in range(n):
                    v[c2] += kj * gain[j, c2]
            vv = 0.0
            for c2 in range(n):
                vv += v[c2] * v[c2]
            mean[i] = m
            var[i] = max(dp_var * zz + prior_const - vv, 0.0)
        return mean, var

    return predict


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--size", type=int, default=40, choices=(5, 10, 20, 40), help="GP points")
    p.add_argument("--repeats", type=int, default=20000, help="calls per timing (20000)")
    args = p.parse_args(argv)
    if args.repeats < 100:
        p.error(f"--repeats must be >= 100, got {args.repeats}")
    try:
        compiled = _compiled_predictor()
    except ImportError:
        print("scripts/compiled_gp_probe.py needs numba: pip install numba", file=sys.stderr)
        return 2
    from uamcts.bench import BenchSettings, fit_bench_models
    from uamcts.pouring.plant import default_action_grid

    model = fit_bench_models(BenchSettings(sizes=(args.size,)))[args.size]
    pr: Any = model._fitted_predictor()
    consts = (
        pr._x_mean, pr._x_scale, pr._xs, pr._s0sq, pr._rq_denom, pr._neg_alpha, pr._rq_amp,
        pr._dot_amp, pr._alpha_y, pr._y_mean, pr._gain, pr._dp_var, pr._prior_const,
    )  # fmt: skip
    grid = default_action_grid()
    rng = np.random.default_rng(0)
    print(f"{args.size}-point GP; one call from Python, {args.repeats} calls per timing")
    print(f"{'rows':>5} {'numpy us':>9} {'numba us':>9} {'ratio':>6} {'max rel diff':>13}")
    for b in (1, 10, 60):
        Z = np.column_stack([rng.uniform(0.0, 90.0, b), grid[rng.integers(0, len(grid), b)]])
        mean_np, var_np, _ = pr(Z)
        mean_nb, var_nb = compiled(Z, *consts)
        scale = np.maximum(np.abs(np.concatenate([mean_np, var_np])), 1e-300)
        diff = np.abs(np.concatenate([mean_np - mean_nb, var_np - var_nb])) / scale
        times = []
        for which in (0, 1) * 3:  # interleaved
            t0 = time.perf_counter()
            if which == 0:
                for _ in range(args.repeats):
                    pr(Z)
            else:
                for _ in range(args.repeats):
                    compiled(Z, *consts)
            times.append((time.perf_counter() - t0) / args.repeats * 1e6)
        t_np, t_nb = min(times[0::2]), min(times[1::2])
        print(f"{b:>5} {t_np:>9.2f} {t_nb:>9.2f} {t_np / t_nb:>6.1f} {diff.max():>13.2e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
