"""What the package says: one error style, plain numbers, options named with their range,
the CSV files it reads and writes, what a reproduction says while it sets up and runs
(its workers, its ETA)."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest

import uamcts
from uamcts.cli import main
from uamcts.cli._common import error_line, plain_numbers
from uamcts.experiments.progress import ETA_AFTER, Progress
from uamcts.pouring.data import CSV_LINE_END, DataFormatError, load_csv, make_paper_datasets


def _one_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("uamcts: error: "), err
    assert "Traceback" not in err
    return err


# -- one style -----------------------------------------------------------------------------
def _exit_status(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as stop:  # the option parser's refusals
        return int(stop.code or 0)


@pytest.mark.parametrize(
    "argv",
    [
        ["reproduce", "--trials", "x", "--out", "r"],  # the option parser's refusal
        ["reproduce", "--trials", "0", "--out", "r"],  # a command's refusal
        ["nope"],
    ],
)
def test_every_refusal_has_the_same_style(argv, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert _exit_status(argv) == 2
    _one_line(capsys)
    assert not (tmp_path / "r").exists()


def test_messages_print_plain_numbers():
    assert plain_numbers("got np.float64(nan) and np.int64(3), np.str_('a')") == (
        "got nan and 3, 'a'"
    )
    assert error_line("a\nb  c np.float32(0.5)") == "uamcts: error: a b c 0.5"

    class Line(uamcts.Problem):
        actions = np.array([[1.0], [2.0]])

        def step(self, states, actions):
            return states + actions, np.zeros(len(states))

        def is_terminal(self, states, actions, next_states, k):
            return next_states[:, 0] > 3

        def reward(self, states, actions, next_states, k):
            return np.zeros(len(states))

    planner = uamcts.make_planner("mcts", Line(), iterations=5, seconds=None, rng=0)
    with pytest.raises(ValueError) as err:
        planner.plan([np.float64("nan")])
    assert "found nan at flat index 0" in str(err.value) and "np." not in str(err.value)
    from uamcts._validation import plain
    from uamcts.pouring.plant import PouringPlant

    assert [plain(v) for v in (np.float64("nan"), np.int64(3), 0.5, "a")] == [
        "nan", "3", "0.5", "'a'"
    ]  # fmt: skip
    with pytest.raises(ValueError, match=r"seed must be a non-negative integer, got -1$"):
        PouringPlant(seed=np.int64(-1))


def test_a_nan_reward_says_nan_and_its_rows():
    class NaNReward(uamcts.Problem):
        actions = np.array([[1.0], [2.0], [5.0]])

        def step(self, states, actions):
            return states + actions, np.zeros(len(states))

        def is_terminal(self, states, actions, next_states, k):
            return next_states[:, 0] >= 4

        def reward(self, states, actions, next_states, k):
            return np.where(actions[:, 0] == 5.0, np.nan, 0.0)

    planner = uamcts.make_planner("mcts", NaNReward(), iterations=5, seconds=None, rng=0)
    with pytest.raises(uamcts.ModelOutputError) as err:
        planner.plan([0.0])
    text = str(err.value)
    assert text.startswith("problem.reward returned a non-finite reward: NaN at row"), text
    assert "shape" not in text


# -- options named with their range ------------------------------------------------------------
def test_sweep_budgets_name_the_option_and_its_range(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    for bad, shown in (("nan", "nan"), ("inf", "inf"), ("4000", "4000.0")):
        assert main(["sweep", "--budgets", "0.1", bad, "--out", "s"]) == 2
        err = _one_line(capsys)
        assert f"--budgets must be a finite number in (0, 3600], got {shown}" in err or (
            f"--budgets must be in (0, 3600], got {shown}" in err
        ), err
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--roi", "-5,0,10,10"], "--roi[0] (x) must be an integer >= 0, got -5"),
        (["--roi", "0,0,-1,10"], "--roi[2] (w) must be an integer >= 1, got -1"),
        (["--hsv-low", "-1,0,0"], "--hsv-low[0] (hue) must be an integer in [0, 179], got -1"),
    ],
)
def test_a_negative_roi_reaches_its_check(argv, words, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    given = {"--roi": "0,0,10,10", "--hsv-low": "0,0,0", "--hsv-high": "10,255,255"}
    given.update(dict(zip(argv[::2], argv[1::2], strict=True)))
    line = ["perceive", "nope.png", "--ar-full", "1"] + [x for kv in given.items() for x in kv]
    assert main(line) == 2
    assert words in _one_line(capsys)


def test_a_plain_negative_number_is_still_read_by_argparse(capsys):
    assert main(["demo", "--iterations", "-5"]) == 2
    assert "--iterations must be an integer in [1, " in _one_line(capsys)


# -- CSV files ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def pours() -> object:
    return make_paper_datasets(0, sizes=(5,), n_test=3)


def test_a_binary_csv_is_named_with_its_line(tmp_path, pours, capsys):
    from uamcts.pouring.model_fit import save_datasets

    save_datasets(pours, tmp_path)
    bad = tmp_path / "train_5.csv"
    bad.write_bytes(b"level_before_pct,alpha_rad,duration_s,level_after_pct\r\n\x89PNG\x00\xff")
    with pytest.raises(DataFormatError) as err:
        load_csv(bad)
    assert str(err.value).startswith(f"{bad}, line 2: not UTF-8 text (byte 0x89"), err.value
    before = bad.read_bytes()
    assert main(["calibrate", "--models", "gp", "--sizes", "5", "--data", str(tmp_path)]) == 2
    assert f"{bad}, line 2: not UTF-8 text" in _one_line(capsys)
    assert bad.read_bytes() == before


def test_a_csv_with_a_byte_order_mark_reads_as_without(tmp_path, pours):
    from uamcts.pouring.data import write_csv

    plain = write_csv(pours.train[5], tmp_path / "plain.csv")
    marked = tmp_path / "marked.csv"
    marked.write_bytes(b"\xef\xbb\xbf" + plain.read_bytes().replace(b"\r\n", b"\n"))
    assert load_csv(marked).rows().tolist() == load_csv(plain).rows().tolist()


def test_every_csv_the_package_writes_has_one_line_ending(tmp_path, capsys):
    # The reproduction's data (pouring and mixing), its summary, table1's data: CRLF lines.
    out = tmp_path / "run"
    assert main(["reproduce", "--trials", "1", "--iterations", "20", "--planners", "mcts",
                 "--sizes", "5", "--quiet", "--out", str(out)]) == 0  # fmt: skip
    mixing = tmp_path / "mixing"
    from uamcts.mixing.data import make_mixing_datasets
    from uamcts.mixing.study import MixingStudy

    MixingStudy().save_datasets(make_mixing_datasets(0, sizes=(5,), n_test=3), mixing)
    assert main(["table1", "--out", str(tmp_path / "t1")]) == 0
    capsys.readouterr()
    files = sorted(tmp_path.rglob("*.csv"))
    assert {f.parent.name for f in files} == {"data", "run", "mixing", "t1"}
    for f in files:
        raw = f.read_bytes()
        assert raw.endswith(CSV_LINE_END.encode()), f
        assert raw.count(b"\n") == raw.count(b"\r\n") > 1, f


# -- what a reproduction says ------------------------------------------------------------------
class _StartsLocalRay:
    """Runs in this process, as a backend that starts a local Ray would say it does."""

    starts_local_ray = True

    def capacity(self) -> tuple[int, str]:
        return 4, "this machine's 4 cores"

    def describe(self, jobs: int) -> str:
        return f"{jobs} Ray task at a time on a local Ray on this machine's 4 cores"

    def execute(self, tasks, fn, n_jobs):
        for task in tasks:
            yield fn(*task)


def test_a_reproduction_says_what_it_sets_up_and_on_what(tmp_path):
    from uamcts.experiments.reproduce import ReproduceSettings, run_reproduction

    said: list[str] = []
    settings = ReproduceSettings(trials=1, seconds=None, iterations=20, planners=("mcts",),
                                 sizes=(5,))  # fmt: skip
    outcome = run_reproduction(
        settings, tmp_path / "r", progress=True, on_message=said.append, backend=_StartsLocalRay()
    )
    assert said[0] == "fitting the gp models (5 points; Table I)"
    assert said[1] == (
        "starting a local Ray for this run (no --address): 1 Ray task at a time on a local "
        "Ray on this machine's 4 cores"
    )
    assert outcome.workers == "1 Ray task at a time on a local Ray on this machine's 4 cores"
    said.clear()
    again = run_reproduction(settings, tmp_path / "r", progress=True, on_message=said.append)
    assert again.workers == "1 worker process (--jobs 1)" and again.ran == 0
    assert not any("starting" in m or "running" in m for m in said)  # nothing to run


def test_a_local_ray_describes_its_parallelism_without_starting():
    ray_backend = pytest.importorskip("uamcts.experiments.ray_backend")
    if not ray_backend.ray_available():
        pytest.skip("Ray is not installed")
    backend = ray_backend.RayBackend(num_cpus=3)
    assert backend.capacity() == (3, "this machine's 3 cores")
    assert backend.starts_local_ray
    assert backend.describe(1) == (
        "1 Ray task at a time on a local Ray on this machine's 3 cores (--jobs -1: one per CPU)"
    )
    assert backend.describe(3) == "3 Ray tasks at a time on a local Ray on this machine's 3 cores"
    cluster = ray_backend.RayBackend(address="127.0.0.1:1")
    assert cluster.describe(2).startswith("2 Ray tasks at a time on the Ray cluster at 127.0.0.1:1")


class _Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_the_eta_leaves_out_the_start_of_the_run():
    # 20 episodes of 1 s each on one worker, after 25 s of fitting and starting workers.
    clock = _Clock()
    bar = Progress(20, stream=io.StringIO(), clock=clock)
    clock.t = 25.0
    bar.update(1, cost=1.0)
    for _ in range(ETA_AFTER):
        clock.t += 1.0
        bar.update(1, cost=1.0)
    left = 20 - 1 - ETA_AFTER
    assert bar.eta() == pytest.approx(left * 1.0)
    # counting the start in, it would have said about 5 times as long
    assert bar.eta() < 0.5 * left * clock.t / (1 + ETA_AFTER)


def test_the_eta_weighs_the_episodes_left_by_their_planners_cost():
    # Two planners, a slow one (10 s an episode) and a fast one (1 s), on two workers;
    # the fast ones came back first, and four slow ones and one fast one are left.
    clock = _Clock()
    pending = ["slow"] * 5 + ["fast"] * 5
    bar = Progress(10, stream=io.StringIO(), pending=pending, clock=clock)
    clock.t = 20.0
    for key, cost, t in [("fast", 1.0, 20.0), ("fast", 1.0, 20.5), ("fast", 1.0, 21.0),
                         ("fast", 1.0, 21.5), ("slow", 10.0, 25.0)]:  # fmt: skip
        clock.t = t
        bar.update(1, key=key, cost=cost)
    # throughput: 13 worker-seconds in 5 s; left: 4 slow (40) and 1 fast (1)
    assert bar.eta() == pytest.approx((4 * 10.0 + 1.0) / (13.0 / 5.0))


def test_the_progress_line_keeps_estimating_until_a_few_episodes_are_back():
    clock = _Clock()
    stream = io.StringIO()
    bar = Progress(50, stream=stream, clock=clock)
    clock.t = 30.0
    bar.update(1, cost=2.0)  # the first: nothing to measure a rate by yet
    assert bar.eta() is None and "ETA estimating" in stream.getvalue()


def test_bench_json_and_records_are_unchanged_by_the_plugin_record(tmp_path):
    # A run without plugins writes no plugins.json (the folder's files are as before).
    from uamcts.plugins import PLUGINS_FILE, record_plugins, recorded_plugins

    record_plugins(tmp_path, [])
    assert not (tmp_path / PLUGINS_FILE).exists() and recorded_plugins(tmp_path) == ()
    record_plugins(tmp_path, ["a_plugin", "a_plugin", "b"])
    assert json.loads((tmp_path / PLUGINS_FILE).read_text()) == {"plugins": ["a_plugin", "b"]}
    assert recorded_plugins(tmp_path) == ("a_plugin", "b")
    (tmp_path / PLUGINS_FILE).write_text("[1]")
    assert recorded_plugins(tmp_path) == ()


def test_a_folder_of_an_unloaded_plugin_says_what_to_load(tmp_path, monkeypatch, capsys):
    from uamcts.experiments.settings import ReproduceSettings
    from uamcts.plugins import record_plugins

    monkeypatch.chdir(tmp_path)
    folder = Path("run")
    folder.mkdir()
    doc = ReproduceSettings(iterations=20, seconds=None).to_dict()
    doc.update(planners=["ua-select-only"], model="toy-knn")
    (folder / "settings.json").write_text(json.dumps(doc))
    record_plugins(folder, ["toy_uamcts_plugin"])
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    # the option parser refuses the planner's name; the folder says where it came from
    with pytest.raises(SystemExit):
        main(["reproduce", "--planners", "ua-select-only", "--iterations", "20", "--out", "run"])
    err = _one_line(capsys)
    assert "invalid choice: 'ua-select-only'" in err
    assert "'run' was made with planner 'ua-select-only' and model 'toy-knn'" in err
    assert "resume with --plugin toy_uamcts_plugin" in err
    # the same without naming them: the settings differ, and the folder says why
    assert main(["reproduce", "--iterations", "20", "--out", "run"]) == 2
    assert "resume with --plugin toy_uamcts_plugin" in _one_line(capsys)
    (folder / "plugins.json").unlink()
    assert main(["reproduce", "--iterations", "20", "--out", "run"]) == 2
    assert "with --plugin MODULE" in _one_line(capsys)
    del before["plugins.json"]
    assert {p.name: p.read_bytes() for p in folder.iterdir() if p.name != "writer.lock"} == before
