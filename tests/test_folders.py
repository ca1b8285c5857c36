"""Output folders: nothing of the user's overwritten, one kind per folder, one counting
rule for the report and ``uamcts analyze``, records checked when read, and ``uamcts
check``, which verifies a folder without writing."""

from __future__ import annotations

import json
import shutil

import pytest

from uamcts.cli import main
from uamcts.experiments.analysis import load_run, read_run, settings_differences
from uamcts.experiments.check import check_folder_tree
from uamcts.experiments.folders import (
    KINDS,
    MARKER,
    FolderKindError,
    claim_folder,
    folder_kind,
    make_folder,
)
from uamcts.experiments.records import record_fields, record_problem
from uamcts.experiments.reproduce import ReproduceSettings, run_reproduction
from uamcts.experiments.store import load_results

SMALL = dict(iterations=30, seconds=None, planners=("mcts",), sizes=(5,))
QUICK = ["--iterations", "30", "--planners", "mcts", "--sizes", "5", "--quiet"]


def _tree(folder, lock=True):
    """Every file below ``folder`` with its bytes and mtime (without the writer's lock
    file, which a writer that refuses the folder's records has taken: ``lock=False``)."""
    return sorted(
        (str(p.relative_to(folder)), p.read_bytes(), p.stat().st_mtime_ns)
        for p in folder.rglob("*")
        if p.is_file() and (lock or p.name != "writer.lock")
    )


def _one_line_error(capsys, code):
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and "error: " in err and "Traceback" not in err, err
    return err


@pytest.fixture(scope="module")
def pouring(tmp_path_factory):
    """A reproduction folder of 2 trials (as the current code writes it)."""
    out = tmp_path_factory.mktemp("pouring") / "run"
    run_reproduction(ReproduceSettings(trials=2, **SMALL), out, progress=False, report=False)
    return out


@pytest.fixture
def run(pouring, tmp_path):
    """A copy of :func:`pouring` to change."""
    out = tmp_path / "run"
    shutil.copytree(pouring, out)
    return out


# ------------------------------------------------------------ nothing overwritten
def test_reproduce_refuses_a_folder_of_the_users_files(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    user = tmp_path / "o" / "user"
    (user / "data").mkdir(parents=True)
    (user / "report.md").write_text("my notes\n")
    (user / "data" / "train_5.csv").write_text("my pours\n")
    before = _tree(user)
    err = _one_line_error(capsys, main(["reproduce", "--trials", "2", *QUICK, "--out", "o/user"]))
    assert "--out 'o/user' is not empty (data/, report.md)" in err
    assert "not a reproduction folder" in err
    assert _tree(user) == before and sorted(p.name for p in user.iterdir()) == [
        "data",
        "report.md",
    ]
    # The library refuses it too, before it creates the lock file.
    with pytest.raises(FolderKindError, match="not a reproduction folder"):
        run_reproduction(ReproduceSettings(trials=1, **SMALL), user, progress=False)
    assert _tree(user) == before and not (user / "writer.lock").exists()


def test_table1_refuses_a_folder_of_the_users_data(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "train_40.csv").write_text("my pours\n")
    before = _tree(tmp_path / "mine")
    err = _one_line_error(capsys, main(["table1", "--out", "mine"]))
    assert "--out 'mine' is not empty (train_40.csv) and not a table1 folder" in err
    assert _tree(tmp_path / "mine") == before


def test_camera_examples_refuse_a_folder_of_the_users_files(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "pics").mkdir()
    (tmp_path / "pics" / "full.png").write_bytes(b"my photo")
    err = _one_line_error(capsys, main(["camera", "--examples", "pics"]))
    assert "--examples 'pics' is not empty (full.png)" in err
    assert (tmp_path / "pics" / "full.png").read_bytes() == b"my photo"


# ------------------------------------------------------------ one kind per folder
@pytest.mark.parametrize(
    ("argv", "kind"),
    [
        (["sweep", "--trials", "1", "--planners", "mcts", "--sizes", "5"], "sweep"),
        (["tune", "--planners", "ua-mcts-1", "--sizes", "5"], "tune"),
        (["knob", "--sizes", "5"], "knob"),
        (["table1"], "table1"),
    ],
)
def test_other_commands_refuse_a_reproduction_folder(run, monkeypatch, capsys, argv, kind):
    monkeypatch.chdir(run.parent)
    before = _tree(run)
    err = _one_line_error(capsys, main([*argv, "--out", "run"]))
    assert f"--out 'run' is a reproduction folder (of uamcts reproduce), not a {kind}" in err
    assert _tree(run) == before


def test_reproduce_refuses_a_sweep_folder(run, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    sweep = tmp_path / "sweep"
    (sweep / "seconds_0.5").mkdir(parents=True)  # a sweep as it is written before sweep.json
    shutil.copy(run / "settings.json", sweep / "seconds_0.5")
    before = _tree(sweep)
    err = _one_line_error(capsys, main(["reproduce", "--trials", "1", *QUICK, "--out", "sweep"]))
    assert "--out 'sweep' is a sweep folder (of uamcts sweep), not a reproduction folder" in err
    assert _tree(sweep) == before
    err = _one_line_error(capsys, main(["analyze", "sweep"]))
    assert "holds reproduction folders, not one (a sweep folder)" in err


def test_a_folder_says_its_kind_and_old_folders_are_recognised(run, tmp_path):
    assert json.loads((run / MARKER).read_text()) == {
        "kind": "reproduction",
        "written_by": "uamcts reproduce",
    }
    # Folders of the code before the marker, by the files it writes.
    legacy = {
        "knob": {"settings.json": json.dumps({"plants": ["table1"], "rhos": [0.5]})},
        "reproduction": {"settings.json": "{}"},
        "sweep": {"seconds_0.1/settings.json": "{}"},
        "tune": {"tune.json": "{}"},
        "table1": {"train_40.csv": "", "test.csv": "", "gp_40.json": "{}"},
        "camera-examples": {"params.txt": "# rendered by uamcts.pouring.camera\n"},
    }
    # a data-seeds folder is written with its marker from the start: none lacks it
    assert set(legacy) == set(KINDS) - {"data-seeds"}
    for kind, files in legacy.items():
        folder = tmp_path / kind
        for name, text in files.items():
            (folder / name).parent.mkdir(parents=True, exist_ok=True)
            (folder / name).write_text(text)
        assert folder_kind(folder) == kind
        claim_folder(folder, kind)
        for other in set(KINDS) - {kind}:
            with pytest.raises(FolderKindError, match=f"is a {kind} folder"):
                claim_folder(folder, other)
    # CSV files alone may be the user's pours, models alone a reproduction's models/;
    # an empty folder or its lock is no one's.
    (tmp_path / "pours").mkdir()
    (tmp_path / "pours" / "train_40.csv").write_text("")
    assert folder_kind(tmp_path / "pours") is None
    assert folder_kind(run / "models") is None and folder_kind(run / "data") is None
    (tmp_path / "locked").mkdir()
    (tmp_path / "locked" / "writer.lock").write_text("")
    assert folder_kind(tmp_path / "locked") == "" and folder_kind(tmp_path / "nope") == ""
    # The marker wins over the files, and is written once.
    make_folder(tmp_path / "pours", "table1")
    assert folder_kind(tmp_path / "pours") == "table1"
    marker = (tmp_path / "pours" / MARKER).read_bytes()
    make_folder(tmp_path / "pours", "table1")
    assert (tmp_path / "pours" / MARKER).read_bytes() == marker


def test_a_folder_from_before_the_marker_resumes(run):
    (run / MARKER).unlink()
    res = run_reproduction(ReproduceSettings(trials=2, **SMALL), run, progress=False, report=False)
    assert res.ran == 0 and res.skipped == 2
    assert json.loads((run / MARKER).read_text())["kind"] == "reproduction"


def test_a_sweep_folder_is_marked_and_its_runs_are_reproductions(tmp_path):
    from uamcts.studies.sweep import run_sweep

    base = ReproduceSettings(trials=1, planners=("mcts",), sizes=(5,))
    run_sweep(base, tmp_path / "sweep", [0.002], progress=False)
    assert folder_kind(tmp_path / "sweep") == "sweep"
    assert folder_kind(tmp_path / "sweep" / "seconds_0.002") == "reproduction"
    assert json.loads((tmp_path / "sweep" / MARKER).read_text())["written_by"] == "uamcts sweep"
    check = check_folder_tree(tmp_path / "sweep")
    assert check.ok and check.episodes == 1, check.problems


# ------------------------------------------------------------ one counting rule
def test_report_and_analyze_count_the_trials_of_the_settings(run, capsys, monkeypatch):
    from uamcts.pouring.study import PouringStudy

    monkeypatch.setattr(PouringStudy, "figures", lambda self, outcome, models: [])
    s3 = ReproduceSettings(trials=3, **SMALL)
    run_reproduction(s3, run, progress=False, report=False)
    res = run_reproduction(ReproduceSettings(trials=2, **SMALL), run, progress=False)
    assert res.ran == 0 and len(res.records) == 2 and res.beyond == 1
    report = (run / "report.md").read_text()
    assert "Episodes recorded: 2 of 2; 1 more of trials 2 and later are recorded" in report
    summary = json.loads((run / "summary.json").read_text())
    assert [r["trials"] for r in summary["table2"]] == [2]
    settings, records = read_run(run)
    assert len(records) == 2 and load_run(run).beyond == 1 and settings["trials"] == 2
    assert main(["analyze", str(run)]) == 0
    out = capsys.readouterr().out
    assert f"{run}: 2 episodes of 2 trials" in out and "1 more of later trials" in out
    # Asked for 3 trials again, both count 3.
    run_reproduction(s3, run, progress=False)
    assert "Episodes recorded: 3 of 3\n" in (run / "report.md").read_text()
    assert len(read_run(run)[1]) == 3 and load_run(run).beyond == 0


# ------------------------------------------------------------ records checked
def _edit(path, line, **fields):
    lines = path.read_text().splitlines()
    rec = json.loads(lines[line])
    for k, v in fields.items():
        if "." in k:  # steps.0.alpha
            _, i, name = k.split(".")
            rec["steps"][int(i)][name] = v
        else:
            rec[k] = v
    lines[line] = json.dumps(rec)
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        ({"trial": -4}, "line 2: trial must be an integer >= 0, got -4"),
        ({"success": "yes"}, "line 2: success must be true or false, got 'yes'"),
        ({"dataset_size": 5.0}, "line 2: dataset_size must be an integer, got 5.0"),
        ({"planner": 3}, "line 2: planner must be a string, got 3"),
        ({"n_actions": 99}, "line 2: n_actions is 99 but the record has"),
        ({"steps.0.alpha": "x"}, r"line 2: steps\[0\]\.alpha must be a number, got 'x'"),
        ({"final_measured_level": None}, "line 2: final_measured_level must be a number"),
    ],
)
def test_a_bad_record_is_refused_with_its_line(run, capsys, edit, message):
    path = run / "results.jsonl"
    _edit(path, 1, **edit)
    before = _tree(run, lock=False)
    with pytest.raises(ValueError, match=message):
        load_results(path, task="pouring")
    with pytest.raises(ValueError, match=message):
        read_run(run)
    with pytest.raises(ValueError, match=message):
        run_reproduction(ReproduceSettings(trials=2, **SMALL), run, progress=False)
    err = _one_line_error(capsys, main(["analyze", str(run)]))
    assert "results.jsonl, line 2: " in err
    assert _tree(run, lock=False) == before


def test_a_duplicated_line_is_refused(run, capsys):
    path = run / "results.jsonl"
    first = path.read_text().splitlines()[0]
    path.write_text(path.read_text() + first + "\n")
    with pytest.raises(ValueError, match=r"line 3: a second record of the episode of line 1"):
        read_run(run)
    err = _one_line_error(capsys, main(["analyze", "--compare", str(run)]))
    assert "line 3: a second record of the episode of line 1 (mcts, 5 points, trial 0)" in err


def test_record_fields_follow_the_writers_dataclasses():
    from dataclasses import fields

    from uamcts.mixing.episode import MixingEpisodeResult, MixingStepRecord
    from uamcts.pouring.episode import EpisodeResult, StepRecord

    for task, result, step in (
        ("pouring", EpisodeResult, StepRecord),
        ("mixing", MixingEpisodeResult, MixingStepRecord),
    ):
        top, steps = record_fields(task)
        assert {f.name for f in fields(result)} <= set(top)
        assert set(steps) == {f.name for f in fields(step)}
    assert "y_ref" in record_fields("mixing")[0] and "y_ref" not in record_fields("pouring")[0]
    assert record_problem([1]) == "not a JSON object (a list)"


# ------------------------------------------------------------ uamcts check
def test_check_reads_a_good_folder_and_writes_nothing(run, capsys):
    before = _tree(run)
    entries = sorted(p.name for p in run.rglob("*"))
    assert main(["check", str(run)]) == 0
    out = capsys.readouterr().out
    assert out == f"{run}: ok (reproduction folder; 8 files, 2 episodes checked)\n"
    assert _tree(run) == before and sorted(p.name for p in run.rglob("*")) == entries


def test_check_lists_every_problem_of_a_bad_folder(run, capsys):
    path = run / "results.jsonl"
    first = path.read_text().splitlines()[0]
    _edit(path, 1, success="yes")
    path.write_text(path.read_text() + first + "\n")
    model = run / "models" / "gp_5.json"
    doc = json.loads(model.read_text())
    doc["content"]["settings"]["n_restarts_optimizer"] = 0  # an edit the checksum catches
    model.write_text(json.dumps(doc))
    before = _tree(run)
    assert main(["check", str(run)]) == 1
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == f"{path}, line 2: success must be true or false, got 'yes'"
    assert lines[1].startswith(f"{path}, line 3: a second record of the episode of line 1")
    assert "gp_5.json" in lines[2] and "checksum mismatch" in lines[2]
    assert lines[3].startswith(f"{run}: 3 problems (reproduction folder")
    assert len(lines) == 4 and _tree(run) == before


def test_check_of_settings_a_foreign_folder_and_no_folder(run, tmp_path, capsys):
    doc = json.loads((run / "settings.json").read_text())
    doc["tau"] = -1
    (run / "settings.json").write_text(json.dumps(doc))
    assert main(["check", str(run)]) == 1
    out = capsys.readouterr().out
    assert f"{run / 'settings.json'}: tau must be" in out
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("x")
    assert main(["check", str(tmp_path / "mine"), "--quiet"]) == 1
    assert "not a folder of uamcts" in capsys.readouterr().out
    _one_line_error(capsys, main(["check", str(tmp_path / "nope")]))


# ------------------------------------------------------------ analyze --compare
def test_compare_says_what_differs(run, tmp_path, capsys):
    mixing = tmp_path / "mixing"
    run_reproduction(
        ReproduceSettings(task="mixing", trials=3, **dict(SMALL, iterations=20)),
        mixing,
        progress=False,
        report=False,
    )
    assert main(["analyze", "--compare", str(run), str(mixing)]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.startswith("these runs differ in: task (pouring, mixing); iterations (30, 20)")
    assert "trials (2, 3)" in first
    assert main(["analyze", "--compare", str(run), str(run)]) == 0
    assert capsys.readouterr().out.startswith("these runs have the same settings\n")
    # The mixing task's records are checked against its own fields.
    assert check_folder_tree(mixing).ok
    _edit(mixing / "results.jsonl", 0, **{"steps.0.true_concentration": "high"})
    with pytest.raises(ValueError, match=r"line 1: steps\[0\]\.true_concentration must be"):
        read_run(mixing)
    _edit(mixing / "results.jsonl", 0, **{"steps.0.true_concentration": 1.0, "y_ref": None})
    with pytest.raises(ValueError, match="line 1: y_ref must be a number, got None"):
        read_run(mixing)
    # A folder from before a field existed differs only in what it ran.
    old = {k: v for k, v in ReproduceSettings(**SMALL).to_dict().items() if k != "task"}
    assert settings_differences([old, ReproduceSettings(**SMALL).to_dict()]) == {}
