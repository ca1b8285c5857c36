"""A planner and a model registered from outside the package run through the commands.

``tests/plugins/toy_uamcts_plugin.py`` is written as a user would write it; the commands
run in a fresh process that finds it only through ``--plugin`` and ``PYTHONPATH``. Its
planner ``toy-bonus`` brings a hyperparameter of its own, ``toy_bonus``.
"""

from __future__ import annotations

import json
import math
import os
import runpy
import shlex
import subprocess
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import pytest

import uamcts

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
        "bench", "--planners", "ua-select-only", "toy-bonus", "mcts", "--iterations", "20",
        "--targets", "1", "--sizes", "5", "--no-mcts-package", "--json", "--quiet", cwd=tmp_path,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    rows = {(row["planner"], row["column"]): row for row in json.loads(r.stdout)["rows"]}
    assert rows[("ua-select-only", "uamcts")]["iterations"] == 2 * 20
    assert rows[("toy-bonus", "uamcts")]["iterations"] == 2 * 20  # at its default toy_bonus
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
    assert "tunable: mcts, ua-mcts-0, mcts-inflated, ua-mcts-1, ua-risk, ua-select-only" in r.stderr
    assert not (tmp_path / "t").exists()


def test_a_planners_own_parameter_runs_through_reproduce_and_analyze(tmp_path):
    out = tmp_path / "run"
    r = _uamcts(
        "reproduce", "--planners", "toy-bonus", "mcts", "--toy-bonus", "2.5", "--trials", "2",
        "--iterations", "50", "--sizes", "5", "--quiet", "--out", str(out), cwd=tmp_path,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert json.loads((out / "settings.json").read_text())["toy_bonus"] == 2.5
    report = (out / "report.md").read_text()
    line = report.split("```\n")[1].splitlines()[0]
    assert "--toy-bonus 2.5" in line and "`toy_bonus=2.5`" in report
    # The report's command line gives the same settings back: run into the folder, it
    # resumes every episode (other settings would be refused).
    again = _uamcts(*shlex.split(line)[1:], "--quiet", "--out", str(out), cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    assert "ran 0 episodes (4 resumed)" in again.stdout
    analyzed = _uamcts("analyze", str(out), cwd=tmp_path)
    assert analyzed.returncode == 0, analyzed.stderr
    assert "toy-bonus" in analyzed.stdout and "4 episodes of 2 trials" in analyzed.stdout
    for argv, words in (
        (
            ["--planners", "toy-bonus", "--toy-bonus", "-1"],
            "--toy-bonus must be in [0, 10], got -1",
        ),
        (["--toy-bonus", "3"], "--toy-bonus is for --planners toy-bonus"),
    ):
        bad = _uamcts("reproduce", *argv, "--out", str(tmp_path / "bad"), cwd=tmp_path)
        assert bad.returncode == 2 and bad.stderr.count("\n") == 1, bad.stderr
        assert bad.stderr.startswith("uamcts: error: ") and words in bad.stderr, bad.stderr
    assert not (tmp_path / "bad").exists()


def test_tune_tunes_a_planners_own_parameter(tmp_path):
    r = _uamcts(
        "tune", "--planners", "toy-bonus", "--sizes", "5", "--candidates", "1",
        "--tuning-trials", "1", "--held-out-trials", "1", "--iterations", "20", "--quiet",
        "--out", str(tmp_path / "t"), cwd=tmp_path,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    row = json.loads((tmp_path / "t" / "tune_summary.json").read_text())["rows"][0]
    assert set(row["tuned"]) == {"toy_bonus"} and row["paper"] == {"toy_bonus": 0.5}
    tuned = json.loads(
        (tmp_path / "t" / "held_out" / "toy-bonus_5_tuned" / "settings.json").read_text()
    )
    assert tuned["toy_bonus"] == row["tuned"]["toy_bonus"]


@pytest.fixture
def plugin(monkeypatch):
    """The toy plugin registered in this process (its registries restored afterwards)."""
    from uamcts.engine import registry
    from uamcts.models.registry import MODELS

    for entries in (registry.PLANNERS, MODELS):
        monkeypatch.setattr(entries, "_entries", dict(entries._entries))
    return runpy.run_path(str(PLUGINS / "toy_uamcts_plugin.py"))


def test_the_phases_receive_the_planners_own_parameter(plugin):
    from uamcts.engine.examples import trap_problem
    from uamcts.experiments.settings import ReproduceSettings
    from uamcts.study.seeds import episode_planner

    problem = trap_problem()
    c = math.sqrt(2.0)
    assert uamcts.make_planner("toy-bonus", problem, iterations=5).selection.c_uct == c + 0.5
    planner = uamcts.make_planner("toy-bonus", problem, iterations=5, toy_bonus=2.0)
    assert planner.selection.c_uct == c + 2.0 and planner.config.own == {"toy_bonus": 2.0}
    assert planner.config.replace(toy_bonus=1.0).own == {"toy_bonus": 1.0}
    s = ReproduceSettings(planners=("toy-bonus",), toy_bonus=3.0, iterations=5, seconds=None)
    assert episode_planner(s, problem, "toy-bonus", 0, 5).selection.c_uct == c + 3.0
    with pytest.raises(ValueError, match=r"toy_bonus must be in \[0, 10\], got 11.0"):
        uamcts.make_planner("toy-bonus", problem, iterations=5, toy_bonus=11.0)
    assert uamcts.make_planner(
        "mcts", problem, iterations=5, toy_bonus=2.0
    )  # every planner takes it


def test_a_parameter_name_has_one_declaration(plugin):
    from uamcts.engine.registry import own_parameters

    @dataclass(frozen=True)
    class Other:
        toy_bonus: float = uamcts.setting(1.0, help="another bonus", low=0.0)

    @dataclass(frozen=True)
    class Same:  # the toy plugin's declaration, written again
        toy_bonus: float = uamcts.setting(
            0.5, help="toy-bonus: what it adds to the UCT constant c_uct", low=0.0, high=10.0
        )

    mcts = replace(uamcts.get_planner_spec("mcts"), paper=False)
    with pytest.raises(
        ValueError, match="declares parameter 'toy_bonus' otherwise than planner 'toy-bonus'"
    ):
        uamcts.register_planner(replace(mcts, name="other-bonus", parameters=Other))
    with pytest.raises(ValueError, match="parameter 'c_uct' of its own, but PlannerConfig has it"):

        @dataclass(frozen=True)
        class Mine:
            c_uct: float = uamcts.setting(1.0, help="c", low=0.0)

        uamcts.register_planner(replace(mcts, name="own-c", parameters=Mine))
    uamcts.register_planner(replace(mcts, name="same-bonus", parameters=Same))
    assert own_parameters()["toy_bonus"].planners == ("toy-bonus", "same-bonus")
    from uamcts.cli import build_parser

    help_text = build_parser()._subparsers._group_actions[0].choices["reproduce"].format_help()
    assert help_text.count("--toy-bonus TOY_BONUS") == 2  # one option: usage and its line
