"""The command line, run as a user would."""

import json

import pytest

from uamcts.cli import main


def test_demo_prints_decisions(capsys):
    assert main(["demo", "--iterations", "300"]) == 0
    out = capsys.readouterr().out
    lines = {line.split()[0]: line.split() for line in out.splitlines() if line.strip()}
    assert lines["mcts"][1] == "+10"
    assert lines["ua-mcts-1"][1] == "+5" and lines["mcts-inflated"][1] == "+5"
    assert "root N=300" in out


def test_bad_parameter_is_a_clean_error(capsys):
    assert main(["reproduce", "--trials", "0", "--out", "unused"]) == 2
    assert "--trials must be an integer in [1, 100000], got 0" in capsys.readouterr().err


def test_table1_prints_beside_paper(capsys, tmp_path):
    assert main(["table1", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "paper MSE" in out and "18.6" in out and "33.4" in out
    assert (tmp_path / "train_40.csv").exists() and (tmp_path / "gp_5.json").exists()
    # The written data can be read back as a user's own data folder.
    assert main(["table1", "--data", str(tmp_path)]) == 0
    again = capsys.readouterr().out
    row = [line for line in out.splitlines() if line.startswith("uamcts MSE")]
    row2 = [line for line in again.splitlines() if line.startswith("uamcts MSE")]
    assert row == row2


def test_perceive_on_rendered_images(capsys, tmp_path):
    pytest.importorskip("cv2")
    assert main(["camera", "--examples", str(tmp_path)]) == 0
    capsys.readouterr()
    params = {}
    for line in (tmp_path / "params.txt").read_text().splitlines():
        if "=" in line and not line.startswith("#"):
            k, v = (x.strip() for x in line.split("=", 1))
            params[k] = v
    args = [
        "perceive",
        str(tmp_path / "level_065.0.png"),
        "--roi", params["roi"], "--hsv-low", params["hsv_low"], "--hsv-high", params["hsv_high"],
        "--full", str(tmp_path / "full.png"), "--ar-empty", params["ar_empty"],
        "--panel", str(tmp_path / "panel.png"),
    ]  # fmt: skip
    assert main(args) == 0
    out = capsys.readouterr().out
    level = float(out.split()[1])
    assert abs(level - 65.0) < 1.0
    assert (tmp_path / "panel.png").stat().st_size > 1000


def test_reproduce_and_analyze(capsys, tmp_path):
    out = tmp_path / "run"
    args = ["reproduce", "--trials", "1", "--iterations", "30", "--sizes", "5",
            "--planners", "mcts", "--out", str(out), "--quiet"]  # fmt: skip
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "Table II" in text and "ran 1 episodes" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["settings"]["iterations"] == 30 and summary["settings"]["seconds"] is None
    assert main(["analyze", str(out)]) == 0
    assert "corr(sqrt MDE, |err|)" in capsys.readouterr().out
    assert main(["analyze", "--compare", str(out), str(out)]) == 0
    assert "cells: success rate" in capsys.readouterr().out
