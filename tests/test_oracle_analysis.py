"""The oracle model (noise-free plant) and the run diagnostics."""

import numpy as np
import pytest

from uamcts.experiments.analysis import diagnose
from uamcts.pouring.oracle import NominalPlantModel
from uamcts.pouring.plant import PlantConfig, PouringPlant


@pytest.fixture(scope="module")
def oracle():
    return NominalPlantModel(alphas=(1.75, 2.0), durations=(0.5, 1.0), level_step=10.0)


def _true_next(level, alpha, d):
    cfg = PlantConfig(noise=False)
    plant = PouringPlant(cfg)
    received = cfg.receiver.volume_for_level(level)
    plant.restore(cfg.initial_volume_ml - received, received)
    return plant.pour(alpha, d).true_level_pct


def test_oracle_equals_noise_free_plant_on_grid_levels(oracle):
    for level in (0.0, 30.0, 60.0):
        mean, var = oracle.predict_mean_var(np.array([[level, 2.0, 1.0]]))
        assert mean[0] == pytest.approx(_true_next(level, 2.0, 1.0), abs=1e-9)
        assert var[0] == 0.0


def test_oracle_interpolates_between_levels(oracle):
    mean, _ = oracle.predict_mean_var(np.array([[35.0, 1.75, 0.5]]))
    lo, hi = _true_next(30.0, 1.75, 0.5), _true_next(40.0, 1.75, 0.5)
    assert mean[0] == pytest.approx(0.5 * (lo + hi))
    # Pouring into a fuller container from an emptier bottle adds less.
    assert hi - 40.0 < lo - 30.0


def test_oracle_refuses_actions_off_its_grid(oracle):
    with pytest.raises(ValueError, match=r"alpha=1\.6 is not on the model's grid"):
        oracle.predict_mean_var(np.array([[10.0, 1.6, 0.5]]))
    with pytest.raises(ValueError, match=r"d=0\.7 is not on the model's grid"):
        oracle.predict_mean_var(np.array([[10.0, 2.0, 0.7]]))


def _rec(planner, x_ref, final, steps, limit=False):
    return {
        "planner": planner,
        "dataset_size": 5,
        "x_ref": x_ref,
        "tolerance": 2.5,
        "success": abs(final - x_ref) <= 2.5,
        "final_true_level": final,
        "hit_action_limit": limit,
        "steps": [
            {"true_level": t, "predicted_level": p, "mde": m, "iterations": 100}
            for t, p, m in steps
        ],
    }


def test_diagnose_counts_failures_and_correlation():
    recs = [
        _rec("mcts", 50.0, 56.0, [(56.0, 50.0, 36.0)]),  # overshoot, error 6, std 6
        _rec("mcts", 50.0, 40.0, [(40.0, 39.0, 1.0)], limit=True),  # undershoot
        _rec("mcts", 50.0, 50.0, [(30.0, 27.0, 9.0), (50.0, 50.0, 0.0)]),  # success
    ]
    (row,) = diagnose(recs)
    assert (row["overshoot"], row["undershoot"], row["action_limit"]) == (1, 1, 1)
    assert row["success_rate"] == pytest.approx(1 / 3)
    assert row["abs_error_mean"] == pytest.approx((6 + 1 + 3 + 0) / 4)
    assert row["abs_error_final"] == pytest.approx((6 + 1 + 0) / 3)
    # Here the predicted std equals the absolute error exactly: correlation 1.
    assert row["corr_mde_error"] == pytest.approx(1.0)


def test_format_paired_counts_discordant_trials():
    from uamcts.experiments.analysis import format_paired

    def rec(planner: str, trial: int, success: bool) -> dict:
        return {"planner": planner, "dataset_size": 40, "trial": trial, "success": success}

    wins = [True, True, False, True, False, True]
    base = [False, True, False, False, True, False]
    recs = [rec("ua-mcts-1", t, w) for t, w in enumerate(wins)]
    recs += [rec("mcts", t, b) for t, b in enumerate(base)]
    text = format_paired(recs)
    line = next(x for x in text.splitlines() if "ua-mcts-1" in x)
    # 4 of 6 against 2 of 6: +33 points; ua-mcts-1 alone won 3 trials, mcts alone 1
    assert "+33" in line and line.split()[-2:] == ["3", "1"]
    assert format_paired([r for r in recs if r["planner"] != "mcts"]) == ""
