"""Episode runner, reproduction bookkeeping (resume, settings, jobs) and statistics."""

import json
import os
import re
import subprocess
import sys
import warnings
from dataclasses import dataclass

import numpy as np
import pytest

import uamcts
from uamcts.experiments.analysis import read_run
from uamcts.experiments.backend import WorkerDiedError
from uamcts.experiments.reproduce import (
    FolderLockedError,
    OutputFolderError,
    ReproduceSettings,
    SettingsMismatchError,
    effective_jobs,
    load_results,
    run_reproduction,
    summarize,
    trial_x_ref,
    wilson_interval,
)
from uamcts.experiments.store import folder_lock
from uamcts.models import VarianceMDEMixin
from uamcts.pouring.episode import run_episode
from uamcts.pouring.paper import TABLE2
from uamcts.pouring.problem import PouringProblem, PouringProblemConfig


def test_wilson_interval_hand_computed():
    assert wilson_interval(24, 30) == pytest.approx((0.62694, 0.90495), abs=1e-5)
    assert wilson_interval(15, 30) == pytest.approx((0.33154, 0.66846), abs=1e-5)
    assert wilson_interval(0, 30) == (0.0, pytest.approx(0.11351, abs=1e-5))
    assert wilson_interval(30, 30) == (pytest.approx(0.88649, abs=1e-5), 1.0)


class StepModel(VarianceMDEMixin):
    """x_next = x + 10 d (alpha ignored), variance 1."""

    n_features = 3

    def predict_mean_var_prior(self, Z, *, check_input=True):
        Z = np.asarray(Z)
        return Z[:, 0] + 10.0 * Z[:, 2], np.ones(len(Z)), np.ones(len(Z))


@dataclass
class _Out:
    measured_level_pct: float
    true_level_pct: float


class FakePlant:
    """Pours exactly 10 d per action, with a fixed measurement offset."""

    def __init__(self, offset=0.0, gain=10.0):
        self.offset = offset
        self.gain = gain
        self.level = 0.0

    def reset(self, seed=None):
        self.level = 0.0
        return self.level + self.offset

    def pour(self, alpha, d):
        self.level += self.gain * d
        return _Out(self.level + self.offset, self.level)


def _task(x_ref):
    return PouringProblem(
        StepModel(),
        PouringProblemConfig(x_ref=x_ref, alphas=(1.5,), durations=(1.0, 2.0)),
    )


def test_episode_reaches_goal_and_records_steps():
    task = _task(40.0)
    planner = uamcts.make_planner("mcts", task, iterations=300, seconds=None, rng=0)
    res = run_episode(planner, task, FakePlant())
    assert res.success and res.success_measured
    assert res.n_actions == 2 and not res.hit_action_limit
    assert res.final_true_level == pytest.approx(40.0)
    s0 = res.steps[0]
    assert s0.level_before == 0.0 and s0.predicted_level == pytest.approx(10.0 * s0.d)
    assert s0.mde == 1.0 and s0.iterations == 300


def test_episode_action_limit_and_failure():
    task = _task(60.0)
    planner = uamcts.make_planner("mcts", task, iterations=50, seconds=None, rng=0)
    res = run_episode(planner, task, FakePlant(gain=1.0), max_actions=3)
    assert res.n_actions == 3 and res.hit_action_limit and not res.success


def test_episode_success_is_judged_on_true_level():
    task = _task(33.0)
    planner = uamcts.make_planner("mcts", task, iterations=300, seconds=None, rng=0)
    # The sensor reads 5 % high: the measured level ends in the goal, the true one does not.
    res = run_episode(planner, task, FakePlant(offset=5.0))
    assert res.final_measured_level == pytest.approx(35.0)
    assert res.final_true_level == pytest.approx(30.0)
    assert res.success_measured and not res.success


def test_episode_measure_hook_replaces_plant_measurement():
    task = _task(40.0)
    planner = uamcts.make_planner("mcts", task, iterations=300, seconds=None, rng=0)
    seen = []

    def measure(true_level):
        seen.append(true_level)
        return true_level

    res = run_episode(planner, task, FakePlant(offset=50.0), measure=measure)
    assert res.success and seen[0] == 0.0 and len(seen) == res.n_actions + 1


def test_settings_validation():
    with pytest.raises(ValueError, match=r"trials must be an integer in \[1, 100000\]"):
        ReproduceSettings(trials=0)
    with pytest.raises(ValueError, match="a budget is required"):
        ReproduceSettings(seconds=None, iterations=None)
    with pytest.raises(ValueError, match="planners must be one of"):
        ReproduceSettings(planners=("uct",))
    with pytest.raises(ValueError, match=r"sizes must be in \[2, 40\]"):
        ReproduceSettings(sizes=(400,))
    with pytest.raises(ValueError, match="measure must be one of direct, camera"):
        ReproduceSettings(measure="lidar")
    with pytest.raises(ValueError, match="x_ref_high must be in"):
        ReproduceSettings(x_ref_low=50.0, x_ref_high=40.0)


def test_effective_jobs_caps_time_budgeted_runs(monkeypatch):
    monkeypatch.setattr("os.cpu_count", lambda: 2)
    n, msg = effective_jobs(8, ReproduceSettings(seconds=0.5))
    assert n == 2 and "cores" in msg
    n, msg = effective_jobs(8, ReproduceSettings(seconds=None, iterations=100))
    assert n == 8 and msg is None
    # An iteration budget: at most 4 workers per core, and never more than the tasks.
    n, msg = effective_jobs(1000, ReproduceSettings(seconds=None, iterations=100))
    assert n == 8 and "4 per core" in msg
    assert effective_jobs(8, ReproduceSettings(seconds=None, iterations=9), tasks=3) == (3, None)
    assert effective_jobs(-1, ReproduceSettings())[0] == 2
    with pytest.raises(ValueError, match=r"jobs must be -1 \(all cores\) or an integer >= 1"):
        effective_jobs(0, ReproduceSettings())


def test_targets_are_shared_across_planners_and_differ_across_trials():
    s = ReproduceSettings()
    xs = [trial_x_ref(s, t) for t in range(20)]
    assert all(s.x_ref_low <= x <= s.x_ref_high for x in xs)
    assert len(set(xs)) == 20
    assert trial_x_ref(s, 3) == trial_x_ref(ReproduceSettings(planners=("mcts",)), 3)


def _strip(records):
    out = []
    for r in records:
        r = dict(r)
        r.pop("wall_s")
        for s in r["steps"]:
            s.pop("elapsed_s")
        out.append(r)
    return sorted(out, key=lambda r: (r["planner"], r["dataset_size"], r["trial"]))


SMALL = dict(iterations=40, seconds=None, planners=("mcts", "ua-mcts-1"), sizes=(5,))


def test_reproduction_writes_outputs_resumes_and_extends(tmp_path, capsys):
    out = tmp_path / "run"
    res = run_reproduction(ReproduceSettings(trials=2, **SMALL), out, progress=False)
    assert res.ran == 4 and res.skipped == 0
    lines = (out / "results.jsonl").read_text().splitlines()
    assert len(lines) == 4
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary) >= {"settings", "table1", "table2"}
    row = summary["table2"][0]
    assert set(row) >= {
        "planner",
        "dataset_size",
        "trials",
        "success_rate",
        "success_ci95",
        "actions_mean",
        "actions_std",
    }
    assert 0.0 <= row["success_rate"] <= 1.0 and row["trials"] == 2
    assert summary["table1"][0]["dataset_size"] == 5 and summary["table1"][0]["mse"] > 0
    report = (out / "report.md").read_text()
    assert "Table II" in report and "uamcts reproduce --trials 2" in report
    assert (out / "fig4_actions.png").exists() and (out / "summary.csv").exists()

    again = run_reproduction(ReproduceSettings(trials=2, **SMALL), out, progress=False)
    assert again.ran == 0 and again.skipped == 4
    more = run_reproduction(ReproduceSettings(trials=3, **SMALL), out, progress=False)
    assert more.ran == 2 and more.skipped == 4
    assert len((out / "results.jsonl").read_text().splitlines()) == 6

    with pytest.raises(SettingsMismatchError, match=r"tau: was 0\.1, now 0\.5"):
        run_reproduction(ReproduceSettings(trials=2, tau=0.5, **SMALL), out, progress=False)


def test_continuous_reproduction_runs_and_resumes(tmp_path):
    out = tmp_path / "run"
    kw = dict(SMALL, actions="continuous", k_action=1.5)
    res = run_reproduction(ReproduceSettings(trials=2, **kw), out, progress=False)
    assert res.ran == 4 and res.skipped == 0
    records = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()]
    grid_alphas = {1.5, 1.75, 2.0, 2.25}
    steps = [s for r in records for s in r["steps"]]
    assert steps and all(1.5 <= s["alpha"] <= 2.25 and 0.1 <= s["d"] <= 1.5 for s in steps)
    assert any(s["alpha"] not in grid_alphas for s in steps)  # off the grid
    report = (out / "report.md").read_text()
    assert "--actions continuous --k-action 1.5" in report
    again = run_reproduction(ReproduceSettings(trials=3, **kw), out, progress=False)
    assert again.ran == 2 and again.skipped == 4
    # The grid run of the same settings is another run: its id differs.
    grid = ReproduceSettings(trials=2, **SMALL)
    assert grid.identity_hash() != ReproduceSettings(trials=2, **kw).identity_hash()
    with pytest.raises(SettingsMismatchError, match="actions"):
        run_reproduction(grid, out, progress=False)


def test_torn_last_line_is_left_by_readers_and_moved_by_the_writer(tmp_path):
    out = tmp_path / "run"
    run_reproduction(ReproduceSettings(trials=1, **SMALL), out, progress=False, report=False)
    path = out / "results.jsonl"
    lines = path.read_text().splitlines()
    torn = lines[1][: len(lines[1]) // 2]
    path.write_text(lines[0] + "\n" + torn)
    before = path.read_bytes()
    # Readers skip the torn line and leave the file alone.
    with pytest.warns(RuntimeWarning, match="half-written last line"):
        assert len(load_results(path)) == 1
    with pytest.warns(RuntimeWarning, match="half-written last line"):
        _, recs = read_run(out)
    assert len(recs) == 1 and path.read_bytes() == before
    # The writer moves the torn bytes to results.jsonl.torn (appending), says so once,
    # and runs the episode again.
    (out / "results.jsonl.torn").write_text("older\n")
    said = []
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = run_reproduction(
            ReproduceSettings(trials=1, **SMALL), out, progress=False, report=False,
            on_message=said.append,
        )  # fmt: skip
    assert res.ran == 1 and res.skipped == 1
    assert [m for m in said if "half-written" in m and "results.jsonl.torn" in m] == [said[0]]
    assert (out / "results.jsonl.torn").read_text() == "older\n" + torn + "\n"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        recs = load_results(path)
    assert _strip(recs) == _strip([json.loads(x) for x in lines])


def test_last_record_without_newline_is_completed(tmp_path):
    out = tmp_path / "run"
    run_reproduction(ReproduceSettings(trials=1, **SMALL), out, progress=False, report=False)
    path = out / "results.jsonl"
    lines = path.read_text().splitlines()
    path.write_text(lines[0])  # a complete record whose newline did not make it
    res = run_reproduction(ReproduceSettings(trials=1, **SMALL), out, progress=False, report=False)
    assert res.ran == 1 and not (out / "results.jsonl.torn").exists()
    assert _strip(load_results(path)) == _strip([json.loads(x) for x in lines])


def test_one_writer_per_folder(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLD_LOCK, str(out)],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(
            FolderLockedError, match=rf"being written by another run \(pid {holder.pid}: "
        ):
            run_reproduction(ReproduceSettings(trials=1, **SMALL), out, progress=False)
        assert sorted(p.name for p in out.iterdir()) == ["writer.lock"]
    finally:
        holder.kill()  # the lock goes with the process
        holder.wait()
    res = run_reproduction(ReproduceSettings(trials=1, **SMALL), out, progress=False, report=False)
    assert res.ran == 2
    # In one process too: a second writer is refused while the first holds the folder.
    with folder_lock(out), pytest.raises(FolderLockedError, match=f"pid {os.getpid()}: "):
        run_reproduction(ReproduceSettings(trials=1, **SMALL), out, progress=False)


HOLD_LOCK = """
import sys
from pathlib import Path
from uamcts.experiments.store import folder_lock
with folder_lock(Path(sys.argv[1])):
    print("locked", flush=True)
    sys.stdin.read()
"""


def _tree(folder):
    return sorted(
        (str(p.relative_to(folder)), p.read_bytes() if p.is_file() else None)
        for p in folder.rglob("*")
        if p.name != "writer.lock"
    )


_OTHER = json.dumps(ReproduceSettings(tau=0.5, **SMALL).to_dict())


@pytest.mark.parametrize(
    "name, text, error, match",
    [
        (None, "x", OutputFolderError, "is a file, not a folder"),
        ("settings.json", "[1, 2]", SettingsMismatchError, "not a JSON object"),
        ("settings.json", "{", SettingsMismatchError, "not valid JSON"),
        ("settings.json", _OTHER, SettingsMismatchError, r"tau: was 0\.5, now 0\.1"),
        ("results.jsonl", '{"settings_id": "x"}\n', SettingsMismatchError, "other settings"),
        ("results.jsonl", 'not json\n{"a": 1}\n', ValueError, "line 1: not a JSON record"),
    ],
)
def test_everything_is_checked_before_anything_is_written(tmp_path, name, text, error, match):
    out = tmp_path / "run"
    if name is None:  # --out names an existing file
        out.write_text(text)
    else:
        out.mkdir()
        (out / name).write_text(text)
    before = out.read_bytes() if name is None else _tree(out)
    with pytest.raises(error, match=match):
        run_reproduction(ReproduceSettings(trials=1, **SMALL), out, progress=False)
    assert (out.read_bytes() if name is None else _tree(out)) == before


def test_a_second_record_of_an_episode_is_refused_with_its_line(tmp_path):
    out = tmp_path / "run"
    run_reproduction(ReproduceSettings(trials=2, **SMALL), out, progress=False, report=False)
    path = out / "results.jsonl"
    lines = path.read_text().splitlines()
    dup = json.loads(lines[0])
    dup["success"] = not dup["success"]
    path.write_text("\n".join([*lines, json.dumps(dup), lines[1]]) + "\n")
    before = _tree(out)
    key = f"({dup['planner']}, {dup['dataset_size']} points, trial {dup['trial']})"
    with pytest.raises(
        ValueError, match=rf"line 5: a second record of the episode of line 1 {re.escape(key)}"
    ):
        run_reproduction(ReproduceSettings(trials=2, **SMALL), out, progress=False, report=False)
    with pytest.raises(ValueError, match="line 5: a second record"):
        load_results(path)
    assert _tree(out) == before


def test_legacy_folder_with_c_resumes_without_rerunning(tmp_path):
    out = tmp_path / "run"
    s = ReproduceSettings(trials=2, **SMALL)
    run_reproduction(s, out, progress=False, report=False)
    # A folder as it was written before the goal tolerance was renamed from ``c``.
    doc = json.loads((out / "settings.json").read_text())
    doc["c"] = doc.pop("tolerance")
    (out / "settings.json").write_text(json.dumps(doc))
    path = out / "results.jsonl"
    recs = [json.loads(x) for x in path.read_text().splitlines()]
    for r in recs:
        r["c"] = r.pop("tolerance")
    path.write_text("".join(json.dumps(r) + "\n" for r in recs))
    res = run_reproduction(s, out, progress=False, report=False)
    assert res.ran == 0 and res.skipped == 4
    assert all(r["tolerance"] == s.tolerance and "c" not in r for r in res.records)
    assert "tolerance" in json.loads((out / "settings.json").read_text())


class _DyingBackend:
    """Runs the first task, then reports a dead worker."""

    def execute(self, tasks, fn, n_jobs):
        yield fn(*tasks[0])
        raise WorkerDiedError("TerminatedWorkerError: killed")


def test_worker_death_keeps_what_was_recorded(tmp_path):
    said = []
    res = run_reproduction(
        ReproduceSettings(trials=2, **SMALL), tmp_path / "run", progress=False, report=False,
        on_message=said.append, backend=_DyingBackend(),
    )  # fmt: skip
    assert res.interrupted and res.ran == 1 and len(res.records) == 1
    assert any("a worker process died (TerminatedWorkerError: killed)" in m for m in said)


PLUGIN = """
from dataclasses import replace
from uamcts.engine.registry import get_planner_spec, register_planner
register_planner(
    replace(get_planner_spec("mcts"), name="plugin-mcts", label="plugin MCTS", paper=False),
    replace=True,
)
"""


def test_workers_load_the_plugins(tmp_path, monkeypatch):
    from joblib.externals.loky import get_reusable_executor

    from uamcts import plugins
    from uamcts.engine import registry

    name = f"uamcts_test_plugin_{os.getpid()}"
    (tmp_path / f"{name}.py").write_text(PLUGIN)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(registry.PLANNERS, "_entries", dict(registry.PLANNERS._entries))
    monkeypatch.setattr(plugins, "_LOADED", [])
    get_reusable_executor().shutdown(wait=True)  # new workers: this sys.path, no plugin yet
    plugins.load_plugins([name])
    s = ReproduceSettings(trials=1, iterations=40, seconds=None, planners=("plugin-mcts", "mcts"),
                          sizes=(5,))  # fmt: skip
    res = run_reproduction(s, tmp_path / "run", jobs=2, progress=False, report=False,
                           plugins=[name])  # fmt: skip
    assert res.ran == 2 and not res.interrupted
    by = {r["planner"]: r for r in res.records}
    # The same planner under another name: its own seed, the same kind of search.
    assert by["plugin-mcts"]["steps"][0]["iterations"] == 40


def test_corrupt_line_in_the_middle_is_an_error(tmp_path):
    path = tmp_path / "results.jsonl"
    path.write_text('\nnot json\n{"b": 2}\n')
    with pytest.raises(ValueError, match="line 2: not a JSON record"):
        load_results(path)
    path.write_text('{"a": 1}\nnot json\n{"b": 2}\n')
    with pytest.raises(ValueError, match="line 1: lacks settings_id, planner"):
        load_results(path)


def test_results_independent_of_jobs(tmp_path):
    s = ReproduceSettings(trials=2, **SMALL)
    one = run_reproduction(s, tmp_path / "one", jobs=1, progress=False, report=False)
    two = run_reproduction(s, tmp_path / "two", jobs=2, progress=False, report=False)
    assert one.ran == two.ran == 4
    a = load_results(tmp_path / "one" / "results.jsonl")
    b = load_results(tmp_path / "two" / "results.jsonl")
    assert _strip(a) == _strip(b)


def test_summarize_counts():
    recs = [
        {"planner": "mcts", "dataset_size": 5, "trial": t, "success": s, "success_measured": s,
         "n_actions": n, "hit_action_limit": False}
        for t, (s, n) in enumerate([(True, 1), (False, 3), (True, 2)])
    ]  # fmt: skip
    (row,) = summarize([*recs, {**recs[1], "success": True}], ["mcts"], [5], TABLE2)
    assert row["success_rate"] == pytest.approx(2 / 3)
    assert row["actions_mean"] == pytest.approx(2.0)
    assert row["actions_std"] == pytest.approx(np.std([1, 3, 2]))
    assert row["paper_success_rate"] == 0.64
    (row,) = summarize(recs, ["mcts"], [5])  # no paper numbers unless given
    assert row["paper_success_rate"] is None
