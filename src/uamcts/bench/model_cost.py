"""``uamcts bench --models``: the model axis of the benchmark matrix, the models beside
the GP of the same size (``docs/performance.md``).

Every planner plans every benchmark decision with each named model right beside the GP
(:mod:`~uamcts.bench.runner`); here are the models' names, their fits, and
the other thing they cost: the cost per row of ``predict_mean_mde(Z, mde,
check_input=False)`` on rows like the search's, a level beside every action of the grid
(the batch a node's expansion sends, one row per action) and a single row (a rollout
step), the median cost of :data:`PREDICT_ROUNDS` timed chunks each, alternating the
models, and the median of the per-round ratios to the GP.

The reference is the registry's :data:`REFERENCE_MODEL`; naming it among the models adds
nothing. A model fitted from data gets the reproduction's fit on the sizes it accepts
(``ModelSpec.min_rows``); a smaller size is noted, not fitted. A model that needs no
data (``ModelSpec.make``) is made once and compared at every size. Nothing here asserts
a speed.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from uamcts.models import get_model_spec, load_model, model_names

__all__ = [
    "ALL_MODELS",
    "PREDICT_FIELDS",
    "PREDICT_ROUNDS",
    "REFERENCE_MODEL",
    "bench_model_names",
    "check_bench_models",
    "chunk_seconds",
    "compared_names",
    "fit_compared_models",
    "predict_costs",
    "unfitted_sizes",
]

#: The model every other one is compared with: the benchmark's GP.
REFERENCE_MODEL = "gp"
#: The prediction cost fields of a benchmark row.
PREDICT_FIELDS = tuple(
    f"predict_{what}_{kind}"
    for kind in ("batch", "single")
    for what in ("s_per_row", "cost_vs_reference")
)
#: Timed chunks per model, batch kind and pair (alternated with the GP's).
PREDICT_ROUNDS = 9
#: ``--models`` value that names every model :func:`bench_model_names` lists.
ALL_MODELS = "all"
#: Levels the prediction batches are drawn at (cycled through in every chunk).
_N_LEVELS = 16


def bench_model_names() -> tuple[str, ...]:
    """The registered models the benchmark can time: those fitted from data and those
    made from nothing, in registration order."""
    specs = [get_model_spec(n) for n in model_names()]
    return tuple(s.name for s in specs if s.fit is not None or s.make is not None)


def check_bench_models(models: Sequence[str]) -> None:
    """Refuse an empty, repeated or unknown model name, listing the allowed ones."""
    allowed = bench_model_names()
    among = ", ".join(allowed)
    if not models:
        raise ValueError(f"models must name at least one of {among}")
    for m in models:
        if m not in allowed:
            raise ValueError(f"models must be among {among} (or {ALL_MODELS}); got {m!r}")
    if len(set(models)) != len(models):
        raise ValueError(f"models must not repeat a name, got {list(models)}")


def compared_names(models: Sequence[str]) -> tuple[str, ...]:
    """The models that get rows: all but the reference."""
    return tuple(m for m in models if m != REFERENCE_MODEL)


def _fitted_from_data(name: str) -> bool:
    return get_model_spec(name).fit is not None


def unfitted_sizes(models: Sequence[str], sizes: Sequence[int]) -> list[dict[str, Any]]:
    """``{"model", "dataset_size", "min_rows"}`` of each compared model fitted from data
    and each size below its ``min_rows``: noted, not fitted."""
    out = []
    for name in compared_names(models):
        need = get_model_spec(name).min_rows
        if _fitted_from_data(name):
            out += [{"model": name, "dataset_size": s, "min_rows": need} for s in sizes if s < need]
    return out


def fit_compared_models(
    models: Sequence[str], sizes: Sequence[int], data_seed: int
) -> dict[str, dict[int, Any]]:
    """The compared models per size: the reproduction's fit (data seed ``data_seed``,
    fit seed 0, as :func:`~uamcts.pouring.model_fit.fit_models`) on each size the model
    accepts; a model that needs no data, made once for every size."""
    import logging

    from uamcts.pouring.data import make_paper_datasets
    from uamcts.pouring.model_fit import fit_models
    from uamcts.pouring.paper import DATASET_SIZES

    logging.getLogger("uamcts").setLevel(logging.ERROR)
    skip = {(n["model"], n["dataset_size"]) for n in unfitted_sizes(models, sizes)}
    out: dict[str, dict[int, Any]] = {}
    data = None
    for name in compared_names(models):
        if not _fitted_from_data(name):
            made = load_model(name)
            out[name] = {s: made for s in sizes}
            continue
        fit = [s for s in sizes if (name, s) not in skip]
        if not fit:
            out[name] = {}
            continue
        if data is None:  # the same draw as fit_paper_models'
            data = make_paper_datasets(data_seed, sizes=tuple(sorted(set(DATASET_SIZES))))
        out[name] = fit_models({s: data.train[s] for s in fit}, model=name)
    return out


# ------------------------------------------------------------------ measurements
def _batches(actions: np.ndarray, top: float, rng: np.random.Generator) -> list[np.ndarray]:
    """Batches as a node's expansion sends them: per level drawn in ``[0, top]``, the
    level beside every action of the grid."""
    out = []
    for level in rng.uniform(0.0, top, _N_LEVELS):
        Z = np.empty((actions.shape[0], 3))
        Z[:, 0] = level
        Z[:, 1:] = actions
        out.append(Z)
    return out


def _per_row(model: Any, batches: list[np.ndarray], mde: str, seconds: float) -> float:
    """Seconds per row of the model's prediction, cycling through ``batches`` until
    ``seconds`` have passed (at least one call)."""
    predict = model.predict_mean_mde
    rows = 0
    i = 0
    t0 = time.perf_counter()
    while True:
        Z = batches[i % len(batches)]
        predict(Z, mde, check_input=False)
        rows += Z.shape[0]
        i += 1
        elapsed = time.perf_counter() - t0
        if elapsed >= seconds:
            return elapsed / rows


def predict_costs(
    models: Mapping[str, Any],
    actions: np.ndarray,
    top: float,
    mde: str,
    rng: np.random.Generator,
    chunk_s: float,
) -> dict[str, dict[str, float | None]]:
    """Per model of ``models`` (by name, :data:`REFERENCE_MODEL` among them): the median
    seconds per row of its predictions on expansion batches (levels drawn from ``rng`` in
    ``[0, top]`` beside every row of ``actions``) and on single rows, and the medians of
    the per-round ratios to the reference's (``None`` for the reference itself)."""
    batch = _batches(actions, top, rng)
    picks = rng.integers(0, len(batch[0]), len(batch))  # one row: a rollout step
    single = [Z[i : i + 1] for Z, i in zip(batch, picks, strict=True)]
    names = list(models)
    out: dict[str, dict[str, float | None]] = {n: {} for n in names}
    for kind, batches in (("batch", batch), ("single", single)):
        for m in models.values():  # warm up: first-call costs are not the model's
            for Z in batches[:2]:
                m.predict_mean_mde(Z, mde, check_input=False)
        cost: dict[str, list[float]] = {n: [] for n in names}
        for r in range(PREDICT_ROUNDS):
            for n in names if r % 2 == 0 else names[::-1]:
                cost[n].append(_per_row(models[n], batches, mde, chunk_s))
        ref = cost[REFERENCE_MODEL]
        for n in names:
            ratio = [c / g for c, g in zip(cost[n], ref, strict=True)]
            out[n][f"predict_s_per_row_{kind}"] = statistics.median(cost[n])
            out[n][f"predict_cost_vs_reference_{kind}"] = (
                None if n == REFERENCE_MODEL else statistics.median(ratio)
            )
    return out


def chunk_seconds(seconds: float) -> float:
    """The length of one timed prediction chunk: a 25th of the budget, at least 2 ms."""
    return max(seconds / 25.0, 0.002)
