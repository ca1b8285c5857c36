"""The tuning study and the paired comparison: structure, resumption, honesty of the split."""

from __future__ import annotations

import json

import numpy as np
import pytest

from uamcts.experiments.paired import paired_difference, paired_successes

optuna = pytest.importorskip("optuna")


def test_paired_difference_hand_computed():
    a = [True, True, True, False, True, False, True, True, True, True]
    b = [True, False, False, False, True, False, True, False, True, True]
    d = paired_difference(a, b)
    assert (d.n, d.only_a, d.only_b) == (10, 3, 0)
    assert d.difference == pytest.approx(0.3) and d.rate_a == 0.8 and d.rate_b == 0.5
    assert d.mcnemar_p == pytest.approx(0.25)  # 3 discordant pairs, all one way: 2 / 2^3
    lo, hi = d.ci95
    assert lo <= 0.3 <= hi and lo >= 0.0  # no resample can favour b
    same = paired_difference(a, a)
    assert same.difference == 0.0 and same.ci95 == (0.0, 0.0) and same.mcnemar_p == 1.0
    with pytest.raises(ValueError, match="paired"):
        paired_difference([True], [True, False])


def test_paired_bootstrap_is_reproducible_and_covers_the_truth():
    rng = np.random.default_rng(3)
    a, b = rng.random(200) < 0.7, rng.random(200) < 0.5
    assert paired_difference(a, b).ci95 == paired_difference(a, b).ci95
    lo, hi = paired_difference(a, b).ci95
    assert lo < 0.2 < hi


def test_paired_successes_align_trials():
    recs = [
        {"planner": "x", "dataset_size": 5, "trial": t, "success": t % 2 == 0} for t in range(4)
    ] + [{"planner": "y", "dataset_size": 5, "trial": t, "success": True} for t in (3, 1, 0)]
    assert paired_successes(recs, "x", "y", 5) == ([True, False, False], [True, True, True])


def test_tune_runs_resumes_and_keeps_held_out_trials_apart(tmp_path):
    from uamcts.studies.tune import TuneSettings, run_tune

    settings = TuneSettings(
        planners=("mcts", "ua-mcts-1"), sizes=(5,), candidates=2, tuning_trials=2,
        held_out_trials=3, iterations=60,
    )  # fmt: skip
    out = tmp_path / "study"
    summary = run_tune(settings, out, say=lambda m: None)
    assert {r["planner"] for r in summary["rows"]} == {"mcts", "ua-mcts-1"}
    row = next(r for r in summary["rows"] if r["planner"] == "ua-mcts-1")
    assert set(row["tuned"]) == {"h", "tau", "c_uct"} and row["paper"]["h"] == 10.0
    assert (out / "tune.md").exists() and (out / "tune_slice_ua-mcts-1.png").exists()
    # The held-out trials use a seed the tuning trials do not.
    held = json.loads((out / "held_out" / "mcts_5_paper" / "settings.json").read_text())
    cand = next((out / "candidates" / "mcts_5").iterdir())
    tuning = json.loads((cand / "settings.json").read_text())
    assert held["seed"] == settings.held_out_seed != tuning["seed"] == settings.seed
    # A second run resumes: no new candidates, the same summary.
    again = run_tune(settings, out, say=lambda m: None)
    assert again["rows"] == summary["rows"]
    assert len(list((out / "candidates" / "mcts_5").iterdir())) == 2
    with pytest.raises(ValueError, match="other settings"):
        run_tune(TuneSettings(planners=("mcts",), sizes=(5,), candidates=3), out)


def test_tune_settings_validate():
    from uamcts.studies.tune import TuneSettings

    with pytest.raises(ValueError, match="held_out_seed must differ from seed"):
        TuneSettings(seed=3, held_out_seed=3)
    with pytest.raises(ValueError, match="candidates must be an integer"):
        TuneSettings(candidates=0)
    with pytest.raises(ValueError, match="sizes must be among"):
        TuneSettings(sizes=(7,))


def test_a_study_folder_from_before_the_plant_field_resumes(tmp_path):
    import json

    from uamcts.studies.tune import SETTINGS, TuneSettings, _check_folder

    s = TuneSettings()
    old = s.to_dict()
    del old["plant"]  # written before --plant existed
    (tmp_path / SETTINGS).write_text(json.dumps(old))
    _check_folder(tmp_path, s)  # the same study: no error
    # the folder's plant is the one of before the field (migrate), named in the message
    with pytest.raises(ValueError, match="plant: was 'table1', now 'table1-low'"):
        _check_folder(tmp_path, TuneSettings(plant="table1-low"))
    assert s.base(1, 3, "ua-mcts-1", 40).plant == "table1"
    assert TuneSettings(plant="table1-low").base(1, 3, "ua-mcts-1", 40).plant == "table1-low"
