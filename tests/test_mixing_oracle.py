"""The noise-free mixing plant as a model (``mixing-oracle``, docs/mixing.md)."""

from __future__ import annotations

import numpy as np
import pytest

from uamcts.experiments.reproduce import ReproduceSettings, run_reproduction
from uamcts.mixing import MixingPlant, MixingPlantConfig
from uamcts.mixing.oracle import MIXING_ORACLE_NAME, MixingPlantModel
from uamcts.models import get_model_spec, load_model, model_names
from uamcts.pouring.plant import DEFAULT_ALPHA_GRID, DEFAULT_D_GRID, PlantConfig


def test_it_predicts_the_noise_free_plant() -> None:
    pc = PlantConfig(noise=False)
    cfg = MixingPlantConfig(water=pc, dye=pc)
    model = MixingPlantModel(cfg)
    rng = np.random.default_rng(3)
    worst = np.zeros(2)
    for episode in range(8):
        plant = MixingPlant(cfg, seed=episode)
        plant.reset()
        for _ in range(4):
            full = [b for b in (0, 1) if not plant.is_empty(b)]
            b = int(rng.choice(full))
            a, d = float(rng.choice(DEFAULT_ALPHA_GRID)), float(rng.choice(DEFAULT_D_GRID))
            mean, var = model.predict_mean_var(np.array([[*plant.true_state(), b, a, d]]))
            res = plant.pour(b, a, d)
            worst = np.maximum(
                worst, np.abs(mean[0] - (res.true_level_pct, res.true_concentration))
            )
            assert (var == 0.0).all()
    # the pouring oracle interpolates its table in the level (1 % steps)
    assert worst[0] < 0.05 and worst[1] < 0.02, worst


def test_it_is_registered_for_the_mixing_task_and_checks_its_input() -> None:
    assert MIXING_ORACLE_NAME in model_names(task="mixing")
    assert MIXING_ORACLE_NAME not in model_names()
    spec = get_model_spec(MIXING_ORACLE_NAME)
    assert spec.task == "mixing" and spec.fit is None
    model = load_model(MIXING_ORACLE_NAME)
    assert isinstance(model, MixingPlantModel) and model.n_outputs == 2
    with pytest.raises(ValueError, match="bottle must be 0 or 1"):
        model.predict_mean_var(np.array([[0.0, 0.0, 2.0, 1.5, 0.5]]))
    with pytest.raises(ValueError, match="not on the model's grid"):
        model.predict_mean_var(np.array([[0.0, 0.0, 0.0, 1.6, 0.5]]))


def test_a_reproduction_plans_on_it(tmp_path) -> None:  # type: ignore[no-untyped-def]
    s = ReproduceSettings(
        task="mixing",
        model=MIXING_ORACLE_NAME,
        trials=2,
        iterations=50,
        seconds=None,
        sizes=(40,),
        planners=("mcts",),
    )
    out = run_reproduction(s, tmp_path / "r", jobs=1, progress=False)
    assert len(out.records) == 2
    assert all(step["mde"] == 0.0 for r in out.records for step in r["steps"])
    # the oracle needs no data: no GP is fitted, there is no Table I
    assert out.table1 == [] and not (tmp_path / "r" / "models").exists()
