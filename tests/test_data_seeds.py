"""Many data seeds per reproduction (``uamcts.studies.data_seeds``)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from uamcts.experiments.reproduce import ReproduceSettings
from uamcts.experiments.store import RESULTS, load_results
from uamcts.studies.data_seeds import (
    POOLED,
    data_seed_list,
    pooled_summary,
    run_data_seeds,
    seed_folder,
)


def test_one_value_is_a_count_several_are_the_seeds() -> None:
    assert data_seed_list([3]) == [0, 1, 2] and data_seed_list([2], first=5) == [5, 6]
    assert data_seed_list([4, 9]) == [4, 9]
    for bad, words in (([0], "count, from 1"), ([1, 1], "distinct"), ([-1, 2], ">= 0")):
        with pytest.raises(ValueError, match=words):
            data_seed_list(bad)


def _settings() -> ReproduceSettings:
    return ReproduceSettings(
        trials=3, iterations=40, seconds=None, planners=("mcts", "ua-mcts-1"), sizes=(5,)
    )


def test_each_data_seed_is_a_reproduction_and_the_summary_pools_them(tmp_path: Path) -> None:
    s, out = _settings(), tmp_path / "seeds"
    summary = run_data_seeds(s, [0, 7], out, progress=False, say=lambda m: None)
    for seed in (0, 7):
        one = s.replace(data_seed=seed)
        recs = load_results(seed_folder(out, seed) / RESULTS, one.identity_hash(), one.task)
        assert len(recs) == 6  # 2 planners x 3 trials, this data seed's own settings id
    row = next(r for r in summary["rows"] if r["planner"] == "ua-mcts-1")
    assert set(row["success_per_seed"]) == {"0", "7"} and row["vs_mcts"]["seeds"] == 2
    assert row["vs_mcts"]["n"] == 6
    assert json.loads((out / POOLED).read_text()) == summary
    assert "Pooled over 2 data seeds" in (out / "pooled.md").read_text()
    # the data draws differ: the two data seeds' models are not the same fit
    docs = [sorted((seed_folder(out, d) / "models").iterdir())[0].read_bytes() for d in (0, 7)]
    assert docs[0] != docs[1]
    # resuming runs nothing new; the summary only reads and gives the same numbers
    again = run_data_seeds(s, [0, 7], out, progress=False, say=lambda m: None)
    assert again == summary and pooled_summary(s, [0, 7], out) == summary
    with pytest.raises(ValueError, match="other settings"):
        run_data_seeds(s.replace(iterations=41), [0, 7], out, progress=False, say=lambda m: None)


def test_the_command_line_runs_resumes_and_analyze_prints_the_pooled_table(
    tmp_path: Path,
) -> None:
    import subprocess
    import sys

    out = tmp_path / "cli"
    cmd = [sys.executable, "-m", "uamcts", "reproduce", "--data-seeds", "3", "9", "--planners"]
    cmd += ["mcts", "ua-mcts-1", "--sizes", "5", "--trials", "2", "--iterations", "30"]
    cmd += ["--out", str(out), "--quiet"]
    first = subprocess.run(cmd, capture_output=True, text=True, check=True)
    assert "Pooled over 2 data seeds (3, 9)" in first.stdout
    again = subprocess.run(cmd, capture_output=True, text=True, check=True)
    assert again.stdout == first.stdout
    shown = subprocess.run(
        [sys.executable, "-m", "uamcts", "analyze", str(out)], capture_output=True, text=True
    )
    assert shown.returncode == 0 and "| 5 | ua-mcts-1 |" in shown.stdout
    bad = subprocess.run([*cmd[:5], "0", *cmd[7:]], capture_output=True, text=True)
    assert bad.returncode == 2 and "--data-seeds N is a count" in bad.stderr
