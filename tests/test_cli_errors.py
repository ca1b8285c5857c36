"""The command line with bad input: one line on stderr naming the problem, exit status 2,
never a traceback; and ``--help`` of every command."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from uamcts.cli import COMMANDS, main


@pytest.fixture
def place(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("x")
    (tmp_path / "empty").mkdir()
    listed = tmp_path / "listed"
    listed.mkdir()
    (listed / "settings.json").write_text("[1, 2]")
    norec = tmp_path / "norec"
    norec.mkdir()
    (norec / "settings.json").write_text("{}")
    (norec / "results.jsonl").write_text(json.dumps({"planner": "mcts", "trial": 0}) + "\n")
    sweep = tmp_path / "sweep" / "seconds_0.5"
    sweep.mkdir(parents=True)
    (sweep / "settings.json").write_text("{}")
    return tmp_path


CASES = [
    (
        ["reproduce", "--sizes", "41", "--iterations", "5", "--out", "r"],
        "--sizes must be in [2, 40]",
    ),
    (["sweep", "--sizes", "41", "--out", "s"], "--sizes must be in [2, 40]"),
    (["bench", "--sizes", "7"], "--sizes must be among"),
    (["reproduce", "--out", "afile", "--iterations", "5"], "--out 'afile' is a file"),
    (["sweep", "--out", "afile"], "--out 'afile' is a file"),
    (["table1", "--out", "afile"], "--out 'afile' is a file"),
    (["camera", "--examples", "afile"], "--examples 'afile' is a file"),
    (["bench", "--out", "/no/such/dir/b.json"], "does not exist"),
    (["analyze", "nope"], "nope does not exist"),
    (["analyze", "empty"], "not a reproduction folder"),
    (["analyze", "afile"], "is a file, not a reproduction folder"),
    (["analyze", "sweep"], "holds reproduction folders, not one"),
    (["analyze", "listed"], "must hold a JSON object"),
    (["analyze", "norec"], "line 1: lacks settings_id, dataset_size, success"),
    (["reproduce", "--out", "listed", "--iterations", "5"], "listed"),
    (["table1", "--data", "nope"], "does not exist"),
    (["table1", "--data", "afile"], "is a file, not a folder"),
    (["table1", "--data", "empty"], "has no train_40.csv"),
    (["table1", "--pour-std", "5"], "--pour-std must be in [0, 0.3]"),
    (["table1", "--seeds", "0"], "--seeds must be an integer >= 1"),
    (
        [
            "perceive",
            "nope.png",
            "--roi",
            "1,2,3,4",
            "--hsv-low",
            "1,2,3",
            "--hsv-high",
            "4,5,6",
            "--ar-full",
            "0.5",
        ],
        "IMAGE 'nope.png' does not exist",
    ),
    (
        [
            "perceive",
            "afile",
            "--roi",
            "1,2,3,4",
            "--hsv-low",
            "1,2,3",
            "--hsv-high",
            "4,5,6",
            "--full",
            "nope.png",
        ],
        "--full 'nope.png' does not exist",
    ),
    (
        [
            "perceive",
            "afile",
            "--roi",
            "1,2,3,4",
            "--hsv-low",
            "1,2,3",
            "--hsv-high",
            "4,5,6",
            "--ar-full",
            "0.5",
            "--panel",
            "empty",
        ],
        "--panel 'empty' is a folder",
    ),
    (["reproduce", "--jobs", "0", "--iterations", "5", "--out", "j"], "-1 (all cores)"),
    (["reproduce", "--trials", "99999999999", "--out", "t"], "--trials must be an integer in"),
    (["demo", "--iterations", "100000000000000000000000"], "--iterations must be an integer in"),
    (["reproduce", "--seconds", "0", "--out", "z"], "--seconds must be"),
    (["ros-episode", "--seconds", "0"], "seconds"),
    (
        ["reproduce", "--model", "gp-ensemble", "--sizes", "5", "--iterations", "5", "--out", "r"],
        "needs at least 10 rows of data; sizes 5 are too small",
    ),
    (
        ["reproduce", "--actions", "continuous", "--k-action", "0", "--out", "r"],
        "--k-action must be in (0, 10000], got 0.0",
    ),
    (
        ["reproduce", "--actions", "continuous", "--alpha-action", "1", "--out", "r"],
        "--alpha-action must be in (0, 1)",
    ),
    (
        ["reproduce", "--actions", "continuous", "--model", "oracle", "--out", "r"],
        "--model 'oracle' predicts grid actions only",
    ),
    (
        ["reproduce", "--actions", "continuous", "--mde-rho", "0.5", "--out", "r"],
        "it cannot run with continuous actions",
    ),
    (["bench", "--actions", "continuous", "--iterations", "0"], "--iterations must be"),
    (["bench", "--task", "mixing", "--naive"], "--naive is for the pouring task only"),
    (["bench", "--task", "mixing", "--mcts-package"], "--mcts-package is for the pouring task"),
    (
        ["bench", "--task", "mixing", "--actions", "continuous"],
        "--actions must be 'grid' with task 'mixing'",
    ),
    (["bench", "--task", "mixing", "--models", "all"], "--models must be 'gp' alone"),
]


@pytest.mark.parametrize(("argv", "words"), CASES, ids=lambda a: " ".join(a)[:60])
def test_bad_input_is_one_line_and_exit_2(place, capsys, argv, words):
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith("uamcts: error: "), err
    assert words in err, err
    assert "Traceback" not in err
    # Nothing was written where a check refused the input.
    assert not any((place / d).exists() for d in ("r", "s", "j", "t", "z"))


def test_settings_json_list_is_refused_before_anything_is_written(place, capsys):
    before = (place / "listed" / "settings.json").read_bytes()
    assert main(["reproduce", "--out", "listed", "--iterations", "5"]) == 2
    # Only the (empty) lock file of the one-writer rule appears; settings.json is intact.
    assert sorted(p.name for p in (place / "listed").iterdir()) == ["settings.json", "writer.lock"]
    assert (place / "listed" / "writer.lock").read_text() == ""
    assert (place / "listed" / "settings.json").read_bytes() == before


@pytest.mark.parametrize("command", [c.replace("_", "-") for c in COMMANDS])
def test_help_of_every_command(command, capsys):
    with pytest.raises(SystemExit) as stop:
        main([command, "--help"])
    assert stop.value.code == 0
    text = capsys.readouterr().out
    assert f"usage: uamcts {command}" in text and "options:" in text


def test_every_option_has_help_and_every_command_a_description():
    from uamcts.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    assert all(c.help for c in sub._choices_actions)
    for name, command in sub.choices.items():
        assert command.description, name
        missing = [a.dest for a in command._actions if a.option_strings and not a.help]
        assert not missing, (name, missing)


def test_version():
    r = subprocess.run(
        [sys.executable, "-m", "uamcts", "--version"], capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 0 and r.stdout.startswith("uamcts ")


def test_first_eta_waits_for_a_few_episodes():
    import io

    from uamcts.experiments.progress import ETA_AFTER, Progress

    stream = io.StringIO()
    bar = Progress(100, stream=stream)
    bar.update(1)  # a non-terminal stream prints the first update
    assert "ETA estimating" in stream.getvalue()
    for _ in range(ETA_AFTER):
        bar._last_print = -1e9
        bar.update(1)
    assert "ETA estimating" not in stream.getvalue().splitlines()[-1]


def test_sigterm_interrupts_a_reproduction_cleanly(tmp_path):
    import signal
    import time

    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "uamcts", "reproduce", "--trials", "30", "--iterations", "2000",
         "--sizes", "5", "--jobs", "2", "--out", str(out)],
        stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    deadline = time.monotonic() + 120
    results = out / "results.jsonl"
    while time.monotonic() < deadline:
        if results.exists() and results.read_text().count("\n") >= 2:
            break
        time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "interrupted:" in err and "episodes recorded" in err
    lines = results.read_text().splitlines()
    assert lines and all(json.loads(x)["trial"] >= 0 for x in lines)
    # Its worker processes went with it.
    time.sleep(1.0)
    ps = subprocess.run(["ps", "-eo", "ppid,pid,args"], capture_output=True, text=True).stdout
    assert str(proc.pid) not in {line.split()[0] for line in ps.splitlines()[1:] if line.split()}


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write into a read-only folder")
def test_read_only_output_folder(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        assert main(["table1", "--out", str(ro / "x")]) == 2
        assert "not writable" in capsys.readouterr().err
    finally:
        ro.chmod(0o700)


def test_print_env_values_are_quoted(tmp_path, monkeypatch, capsys):
    # The printed lines are eval'ed by users: a path must stay a path.
    odd = tmp_path / "odd$(touch PWNED)dir"
    odd.mkdir()
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("UAMCTS_PYTHON", str(odd / "python"))
    assert main(["ros-episode", "--print-env"]) == 0
    text = capsys.readouterr().out
    subprocess.run(["bash", "-c", text + "\ntrue"], check=True, cwd=tmp_path, timeout=30)
    assert not (tmp_path / "PWNED").exists()


def test_plain_path_helpers_name_the_option():
    from uamcts.cli._common import UsageError, check_input_file, check_output_file

    with pytest.raises(UsageError, match=r"--x 'nope' does not exist"):
        check_input_file("nope", "--x")
    with pytest.raises(UsageError, match=r"the folder '/no/dir' does not exist"):
        check_output_file("/no/dir/f", "--y")


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["reproduce", "--plant", "nope"], "argument --plant: invalid choice: 'nope'"),
        (["reproduce", "--model", "nope"], "argument --model: invalid choice: 'nope'"),
        (["reproduce", "--trials", "x"], "argument --trials: invalid int value: 'x'"),
        (["knob", "--plants", "nope"], "argument --plants: invalid choice"),
        (["nope"], "invalid choice: 'nope'"),
    ],
)
def test_usage_errors_are_one_line_too(capsys, argv, words):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    err = capsys.readouterr().err
    assert exc.value.code == 2
    assert err.count("\n") == 1 and words in err and "--help" in err, err
