"""A third task from a plugin outside the package (``tests/plugins/toy_task_plugin.py``):
registered with one line, it runs through ``uamcts reproduce``, ``analyze`` and the report.

The commands run in a fresh process that finds the plugin only through ``--plugin`` and
``PYTHONPATH``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

PLUGINS = Path(__file__).parent / "plugins"


def _uamcts(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ)
    path = [str(Path(p).resolve()) for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]
    env["PYTHONPATH"] = os.pathsep.join([str(PLUGINS), *path])
    env.pop("UAMCTS_PLUGINS", None)
    return subprocess.run(
        [sys.executable, "-m", "uamcts", "--plugin", "toy_task_plugin", *args],
        capture_output=True, text=True, timeout=600, cwd=cwd, env=env,
    )  # fmt: skip


def test_a_plugin_task_runs_through_reproduce_analyze_and_the_report(tmp_path: Path) -> None:
    help_text = _uamcts("reproduce", "--help", cwd=tmp_path).stdout
    assert "{pouring,mixing,toy}" in help_text and "--window-low" in help_text
    out = tmp_path / "toy"
    run = [
        "reproduce", "--task", "toy", "--iterations", "30", "--sizes", "5", "20",
        "--planners", "mcts", "ua-mcts-1", "--window-high", "9", "--jobs", "1", "--quiet",
        "--out", str(out),
    ]  # fmt: skip
    r = _uamcts(*run, "--trials", "2", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "Toy Table I (fitted gain)" in r.stdout
    doc = json.loads((out / "settings.json").read_text())
    assert doc["task"] == "toy" and doc["window_high"] == 9.0 and doc["model"] == "toy-gain"
    assert "plant" not in doc and "tolerance" not in doc  # the pouring task's fields
    records = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    assert len(records) == 8 and {"final_level", "steps"} <= set(records[0])
    report = (out / "report.md").read_text()
    assert "(toy task)" in report and "the final level lies in the goal window" in report
    assert "--window-high 9.0" in report  # the command line gives the task's fields back
    # one more trial resumes the folder: only the new trial's episodes run
    more = _uamcts(*run, "--trials", "3", cwd=tmp_path)
    assert more.returncode == 0, more.stderr
    assert "ran 4 episodes (8 resumed)" in more.stdout
    analyzed = _uamcts("analyze", str(out), cwd=tmp_path)
    assert analyzed.returncode == 0, analyzed.stderr
    assert "12 episodes of 3 trials" in analyzed.stdout and "ua-mcts-1" in analyzed.stdout
    # another task's field is refused on the toy task
    bad = _uamcts(
        "reproduce", "--task", "toy", "--tolerance", "3", "--out", str(tmp_path / "x"), cwd=tmp_path
    )
    assert bad.returncode != 0 and "tolerance is a setting of the pouring task" in bad.stderr
