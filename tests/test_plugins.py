"""A planner and a model registered from outside the package run through the commands.

``tests/plugins/toy_uamcts_plugin.py`` is written as a user would write it; the commands
run in a fresh process that finds it only through ``--plugin`` and ``PYTHONPATH``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

PLUGINS = Path(__file__).parent / "plugins"


def _uamcts(*args: str, cwd: Path, plugin: bool = True) -> subprocess.CompletedProcess[str]:
    """``uamcts --plugin toy_uamcts_plugin ARGS`` (``plugin=False``: ``uamcts ARGS``) in a
    fresh process that finds the plugin on its PYTHONPATH."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(PLUGINS), env.get("PYTHONPATH", "")])
    env.pop("UAMCTS_PLUGINS", None)
    first = ["--plugin", "toy_uamcts_plugin"] if plugin else []
    return subprocess.run(
        [sys.executable, "-m", "uamcts", *first, *args],
        capture_output=True, text=True, timeout=600, cwd=cwd, env=env,
    )  # fmt: skip


def test_plugin_planner_and_model_run_through_reproduce(tmp_path):
    out = tmp_path / "run"
    r = _uamcts(
        "reproduce", "--planners", "ua-select-only", "uct-numpy", "mcts", "--model", "toy-knn",
        "--trials", "2", "--iterations", "60", "--sizes", "10", "--jobs", "2", "--quiet",
        "--out", str(out), cwd=tmp_path,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    records = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()]
    assert sorted({x["planner"] for x in records}) == ["mcts", "ua-select-only", "uct-numpy"]
    assert len(records) == 6 and all(x["n_actions"] >= 1 for x in records)
    assert (out / "models" / "toy-knn_10.json").exists()
    # The planner without a compiled kernel says so (once per process), not silently.
    assert "'uct-numpy' has no compiled kernel" in r.stderr
    # The same command resumes: nothing runs again.
    again = _uamcts(
        "reproduce", "--planners", "ua-select-only", "uct-numpy", "mcts", "--model", "toy-knn",
        "--trials", "2", "--iterations", "60", "--sizes", "10", "--quiet", "--out", str(out),
        cwd=tmp_path,
    )  # fmt: skip
    assert again.returncode == 0, again.stderr
    assert "ran 0 episodes (6 resumed)" in again.stdout
    # The folder names the plugin it was made with: a resume without it says to load it.
    assert json.loads((out / "plugins.json").read_text()) == {"plugins": ["toy_uamcts_plugin"]}
    before = (out / "results.jsonl").read_bytes()
    bare = _uamcts(
        "reproduce", "--trials", "2", "--iterations", "60", "--sizes", "10", "--quiet",
        "--out", str(out), cwd=tmp_path, plugin=False,
    )  # fmt: skip
    assert bare.returncode == 2 and bare.stderr.count("\n") == 1, bare.stderr
    assert "made with planner 'ua-select-only' and planner 'uct-numpy' and model 'toy-knn'" in (
        bare.stderr
    )
    assert "resume with --plugin toy_uamcts_plugin" in bare.stderr
    assert (out / "results.jsonl").read_bytes() == before


def test_plugin_planner_runs_through_bench(tmp_path):
    r = _uamcts(
        "bench", "--planners", "ua-select-only", "mcts", "--iterations", "20", "--targets", "1",
        "--sizes", "5", "--no-mcts-package", "--json", "--quiet", cwd=tmp_path,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    rows = {(row["planner"], row["column"]): row for row in json.loads(r.stdout)["rows"]}
    assert rows[("ua-select-only", "uamcts")]["iterations"] == 2 * 20
    naive = rows[("ua-select-only", "naive")]
    assert naive["cost_vs_reference"] is None  # no naive reference of it
    assert naive["status"] == "no naive reference"
    assert rows[("mcts", "naive")]["status"] == "measured"


def test_unknown_plugin_is_one_line(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "uamcts", "--plugin", "no_such_plugin_xyz", "demo"],
        capture_output=True, text=True, timeout=120, cwd=tmp_path,
    )  # fmt: skip
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "no_such_plugin_xyz" in r.stderr


@pytest.mark.parametrize("planner", ["ua-select-only"])
def test_plugin_planner_without_plugin_is_refused(tmp_path, planner):
    r = subprocess.run(
        [sys.executable, "-m", "uamcts", "demo", "--planners", planner],
        capture_output=True, text=True, timeout=120, cwd=tmp_path,
    )  # fmt: skip
    assert r.returncode == 2 and "invalid choice" in r.stderr


def test_tune_takes_a_plugins_planner_with_a_search_space(tmp_path):
    # --plugin after the command too; the planner is accepted (the next check refuses
    # --candidates 0, before anything is written)
    r = _uamcts(
        "tune", "--planners", "ua-select-only", "--plugin", "toy_uamcts_plugin",
        "--candidates", "0", "--out", str(tmp_path / "t"), cwd=tmp_path, plugin=False,
    )  # fmt: skip
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "--candidates must be an integer in [1, 10000], got 0" in r.stderr
    # a plugin's planner without a search space is refused by name
    r = _uamcts("tune", "--planners", "uct-numpy", "--out", str(tmp_path / "t"), cwd=tmp_path)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "--planners 'uct-numpy' has no search space to tune" in r.stderr
    assert "tunable: mcts, ua-mcts-0, mcts-inflated, ua-mcts-1, ua-select-only" in r.stderr
    assert not (tmp_path / "t").exists()
