"""``uamcts reproduce`` with the user's own pours (``--data DIR``), a saved model file
(``--model FILE``), any nested data-set size (``--sizes``), the oracle's single run and
the widening parameters that apply to continuous actions only."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from uamcts.cli import main
from uamcts.experiments.report import command_line
from uamcts.experiments.settings import BUILTIN_POURS, ReproduceSettings
from uamcts.models import fit_model
from uamcts.pouring.data import make_paper_datasets, write_csv
from uamcts.pouring.model_fit import (
    data_digest,
    data_sizes,
    fit_paper_models,
    load_user_datasets,
)
from uamcts.study.model_files import file_sha256, read_model_file, training_rows

TINY = ["--trials", "2", "--iterations", "50", "--planners", "mcts", "--quiet"]
DIGEST = "ab" * 32


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def _records(out: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]


def _episode(r: dict[str, Any]) -> dict[str, Any]:
    """A record without its settings id and timings (what the planner decided)."""
    r = {k: v for k, v in r.items() if k not in ("settings_id", "wall_s")}
    r["steps"] = [{k: v for k, v in s.items() if k != "elapsed_s"} for s in r["steps"]]
    return r


@pytest.fixture(scope="module")
def inputs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A data folder (train_7.csv, train_5.csv, test.csv), a 5-point GP file as
    ``uamcts table1 --out`` writes it, and files that are not what they claim."""
    root = tmp_path_factory.mktemp("inputs")
    data = make_paper_datasets(0, sizes=(40, 7, 5))
    pours = root / "pours"
    pours.mkdir()
    for n in (7, 5):
        write_csv(data.train[n], pours / f"train_{n}.csv")
    write_csv(data.test, pours / "test.csv")
    gp = fit_model("gp", data.train[5].features(), data.train[5].targets())
    gp.save(root / "gp_5.json")
    X = np.column_stack([data.train[5].features(), data.train[5].d])
    fit_model("gp", X, data.train[5].targets()).save(root / "gp_4features.json")
    (root / "notamodel.json").write_text('{"hello": 1}\n')
    short = root / "short"
    short.mkdir()
    write_csv(data.train[5], short / "train_7.csv")  # 5 pours in a 7-pour file
    write_csv(data.test, short / "test.csv")
    bad = root / "bad"
    bad.mkdir()
    (bad / "train_5.csv").write_text(
        "level_before_pct,alpha_rad,duration_s,level_after_pct\n1,x,1,2\n"
    )
    write_csv(data.test, bad / "test.csv")
    return {"root": root, "pours": pours, "gp": root / "gp_5.json"}


# ------------------------------------------------------------------ --data DIR


def test_data_folder_fits_on_the_users_pours_and_resumes_by_content(inputs, tmp_path, capsys):
    pours = inputs["pours"]
    before = _snapshot(pours)
    out = tmp_path / "run"
    assert main(["reproduce", *TINY, "--data", str(pours), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert f"data: your pours in {pours} (sizes 7, 5; 20 test pours" in text
    assert _snapshot(pours) == before  # the user's files are read, never written
    settings = json.loads((out / "settings.json").read_text())
    assert settings["sizes"] == [7, 5]
    assert settings["data_sha256"] == data_digest(pours, (7, 5))
    assert "data_dir" not in settings  # where the data lies is not part of the settings
    assert {(r["dataset_size"], r["trial"]) for r in _records(out)} == {
        (7, 0),
        (7, 1),
        (5, 0),
        (5, 1),
    }
    assert _snapshot(out / "data") == before  # a byte-for-byte copy of what was read
    summary = json.loads((out / "summary.json").read_text())
    assert [r["dataset_size"] for r in summary["table1"]] == [7, 5]
    assert "--data " + str(pours) in (out / "report.md").read_text()
    # The same pours in another folder are the same data: the run resumes.
    moved = tmp_path / "moved"
    moved.mkdir()
    for name, raw in before.items():
        (moved / name).write_bytes(raw)
    assert main(["reproduce", *TINY, "--data", str(moved), "--out", str(out)]) == 0
    assert "ran 0 episodes (4 resumed)" in capsys.readouterr().out
    # A changed pour is other data: refused in one line, nothing changed.
    with (moved / "test.csv").open("a") as fh:
        fh.write("10.0,1.0,1.0,12.0\n")
    results = (out / "results.jsonl").read_bytes()
    assert main(["reproduce", *TINY, "--data", str(moved), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "data_sha256: was" in err, err
    assert (out / "results.jsonl").read_bytes() == results


def test_data_folder_of_one_size(inputs, tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["reproduce", *TINY, "--data", str(inputs["pours"]), "--sizes", "5", "--out", str(out)]
    assert main(argv) == 0
    assert "(sizes 5; 20 test pours" in capsys.readouterr().out
    assert {r["dataset_size"] for r in _records(out)} == {5}
    assert sorted(p.name for p in (out / "data").iterdir()) == ["test.csv", "train_5.csv"]


def test_load_user_datasets_and_its_digest(inputs, tmp_path):
    pours = inputs["pours"]
    assert data_sizes(pours) == (7, 5)
    user = load_user_datasets(pours)
    assert sorted(user.train) == [5, 7] and len(user.train[7]) == 7 and len(user.test) == 20
    assert user.digest == data_digest(pours, (7, 5)) != data_digest(pours, (5,))
    # the digest is the sha256 of what sha256sum prints for the files, in name order
    import hashlib

    listing = "".join(f"{file_sha256(pours / n)}  {n}\n" for n in sorted(_snapshot(pours)))
    assert user.digest == hashlib.sha256(listing.encode()).hexdigest()


# ---------------------------------------------------------------- --model FILE


def test_model_file_plans_as_the_reproductions_own_model(inputs, tmp_path, capsys):
    gp = inputs["gp"]
    raw = gp.read_bytes()
    own, mine = tmp_path / "own", tmp_path / "mine"
    assert main(["reproduce", *TINY, "--sizes", "5", "--out", str(own)]) == 0
    capsys.readouterr()
    assert main(["reproduce", *TINY, "--model", str(gp), "--out", str(mine)]) == 0
    text = capsys.readouterr().out
    assert f"model: the 'gp' model of {gp} (fitted on 5 pours" in text
    assert "its runs are size 5 in the tables" in text
    assert gp.read_bytes() == raw
    settings = json.loads((mine / "settings.json").read_text())
    assert settings["model_sha256"] == file_sha256(gp) and settings["sizes"] == [5]
    # The same GP the reproduction fits on its 5 pours: the same decisions.
    assert sorted(map(json.dumps, map(_episode, _records(mine)))) == sorted(
        map(json.dumps, map(_episode, _records(own)))
    )
    assert f"--model {gp}" in (mine / "report.md").read_text()
    # A changed model file is another model: refused on resume.
    changed = tmp_path / "gp.json"
    data = make_paper_datasets(0)
    fit_model("gp", data.train[10].features(), data.train[10].targets()).save(changed)
    label = ["--sizes", "5"]
    assert main(["reproduce", *TINY, "--model", str(changed), *label, "--out", str(mine)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "model_sha256: was" in err, err


def test_model_file_label_can_be_given(inputs, tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["reproduce", *TINY, "--model", str(inputs["gp"]), "--sizes", "12", "--out", str(out)]
    assert main(argv) == 0
    assert "its runs are size 12 in the tables" in capsys.readouterr().out
    assert {r["dataset_size"] for r in _records(out)} == {12}


def test_read_model_file_checks_task_features_and_bytes(inputs):
    loaded = read_model_file(inputs["gp"], "pouring", 3)
    assert loaded.name == "gp" and loaded.rows == 5 == training_rows(loaded.model)
    with pytest.raises(ValueError, match="of task 'pouring'; this run's task is 'mixing'"):
        read_model_file(inputs["gp"], "mixing")
    with pytest.raises(ValueError, match="holds a model of 4 features; task 'pouring' plans"):
        read_model_file(inputs["root"] / "gp_4features.json", "pouring", 3)
    with pytest.raises(ValueError, match="changed: its sha256 is"):
        read_model_file(inputs["gp"], "pouring", 3, sha256=DIGEST)


# ------------------------------------------------------------ the oracle, sizes


def test_oracle_runs_once_without_table1(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["reproduce", *TINY, "--model", "oracle", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "model 'oracle' needs no data: it runs once per planner and trial" in text
    assert "Table I: none (the model needs no data)" in text and "uamcts MSE" not in text
    assert sorted((r["dataset_size"], r["trial"]) for r in _records(out)) == [(0, 0), (0, 1)]
    assert not (out / "models").exists() and not (out / "data").exists()
    report = (out / "report.md").read_text()
    assert "None: the model needs no data." in report and "GP test MSE" not in report
    assert "--sizes 0 --model oracle" in report


def test_oracle_run_labelled_as_an_earlier_folder(tmp_path, capsys):
    """``--model oracle --sizes 40`` (as ``scripts/experiments`` runs it): one run,
    labelled 40, with the settings id of the folders written before."""
    out = tmp_path / "run"
    argv = ["reproduce", *TINY, "--model", "oracle", "--sizes", "40", "--out", str(out)]
    assert main(argv) == 0
    assert "recorded as size 40, and there is no Table I" in capsys.readouterr().out
    assert {r["dataset_size"] for r in _records(out)} == {40}
    old = ReproduceSettings(
        trials=2, iterations=50, seconds=None, planners=("mcts",), sizes=(40,), model="oracle"
    )
    assert {r["settings_id"] for r in _records(out)} == {old.identity_hash()}


def test_any_nested_size_of_the_builtin_data(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["reproduce", *TINY, "--sizes", "7", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    table1 = text.split("Table I")[1]
    assert "paper MSE                      -" in table1  # the paper has no 7-point GP
    assert {r["dataset_size"] for r in _records(out)} == {7}
    report = (out / "report.md").read_text()
    assert "| paper | - |" in report and "nan" not in report


def test_extra_sizes_are_nested_subsets_and_leave_the_paper_sets_alone():
    plain = make_paper_datasets(0)
    data, models = fit_paper_models(0, (15, 7))
    assert sorted(models) == [7, 15]
    for n in (40, 20, 10, 5):
        np.testing.assert_array_equal(data.train[n].rows(), plain.train[n].rows())
    np.testing.assert_array_equal(data.test.rows(), plain.test.rows())
    idx = data.train_indices
    assert set(idx[5]) <= set(idx[7]) <= set(idx[10]) <= set(idx[15]) <= set(idx[20])
    with pytest.raises(ValueError, match=r"sizes must be in \[1, 40\]"):
        fit_paper_models(0, (41,))


def test_mixing_takes_any_nested_size_too():
    from uamcts.mixing.data import make_mixing_datasets
    from uamcts.mixing.study import MIXING, mixing_plant_config

    s = ReproduceSettings(task="mixing", planners=("mcts",), sizes=(7,))
    data, models = MIXING.fit(s)
    assert sorted(models) == [7] and len(data.train[7].targets) == 7
    plain = make_mixing_datasets(0, mixing_plant_config(s))
    np.testing.assert_array_equal(data.train[40].targets, plain.train[40].targets)
    assert set(data.train_indices[5]) <= set(data.train_indices[7])


# -------------------------------------------------------------------- settings


def test_settings_sizes_and_sources():
    assert ReproduceSettings().identity_hash() == "decfd4990d38e05f"
    assert ReproduceSettings(sizes=(7, 2, BUILTIN_POURS)).sizes == (7, 2, 40)
    for sizes in ((41,), (1,), (0,)):
        with pytest.raises(ValueError, match=r"sizes must be in \[2, 40\]"):
            ReproduceSettings(sizes=sizes)
    assert ReproduceSettings(model="oracle", sizes=(0,)).sizes == (0,)
    assert ReproduceSettings(model="oracle", sizes=(7,)).sizes == (7,)  # one run, a label
    with pytest.raises(ValueError, match=r"sizes must be one size with model 'oracle'"):
        ReproduceSettings(model="oracle", sizes=(7, 5))
    user = ReproduceSettings(sizes=(3, 60), data_sha256=DIGEST, data_dir="here")
    assert user.identity_hash() != ReproduceSettings(sizes=(3,)).identity_hash()
    assert user.identity_hash() == replace(user, data_dir="elsewhere").identity_hash()
    assert "data_dir" not in user.to_dict() and user.to_dict()["data_sha256"] == DIGEST
    assert ReproduceSettings.from_dict(user.to_dict()) == user
    with pytest.raises(ValueError, match="sizes must be one size with a model file"):
        ReproduceSettings(sizes=(5, 7), model_sha256=DIGEST)
    with pytest.raises(ValueError, match="exclude each other"):
        ReproduceSettings(sizes=(5,), model_sha256=DIGEST, data_sha256=DIGEST)
    with pytest.raises(ValueError, match="data_sha256 must be 64 lowercase hex digits"):
        ReproduceSettings(data_sha256="abc")
    with pytest.raises(ValueError, match="data_dir needs data_sha256"):
        ReproduceSettings(data_dir="here")
    with pytest.raises(ValueError, match="model 'oracle' needs no data"):
        ReproduceSettings(model="oracle", sizes=(5,), data_sha256=DIGEST)


def test_report_command_line_leaves_out_the_widening_of_the_grid():
    s = ReproduceSettings(planners=("mcts",), k_action=3.0)  # an older grid folder's settings
    assert "--k-action" not in command_line(s)
    assert "--k-action 3" in command_line(replace(s, actions="continuous"))


# ------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--data", "{root}/nope"], "--data '{root}/nope' does not exist"),
        (["--data", "{root}/gp_5.json"], "is a file, not a folder"),
        (["--data", "{root}/pours", "--sizes", "10"], "pours' has no train_10.csv (it has"),
        (["--data", "{root}/short"], "train_7.csv holds 5 pours; train_<n>.csv must hold n"),
        (["--data", "{root}/bad"], "--data: {root}/bad/train_5.csv, row 1 (line 2)"),
        (["--data", "{root}/pours", "--task", "mixing"], "--data holds pours of the pouring"),
        (["--data", "{root}/pours", "--model", "{root}/gp_5.json"], "exclude each other"),
        (["--data", "{root}/pours", "--model", "oracle"], "--data does not apply to --model"),
        (["--model", "{root}/nope.json"], "--model '{root}/nope.json' does not exist"),
        (["--model", "{root}"], "is a folder, not a model file"),
        (["--model", "{root}/notamodel.json"], "notamodel.json' is not a model file: not a"),
        (["--model", "{root}/gp_4features.json"], "holds a model of 4 features"),
        (["--model", "{root}/gp_5.json", "--task", "mixing"], "this run's task is 'mixing'"),
        (["--model", "{root}/gp_5.json", "--sizes", "5", "7"], "--sizes must be one size"),
        (["--model", "oracle", "--sizes", "40", "5"], "--sizes must be one size with --model"),
        (["--sizes", "41"], "--sizes must be in [2, 40]"),
        (["--sizes", "1"], "--sizes must be in [2, 40]"),
        (["--k-action", "3"], "--k-action is for --actions continuous"),
        (["--alpha-action", "0.3"], "--alpha-action is for --actions continuous"),
    ],
)
def test_bad_sources_are_one_line(inputs, tmp_path, capsys, argv, words):
    root = str(inputs["root"])
    before = {p: p.read_bytes() for p in inputs["root"].rglob("*") if p.is_file()}
    out = tmp_path / "out"
    argv = [a.format(root=root) for a in argv]
    assert main(["reproduce", *TINY, *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("uamcts: error: "), err
    assert words.format(root=root) in err, err
    assert not out.exists()
    assert {p: p.read_bytes() for p in inputs["root"].rglob("*") if p.is_file()} == before
