"""``uamcts plants``: the paper's evidence measured on each named plant.

For a plant (:mod:`uamcts.pouring.plants`) :func:`plant_evidence` measures what the
paper reports about its real system, each against its paper value:

* Table I: the test MSE of the GP (``gp``) and of the paper's GP read literally
  (``gp-paper``) for 40/20/10/5 training pours, averaged over several data seeds;
* the spread of a pour: the standard deviation of the level a pour of 5-30 % of level
  reaches when repeated from the same state (the paper's UA-MCTS-1 hit +-2.5 % in every
  trial with the 40- and 10-point GPs, so its final pours varied well inside that);
* the oracle ceiling: plain MCTS planning on the noise-free plant (``--model oracle``),
  its success rate and mean number of actions (the paper's MCTS used 1.2-1.8 actions
  on average; a plant on which even a perfect model misses cannot give the paper's
  100 %).

The measured table and how the plants were chosen: ``docs/plant.md``, "Named plants".
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from uamcts._params import check_fields, setting
from uamcts.experiments.backend import execute
from uamcts.experiments.settings import ReproduceSettings
from uamcts.experiments.stats import wilson_interval
from uamcts.experiments.worker import run_one
from uamcts.models.gp import GP_NAME, PAPER_GP_NAME
from uamcts.pouring.data import make_paper_datasets
from uamcts.pouring.model_fit import fit_models, table1
from uamcts.pouring.oracle import NominalPlantModel
from uamcts.pouring.paper import DATASET_SIZES, TABLE1_MSE
from uamcts.pouring.plant import PouringPlant
from uamcts.pouring.plant_config import default_action_grid
from uamcts.pouring.plants import get_plant

__all__ = ["EvidenceSettings", "format_evidence", "plant_evidence", "pour_spread"]

#: The models of the Table I columns: ours and the paper's GP read literally.
TABLE1_MODELS = (GP_NAME, PAPER_GP_NAME)
#: Pours of 5 to 30 % of level: the size of a final pour.
FINAL_POUR_PCT = (5.0, 30.0)


@dataclass(frozen=True)
class EvidenceSettings:
    """How much of each measurement ``uamcts plants`` makes."""

    data_seeds: int = setting(5, integer=True, low=1, high=1000)
    trials: int = setting(30, integer=True, low=1, high=100_000)
    iterations: int = setting(1000, integer=True, low=1, high=10**9)
    seed: int = setting(0, integer=True, low=0)
    pours: int = setting(100, integer=True, low=2, high=100_000)
    repeats: int = setting(20, integer=True, low=2, high=1000)

    def __post_init__(self) -> None:
        check_fields(self)


def pour_spread(plant: str, settings: EvidenceSettings) -> dict[str, float]:
    """The mean standard deviation of the true level after a pour of
    :data:`FINAL_POUR_PCT` (nominal size) repeated ``repeats`` times from the same
    state, over ``pours`` random states (levels 10-70 %) and grid actions."""
    cfg = get_plant(plant).config
    truth = NominalPlantModel(cfg)
    rng = np.random.default_rng(np.random.SeedSequence([settings.seed, 5]))
    grid = default_action_grid()
    noisy = PouringPlant(cfg, seed=rng)
    stds: list[float] = []
    attempts = 0
    while len(stds) < settings.pours:
        attempts += 1
        if attempts > 1000 * settings.pours:
            raise ValueError(
                f"plant {plant!r}: no grid pour from levels 10-70 % adds "
                f"{FINAL_POUR_PCT[0]:g}-{FINAL_POUR_PCT[1]:g} % of level; its pour spread "
                "cannot be measured"
            )
        level = float(rng.uniform(10.0, 70.0))
        a = grid[rng.integers(len(grid))]
        step = truth.predict_mean_var(np.array([[level, a[0], a[1]]]))[0][0] - level
        if not FINAL_POUR_PCT[0] <= step <= FINAL_POUR_PCT[1]:
            continue
        received = float(cfg.receiver.volume_for_level(level))
        levels = []
        for _ in range(settings.repeats):
            noisy.restore(max(cfg.initial_volume_ml - received, 0.0), received)
            levels.append(noisy.pour(float(a[0]), float(a[1])).true_level_pct)
        stds.append(float(np.std(levels, ddof=1)))
    return {"mean_std": float(np.mean(stds)), "max_std": float(np.max(stds))}


def table1_evidence(plant: str, settings: EvidenceSettings) -> dict[str, dict[int, float]]:
    """Mean test MSE per model of :data:`TABLE1_MODELS` and size over the data seeds
    ``seed, seed + 1, ...``."""
    cfg = get_plant(plant).config
    out: dict[str, dict[int, list[float]]] = {
        m: {s: [] for s in DATASET_SIZES} for m in TABLE1_MODELS
    }
    for k in range(settings.data_seeds):
        data = make_paper_datasets(settings.seed + k, cfg, sizes=DATASET_SIZES)
        for m in TABLE1_MODELS:
            for row in table1(fit_models(data.train, model=m), data.test):
                out[m][row.dataset_size].append(row.mse)
    return {m: {s: float(np.mean(v)) for s, v in d.items()} for m, d in out.items()}


def oracle_ceiling(plant: str, settings: EvidenceSettings, jobs: int = 1) -> dict[str, Any]:
    """Plain MCTS on the noise-free plant of ``plant``: success and mean actions."""
    rs = ReproduceSettings(
        trials=settings.trials,
        seconds=None,
        iterations=settings.iterations,
        seed=settings.seed,
        planners=("mcts",),
        sizes=(DATASET_SIZES[0],),
        model="oracle",
        plant=plant,
    )
    tasks: list[tuple[Any, ...]] = [
        (rs.to_dict(), {}, "mcts", DATASET_SIZES[0], t, ()) for t in range(settings.trials)
    ]
    recs = list(execute(tasks, run_one, jobs))
    wins = sum(bool(r["success"]) for r in recs)
    return {
        "trials": len(recs),
        "success": wins / len(recs),
        "ci95": list(wilson_interval(wins, len(recs))),
        "actions_mean": float(np.mean([r["n_actions"] for r in recs])),
    }


def plant_evidence(
    plant: str,
    settings: EvidenceSettings,
    jobs: int = 1,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Every measurement of the module docstring for the plant called ``plant``."""
    spec = get_plant(plant, "plants")
    say = progress or (lambda m: None)
    say(f"{plant}: Table I over {settings.data_seeds} data seeds")
    t1 = table1_evidence(plant, settings)
    say(f"{plant}: pour spread")
    spread = pour_spread(plant, settings)
    say(f"{plant}: oracle ceiling on {settings.trials} trials")
    ceiling = oracle_ceiling(plant, settings, jobs)
    return {
        "plant": plant,
        "help": spec.help,
        "evidence": list(spec.evidence),
        "table1": {m: {str(s): v for s, v in d.items()} for m, d in t1.items()},
        "pour_spread": spread,
        "oracle_mcts": ceiling,
    }


def format_evidence(rows: Sequence[dict[str, Any]], settings: EvidenceSettings) -> str:
    """The evidence of each plant beside the paper's, as plain text."""
    paper = " / ".join(f"{TABLE1_MSE[s]:g}" for s in DATASET_SIZES)
    lines = [
        f"Table I: mean test MSE over {settings.data_seeds} data seeds (sizes "
        f"{'/'.join(map(str, DATASET_SIZES))}; the paper's {paper}). Pour spread: std of the "
        f"true level of a {FINAL_POUR_PCT[0]:g}-{FINAL_POUR_PCT[1]:g} % pour repeated from one "
        f"state ({settings.pours} states x {settings.repeats}). Oracle ceiling: MCTS on the "
        f"noise-free plant, {settings.trials} trials, {settings.iterations} iterations per "
        "decision (the paper's MCTS: 1.2-1.8 actions; its UA-MCTS-1: 100 % with 40 and 10 "
        "points).",
    ]
    for r in rows:
        o = r["oracle_mcts"]
        lines += ["", f"{r['plant']}: {r['help']}"]
        for m, d in r["table1"].items():
            lines.append(f"  Table I {m:<9} " + " / ".join(f"{v:5.1f}" for v in d.values()))
        sp = r["pour_spread"]
        lines.append(f"  pour spread   mean std {sp['mean_std']:.2f} %, max {sp['max_std']:.2f} %")
        lo, hi = o["ci95"]
        lines.append(
            f"  oracle MCTS   {100 * o['success']:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}] success, "
            f"{o['actions_mean']:.2f} actions"
        )
        lines += [f"  evidence: {e}" for e in r["evidence"]]
    return "\n".join(lines)
