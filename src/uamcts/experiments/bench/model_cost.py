"""``uamcts bench --models``: what another model with uncertainty costs the search, beside
the GP of the same size (``docs/performance.md``).

For each named model and data-set size it measures, side by side with the benchmark's GP
of that size and alternating the two:

- the cost per row of ``predict_mean_mde(Z, mde, check_input=False)`` on rows like the
  search's: a level beside every action of the grid (the batch a node's expansion sends,
  one row per action) and a single row (a rollout step); the median cost of
  :data:`PREDICT_ROUNDS` timed chunks each, and the median of the paired ratios;
- the iterations per second of :data:`RATE_PLANNER` on the benchmark's decisions, the
  two models planning each decision one after the other from the same seed, and those
  of its growing iterations (the ones that call the model); the ratios are medians of
  the per-decision ratios. The whole-search rate depends on the tree the model's
  predictions grow (how soon every leaf is terminal), the growing one less so.

The reference is the registry's :data:`REFERENCE_MODEL`; naming it among the models adds
no row. A model fitted from data gets the reproduction's fit on the sizes it accepts
(``ModelSpec.min_rows``); a smaller size is noted, not fitted. A model that needs no
data (``ModelSpec.make``) is made once and compared at every size. Nothing here asserts
a speed.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from uamcts.experiments.bench.timed import timed_search, timed_task
from uamcts.models import get_model_spec, load_model, model_names

__all__ = [
    "ALL_MODELS",
    "PREDICT_ROUNDS",
    "RATE_PLANNER",
    "REFERENCE_MODEL",
    "bench_model_names",
    "check_bench_models",
    "chunk_seconds",
    "compare_models",
    "compared_names",
    "fit_compared_models",
    "format_model_rows",
    "unfitted_sizes",
]

#: The model every other one is compared with: the benchmark's GP.
REFERENCE_MODEL = "gp"
#: The planner whose iterations per second are compared.
RATE_PLANNER = "ua-mcts-1"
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
    fit seed 0, as :func:`~uamcts.experiments.table1.fit_models`) on each size the model
    accepts; a model that needs no data, made once for every size."""
    import logging

    from uamcts.experiments.paper import DATASET_SIZES
    from uamcts.experiments.table1 import fit_models
    from uamcts.pouring.data import make_paper_datasets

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


def _predict_pair(
    gp: Any, model: Any, batches: list[np.ndarray], mde: str, chunk_s: float
) -> dict[str, float]:
    """Median per-row cost of each and the median ratio, over alternated chunks."""
    for m in (gp, model):  # warm up: first-call costs are not the model's
        for Z in batches[:2]:
            m.predict_mean_mde(Z, mde, check_input=False)
    mine, ref, ratio = [], [], []
    for r in range(PREDICT_ROUNDS):
        if r % 2 == 0:
            g = _per_row(gp, batches, mde, chunk_s)
            m = _per_row(model, batches, mde, chunk_s)
        else:
            m = _per_row(model, batches, mde, chunk_s)
            g = _per_row(gp, batches, mde, chunk_s)
        mine.append(m)
        ref.append(g)
        ratio.append(m / g)
    return {
        "model": statistics.median(mine),
        "gp": statistics.median(ref),
        "ratio": statistics.median(ratio),
    }


def _search(model: Any, x_ref: float, level: float, seconds: float, seed: Any) -> tuple:
    rng = np.random.default_rng(seed)
    return timed_search(model, RATE_PLANNER, x_ref, level, rng, seconds=seconds)[0]


def _ratio(mine: Sequence[float], ref: Sequence[float], it: int, s: int) -> float:
    """The ratio of two searches' rates, ``mine[it] / mine[s]`` over ``ref[it] / ref[s]``."""
    if mine[s] > 0 and ref[s] > 0 and ref[it] > 0:
        return (mine[it] / mine[s]) / (ref[it] / ref[s])
    return float("nan")


def _rate_pair(
    gp: Any,
    model: Any,
    decisions: Sequence[tuple[float, float]],
    seconds: float,
    seed: int,
    size: int,
) -> dict[str, float]:
    """Both models plan every decision, in alternating order, from the same seed: the
    rates over all decisions and the medians of the per-decision ratios (of all
    iterations and of the growing ones)."""
    sums = {k: np.zeros(6) for k in ("model", "gp")}
    ratios, growth = [], []
    for i, (x_ref, level) in enumerate(decisions):
        ss = np.random.SeedSequence([seed, 11, size, i])
        order = ("gp", "model") if i % 2 == 0 else ("model", "gp")
        got = {k: _search(gp if k == "gp" else model, x_ref, level, seconds, ss) for k in order}
        for k in order:
            sums[k] += np.array(got[k], dtype=float)
        ratios.append(_ratio(got["model"], got["gp"], 0, 1))
        growth.append(_ratio(got["model"], got["gp"], 4, 5))
    finite = [g for g in growth if math.isfinite(g)]
    out = {
        "ratio": statistics.median(ratios),
        "growth_ratio": statistics.median(finite) if finite else float("nan"),
    }
    for k, (it, el, model_s, calls, growth_it, growth_s) in sums.items():
        out[f"{k}_rate"] = it / el
        out[f"{k}_growth_rate"] = growth_it / growth_s if growth_s > 0 else float("nan")
        out[f"{k}_calls"] = calls / max(it, 1.0)
        out[f"{k}_share"] = model_s / growth_s if growth_s > 0 else float("nan")
    return out


def compare_models(
    settings: Any,
    gps: Mapping[int, Any],
    decisions: Sequence[tuple[float, float]],
    compared: Mapping[str, Mapping[int, Any]] | None = None,
    progress: Callable[[str], None] | None = None,
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """``(rows, not_fitted)`` of the models of ``settings.models`` beside the GPs ``gps``
    (by size). ``compared``: the models by name and size (default: fitted here, by
    :func:`fit_compared_models`); ``not_fitted`` as :func:`unfitted_sizes`."""
    say = progress or (lambda _m: None)
    names = compared_names(settings.models)
    notes = unfitted_sizes(settings.models, settings.sizes)
    if not names:
        return [], notes
    if compared is None:
        say("fitting the compared models")
        compared = fit_compared_models(settings.models, settings.sizes, settings.data_seed)
    skip = {(n["model"], n["dataset_size"]) for n in notes}
    chunk_s = chunk_seconds(settings.seconds)
    rows = []
    for size in settings.sizes:
        gp = gps[size]
        probe = timed_task(gp, decisions[0][0])
        mde = probe.config.mde
        rng = np.random.default_rng(np.random.SeedSequence([settings.seed, 13, size]))
        batch = _batches(probe.actions, max(x for x, _ in decisions), rng)
        picks = rng.integers(0, len(batch[0]), len(batch))  # one row: a rollout step
        single = [Z[i : i + 1] for Z, i in zip(batch, picks, strict=True)]
        for name in names:
            if (name, size) in skip:
                continue
            model = compared[name][size]
            say(f"{size}-point GP beside {name}: predictions")
            many = _predict_pair(gp, model, batch, mde, chunk_s)
            one = _predict_pair(gp, model, single, mde, chunk_s)
            say(f"{size}-point GP beside {name}: {RATE_PLANNER}")
            rate = _rate_pair(gp, model, decisions, settings.seconds, settings.seed, size)
            rows.append(_row(name, size, len(batch[0]), many, one, rate))
    return rows, notes


def chunk_seconds(seconds: float) -> float:
    """The length of one timed prediction chunk: a 25th of the budget, at least 2 ms."""
    return max(seconds / 25.0, 0.002)


def _row(
    name: str, size: int, batch_rows: int, many: dict, one: dict, rate: dict
) -> dict[str, Any]:
    return {
        "model": name,
        "dataset_size": size,
        "reference_model": REFERENCE_MODEL,
        "batch_rows": batch_rows,
        "predict_s_per_row_batch": many["model"],
        "gp_predict_s_per_row_batch": many["gp"],
        "predict_ratio_vs_gp_batch": many["ratio"],
        "predict_s_per_row_single": one["model"],
        "gp_predict_s_per_row_single": one["gp"],
        "predict_ratio_vs_gp_single": one["ratio"],
        "planner": RATE_PLANNER,
        "iterations_per_s": rate["model_rate"],
        "gp_iterations_per_s": rate["gp_rate"],
        "iterations_ratio_vs_gp": rate["ratio"],
        "growth_iterations_per_s": rate["model_growth_rate"],
        "gp_growth_iterations_per_s": rate["gp_growth_rate"],
        "growth_iterations_ratio_vs_gp": rate["growth_ratio"],
        "model_calls_per_iteration": rate["model_calls"],
        "gp_model_calls_per_iteration": rate["gp_calls"],
        "model_share_growth": rate["model_share"],
        "gp_model_share_growth": rate["gp_share"],
    }


def format_model_rows(rows: Sequence[dict[str, Any]], notes: Sequence[dict[str, Any]]) -> str:
    """The models' table and the one-line notes of the sizes not fitted."""
    batch = rows[0]["batch_rows"] if rows else "-"
    head = (
        f"{'size':>4}  {'model':<14} {f'us/row@{batch}':>10} {'x GP':>6} {'us/row@1':>9} "
        f"{'x GP':>6} {'iter/s':>10} {'GP iter/s':>10} {'x GP':>6} {'grow x GP':>9} "
        f"{'calls/it':>8} {'model':>6}"
    )
    lines = [
        "",
        f"models beside the GP of the same size: prediction cost per row (batch of {batch}, "
        f"a node's expansion; and 1 row), {RATE_PLANNER} iterations per second; x GP = "
        f"model / GP, medians of alternated measurements",
        head,
        "-" * len(head),
    ]
    for r in rows:
        lines.append(
            f"{r['dataset_size']:>4}  {r['model']:<14} "
            f"{1e6 * r['predict_s_per_row_batch']:>10.2f} {r['predict_ratio_vs_gp_batch']:>6.2f} "
            f"{1e6 * r['predict_s_per_row_single']:>9.1f} {r['predict_ratio_vs_gp_single']:>6.2f} "
            f"{r['iterations_per_s']:>10.0f} {r['gp_iterations_per_s']:>10.0f} "
            f"{r['iterations_ratio_vs_gp']:>6.2f} {r['growth_iterations_ratio_vs_gp']:>9.2f} "
            f"{r['model_calls_per_iteration']:>8.3f} {100 * r['model_share_growth']:>5.1f}%"
        )
    for n in notes:
        lines.append(
            f"{n['model']}: not fitted on {n['dataset_size']} points (needs {n['min_rows']} rows)"
        )
    lines.append(
        "grow x GP = the same ratio for the growing iterations only (those that call the "
        "model); model = their share inside Problem.step, with the model"
    )
    return "\n".join(lines)
