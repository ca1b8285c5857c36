"""Integration tests on a real ROS 1 master (Debian's ros-core and rospy).

A roscore runs on 127.0.0.1 with a free port and its own ROS_HOME; every process the tests
start carries a marker in its environment and is ended by its id at the end (roslaunch's
nodes too, should roslaunch fail to stop them). The tests run full episodes through the
launch file and the ``uamcts ros-episode`` command, kill and restart nodes mid-episode, make
the camera fail, and feed the planner, perception and robot nodes with bad input through a
probe node (``tests/ros_probe.py``).

Without ROS, or without OpenCV (the simulated camera and the perception node need it), they
skip, saying why and how to install it; with ``CI=true`` they fail instead.
"""

from __future__ import annotations

import contextlib
import json
import os
import queue
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
import uuid
import xmlrpc.client
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from uamcts.ros.runtime import ENABLE_HINT, launch_dir, launch_file

HERE = Path(__file__).resolve().parent
PROBE = HERE / "ros_probe.py"
IN_CI = os.environ.get("CI") == "true"
CALLER = "/uamcts_tests"


# -- availability ------------------------------------------------------------------------------
def _ros_problem() -> str | None:
    for exe in ("roscore", "roslaunch"):
        if shutil.which(exe) is None:
            return f"{exe} is not installed"
    code = "from uamcts.ros.runtime import import_ros; import_ros()"
    r = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False
    )
    if r.returncode != 0:
        lines = r.stderr.strip().splitlines()
        return f"rospy cannot be imported ({lines[-1] if lines else 'unknown error'})"
    return None


def _opencv_problem() -> str | None:
    """Why the simulated camera and the perception node cannot run here, if they cannot:
    without OpenCV no node publishes a level, and every episode would only time out."""
    r = subprocess.run(
        [sys.executable, "-c", "import cv2"], capture_output=True, text=True, timeout=60
    )
    if r.returncode != 0:
        lines = r.stderr.strip().splitlines()
        return (
            f"OpenCV (cv2) cannot be imported ({lines[-1] if lines else 'unknown error'}): "
            "the simulated camera and the perception node need it (pip install uamcts[camera])"
        )
    return None


@pytest.fixture(scope="module")
def ros_ready() -> None:
    problem = _ros_problem()
    if problem is not None:
        msg = f"ROS 1 is not available: {problem}.\n{ENABLE_HINT}"
        if IN_CI:
            pytest.fail(f"{msg}\nCI=true: the ROS tests must run (.ci/run installs ROS)")
        pytest.skip(msg)
    problem = _opencv_problem()
    if problem is not None:
        if IN_CI:
            pytest.fail(f"{problem}\nCI=true: the ROS tests must run (the dev extra has it)")
        pytest.skip(problem)


# -- processes ---------------------------------------------------------------------------------
def _pids_with_marker(marker: str) -> list[int]:
    """Processes whose environment carries ``UAMCTS_TEST_RUN=marker``: the ones we started."""
    needle = f"UAMCTS_TEST_RUN={marker}".encode()
    out = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit() or int(entry) == os.getpid():
            continue
        try:
            env = Path(f"/proc/{entry}/environ").read_bytes()
        except OSError:
            continue
        if needle in env.split(b"\0"):
            out.append(int(entry))
    return out


class Processes:
    """Starts processes with the test environment; :meth:`close` ends every one of them."""

    def __init__(self, env: dict[str, str], logs: Path) -> None:
        self.env = env
        self.logs = logs
        self.procs: list[subprocess.Popen[Any]] = []
        self._files: list[Any] = []

    def start(self, name: str, cmd: list[str], **kw: Any) -> subprocess.Popen[Any]:
        if "stdout" not in kw:
            fh = open(self.logs / f"{name}.log", "wb")  # noqa: SIM115
            self._files.append(fh)
            kw.update(stdout=fh, stderr=subprocess.STDOUT)
        p = subprocess.Popen(
            cmd, env=self.env, stdin=subprocess.DEVNULL, start_new_session=True, **kw
        )
        self.procs.append(p)
        return p

    @staticmethod
    def stop(p: subprocess.Popen[Any], timeout: float = 15.0) -> None:
        if p.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                p.send_signal(signal.SIGINT)
            try:
                p.wait(timeout)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(5)

    def close(self) -> None:
        for p in reversed(self.procs):
            self.stop(p)
        marker = self.env["UAMCTS_TEST_RUN"]
        for _ in range(3):
            left = _pids_with_marker(marker)
            if not left:
                break
            for pid in left:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)
            time.sleep(0.2)
        for fh in self._files:
            fh.close()


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Master:
    """The test's roscore, reached through the master's XML-RPC API."""

    def __init__(self, uri: str, procs: Processes, home: Path) -> None:
        self.uri = uri
        self.procs = procs
        self.env = procs.env
        self.home = home
        self.api = xmlrpc.client.ServerProxy(uri)

    def online(self) -> bool:
        try:
            code, _, _ = self.api.getSystemState(CALLER)
        except OSError:
            return False
        return code == 1

    def set_param(self, name: str, value: Any) -> None:
        code, msg, _ = self.api.setParam(CALLER, name, value)
        assert code == 1, msg

    def node_pid(self, name: str) -> int | None:
        try:
            code, _, uri = self.api.lookupNode(CALLER, name)
            if code != 1:
                return None
            code, _, pid = xmlrpc.client.ServerProxy(uri).getPid(CALLER)
        except OSError:
            return None
        return int(pid) if code == 1 else None

    def wait_nodes(self, names: list[str], timeout: float, avoid: dict[str, int] | None = None):
        """Wait until every node answers (with a pid other than ``avoid[name]``)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            pids = {n: self.node_pid(n) for n in names}
            if all(p is not None and (avoid or {}).get(n) != p for n, p in pids.items()):
                return pids
            time.sleep(0.2)
        raise AssertionError(f"nodes not up within {timeout} s: {pids}")


@pytest.fixture(scope="module")
def master(ros_ready: None, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Master]:
    home = tmp_path_factory.mktemp("ros_home")
    port = _free_port()
    uri = f"http://127.0.0.1:{port}"
    env = dict(os.environ)
    env.pop("ROS_HOSTNAME", None)
    env.update(
        ROS_MASTER_URI=uri,
        ROS_IP="127.0.0.1",
        ROS_HOME=str(home),
        ROS_LOG_DIR=str(home / "log"),
        ROS_PACKAGE_PATH=str(launch_dir()),
        UAMCTS_PYTHON=sys.executable,
        UAMCTS_TEST_RUN=uuid.uuid4().hex,
        PYTHONUNBUFFERED="1",
    )
    procs = Processes(env, home)
    m = Master(uri, procs, home)
    try:
        core = procs.start("roscore", ["roscore", "-p", str(port)])
        deadline = time.monotonic() + 30.0
        while not m.online():
            assert core.poll() is None, (home / "roscore.log").read_text()
            assert time.monotonic() < deadline, "roscore did not come up in 30 s"
            time.sleep(0.1)
        yield m
    finally:
        procs.close()


@pytest.fixture(scope="module")
def model_file(tmp_path_factory: pytest.TempPathFactory) -> str:
    """A GP fitted on 40 simulated pours (no optimizer restarts, to be quick)."""
    import warnings

    from uamcts.models.gp import GPModel
    from uamcts.pouring.data import make_paper_datasets

    data = make_paper_datasets(0, sizes=(40,), n_test=1).train[40]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gp = GPModel(n_restarts_optimizer=0).fit(data.features(), data.targets())
    path = tmp_path_factory.mktemp("model") / "gp40.json"
    gp.save(path)
    return str(path)


LOOP_NODES = ["/uamcts/sim_robot", "/uamcts/perception", "/uamcts/planner"]


@pytest.fixture(scope="module")
def loop(master: Master, model_file: str) -> Master:
    """sim_loop.launch in /uamcts, fast: pours at 2 % of real time, 10 images/s, 200
    iterations per decision, nodes respawned when they die."""
    master.procs.start(
        "sim_loop",
        [
            "roslaunch",
            "--no-summary",
            "--sigint-timeout=5",
            "--sigterm-timeout=2",
            str(launch_file()),
            f"model_file:={model_file}",
            "iterations:=200",
            "time_scale:=0.02",
            "camera_rate:=10",
            f"state_file:={master.home / 'sim_robot.json'}",
            "respawn:=true",
            "respawn_delay:=0.3",
            "command_timeout:=10",
        ],
    )
    master.wait_nodes(LOOP_NODES, 60.0)
    return master


def _episode(master: Master, *args: str, timeout: float = 90.0) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "uamcts.cli", "ros-episode", "--startup-timeout", "60", *args]
    return subprocess.run(
        cmd, env=master.env, capture_output=True, text=True, timeout=timeout, check=False
    )


class LiveEpisode:
    """``ros-episode --json`` running in the background; its progress lines are read as they
    come."""

    def __init__(self, master: Master, *args: str) -> None:
        self.master = master
        self.proc = master.procs.start(
            "episode",
            [sys.executable, "-m", "uamcts.cli", "ros-episode", "--json", *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        self.lines: list[str] = []
        self._q: queue.Queue[str] = queue.Queue()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            self._q.put(line.rstrip("\n"))

    def _drain(self) -> None:
        while True:
            try:
                self.lines.append(self._q.get_nowait())
            except queue.Empty:
                return

    def wait_line(self, text: str, timeout: float, start: int = 0) -> int:
        """Index of the first progress line from ``start`` on containing ``text``."""
        deadline = time.monotonic() + timeout
        while True:
            self._drain()
            for i in range(start, len(self.lines)):
                if text in self.lines[i]:
                    return i
            if time.monotonic() > deadline or (self.proc.poll() is not None and self._q.empty()):
                self._drain()
                raise AssertionError(f"no line with {text!r} in:\n" + "\n".join(self.lines))
            time.sleep(0.02)

    def result(self, timeout: float) -> dict[str, Any]:
        self.proc.wait(timeout)
        self._reader.join(5.0)
        assert self.proc.stdout is not None
        out = self.proc.stdout.read()
        self._drain()
        assert self.proc.returncode in (0, 1), "\n".join(self.lines) + out
        return json.loads(out.strip().splitlines()[-1])


def _check_record(rec: dict[str, Any], *, limits=((1.5, 2.25), (0.1, 1.5))) -> dict[str, Any]:
    """What every finished episode must satisfy; returns the result."""
    r = rec["result"]
    assert rec["outcome"] in ("success", "missed"), rec
    assert r["n_actions"] >= 1
    # the loop stops exactly when the measured level reaches the goal (or at the limit)
    assert r["final_measured_level"] >= r["x_ref"] - r["tolerance"] or r["hit_action_limit"]
    # the camera measures the true level to within a few % (paper: about 1 %)
    assert abs(r["final_true_level"] - r["final_measured_level"]) < 4.0
    assert rec["outcome"] == (
        "success" if abs(r["final_true_level"] - r["x_ref"]) <= r["tolerance"] else "missed"
    )
    for alpha, d in rec["commands"]:
        assert limits[0][0] <= alpha <= limits[0][1] and limits[1][0] <= d <= limits[1][1]
    trues = [s["true_level"] for s in r["steps"]]
    assert trues == sorted(trues) and trues[-1] == pytest.approx(r["final_true_level"])
    msgs = rec["messages"]
    assert msgs["pour_command"] >= r["n_actions"]
    assert msgs["level"] > r["n_actions"] and msgs["camera/image_raw"] > r["n_actions"]
    assert msgs["pour_status"] >= 2 * r["n_actions"]  # ACTIVE and SUCCEEDED per pour
    assert msgs["diagnostics"] > 0 and msgs["robot_state"] > 0
    return r


# -- tests -------------------------------------------------------------------------------------
def test_without_opencv_the_ros_tests_say_why(tmp_path: Path, monkeypatch) -> None:
    # (needs no ROS) a cv2 that cannot be imported, first on the path of the child Python
    (tmp_path / "cv2.py").write_text("raise ImportError('libGL.so.1: cannot open')\n")
    monkeypatch.setenv(
        "PYTHONPATH", os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")])
    )
    problem = _opencv_problem()
    assert problem is not None and "OpenCV (cv2) cannot be imported" in problem
    assert "libGL.so.1" in problem and "pip install uamcts[camera]" in problem


def test_episode_command_launches_the_loop_and_prints_the_result(
    master: Master, model_file: str
) -> None:
    out = _episode(
        master,
        "--launch",
        "--ns", "/launched",
        "--target", "35", "--tolerance", "5", "--seed", "2",
        "--model-file", model_file, "--iterations", "200",
        "--time-scale", "0.02",
        "--launch-arg", "camera_rate:=10",
        "--launch-arg", "state_file:=",
        "--launch-log", str(master.home / "launched.log"),
    )  # fmt: skip
    assert out.returncode in (0, 1), out.stdout + out.stderr
    lines = out.stdout.splitlines()
    assert lines[0] == "episode 1: target 35.00 % (tolerance 5)", lines
    assert any(line.startswith("  pour 1: from level 0.00 %") for line in lines)
    assert any("planner: goal reached" in line for line in lines)
    result = next(line for line in lines if line.startswith("result: "))
    assert result.startswith("result: success: " if out.returncode == 0 else "result: missed: ")
    messages = next(line for line in lines if line.startswith("messages: "))
    assert "/launched/planner" in messages and "/launched/sim_robot" in messages
    assert "/launched/perception" in messages and "camera/image_raw" in messages
    # the launched nodes are gone again
    assert master.node_pid("/launched/planner") is None


def test_a_launched_node_that_cannot_start_stops_the_command_at_once(
    master: Master, tmp_path: Path
) -> None:
    broken = tmp_path / "broken.json"
    broken.write_text("not a model\n")
    t0 = time.monotonic()
    out = _episode(
        master, "--launch", "--ns", "/broken", "--model-file", str(broken),
        "--startup-timeout", "120", "--launch-log", str(tmp_path / "launch.log"),
        timeout=150.0,
    )  # fmt: skip
    took = time.monotonic() - t0
    assert out.returncode == 2, out.stdout + out.stderr
    assert out.stderr.count("\n") == 1, out.stderr
    assert out.stderr.startswith("uamcts: error: --launch: the node /broken/planner stopped")
    assert "cannot load the model" in out.stderr and str(broken) in out.stderr
    assert took < 110.0  # not the start-up timeout: the node's own error, when it came
    assert master.node_pid("/broken/sim_robot") is None  # the launched nodes are gone


def test_full_episode_through_the_nodes(loop: Master) -> None:
    out = _episode(loop, "--target", "60", "--seed", "1", "--json")
    assert out.returncode in (0, 1), out.stdout + out.stderr
    rec = json.loads(out.stdout.strip().splitlines()[-1])
    r = _check_record(rec)
    assert set(LOOP_NODES) <= set(rec["nodes"])
    assert r["x_ref"] == 60.0 and r["steps"][0]["level_before"] == 0.0
    assert all(s["iterations"] == 200 for s in r["steps"])
    assert "goal reached" in out.stderr or r["hit_action_limit"]


def test_local_planner_drives_the_robot_node_through_run_episode(
    loop: Master, model_file: str
) -> None:
    out = _episode(
        loop, "--local", "--target", "45", "--seed", "3", "--json",
        "--model-file", model_file, "--iterations", "200",
    )  # fmt: skip
    assert out.returncode in (0, 1), out.stdout + out.stderr
    rec = json.loads(out.stdout.strip().splitlines()[-1])
    r = rec["result"]
    assert r["n_actions"] >= 1 and len(rec["commands"]) == r["n_actions"]
    assert r["final_measured_level"] >= 42.5 or r["hit_action_limit"]
    assert all(s["true_level"] == s["true_level"] for s in r["steps"])  # not NaN: ground truth
    assert rec["ground_truth"]["n_pours"] == r["n_actions"]


def test_robot_node_refuses_bad_commands_and_stays_still(loop: Master) -> None:
    out = subprocess.run(
        [sys.executable, str(PROBE), "robot", "/uamcts"],
        env=loop.env, capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    rec = json.loads(out.stdout.strip().splitlines()[-1])
    refused = {c["case"]: c["refused"] for c in rec["cases"]}
    assert "outside the limits" in refused["alpha outside the limits"]
    assert "outside the limits" in refused["d outside the limits"]
    assert "not a finite number" in refused["alpha NaN"]
    assert "before the robot's last report" in refused["older than the last report"]
    assert "stale" in refused["stale"]
    before, after = rec["before"], rec["after"]
    assert after["n_pours"] == before["n_pours"]
    assert after["true_level_pct"] == before["true_level_pct"]


def test_killing_and_restarting_every_node_mid_episode(loop: Master) -> None:
    loop.set_param("/uamcts/sim_robot/time_scale", 0.6)  # the first pour takes ~3 s
    try:
        ep = LiveEpisode(loop, "--target", "80", "--seed", "11", "--timeout", "120")
        ep.wait_line("episode ", 60.0)
        # the robot dies during its first pour: the pour is reported interrupted, not done
        i = ep.wait_line("  pour 1: from level", 30.0)
        pids = loop.wait_nodes(LOOP_NODES, 5.0)
        os.kill(pids["/uamcts/sim_robot"], signal.SIGKILL)
        loop.set_param("/uamcts/sim_robot/time_scale", 0.25)
        loop.wait_nodes(["/uamcts/sim_robot"], 30.0, avoid=pids)
        i = ep.wait_line("pour 1 interrupted", 30.0, i)
        i = ep.wait_line("  pour 1 done", 60.0, i)
        # the planner dies between pours
        pids = loop.wait_nodes(LOOP_NODES, 5.0)
        os.kill(pids["/uamcts/planner"], signal.SIGKILL)
        loop.wait_nodes(["/uamcts/planner"], 30.0, avoid=pids)
        i = ep.wait_line("  pour 2: from level", 60.0, i)
        # the perception dies during the second pour
        os.kill(pids["/uamcts/perception"], signal.SIGKILL)
        loop.wait_nodes(["/uamcts/perception"], 30.0, avoid=pids)
        rec = ep.result(120.0)
    finally:
        loop.set_param("/uamcts/sim_robot/time_scale", 0.02)
    r = _check_record(rec)
    assert r["n_actions"] >= 2
    # no pour was executed twice or lost: the robot's own count is the episode's
    assert rec["ground_truth"]["n_pours"] == r["n_actions"]
    assert rec["ground_truth"]["true_level_pct"] == pytest.approx(r["final_true_level"])
    for step in r["steps"]:
        assert [step["alpha"], step["d"]] in rec["commands"]


def test_camera_faults_pause_the_loop_until_images_are_usable(loop: Master) -> None:
    loop.set_param("/uamcts/sim_robot/camera_fault", "no_liquid")
    try:
        ep = LiveEpisode(loop, "--target", "75", "--seed", "12", "--pause-timeout", "30")
        i = ep.wait_line("  pour 1 done", 60.0)
        i = ep.wait_line("paused: perception: no liquid found", 10.0, i)
        time.sleep(1.0)
        loop.set_param("/uamcts/sim_robot/camera_fault", "broken")
        time.sleep(1.0)
        ep._drain()
        during = ep.lines[i:]
        assert not [line for line in during if line.startswith("  pour 2:")], during
    finally:
        loop.set_param("/uamcts/sim_robot/camera_fault", "")
    ep.wait_line("resumed", 10.0, i)
    rec = ep.result(90.0)
    _check_record(rec)
    assert any("no liquid found" in p for p in rec["pauses"])


@pytest.fixture(scope="module")
def probe_nodes(master: Master, model_file: str) -> Master:
    """A planner node (limits alpha <= 1.75, d <= 0.5) in /probe_planner and a perception
    node in /probe_perception, started directly with python -m, fed only by the probe."""
    py = sys.executable
    master.procs.start(
        "probe_planner",
        [
            py, "-m", "uamcts.ros.planner_node", "__ns:=/probe_planner", "__name:=planner",
            f"_model_file:={model_file}", "_iterations:=100",
            "_alpha_max:=1.75", "_d_max:=0.5", "_max_age:=1.0",
        ],
    )  # fmt: skip
    master.procs.start(
        "probe_perception",
        [py, "-m", "uamcts.ros.perception_node", "__ns:=/probe_perception", "__name:=perception"],
    )
    master.wait_nodes(["/probe_planner/planner", "/probe_perception/perception"], 60.0)
    return master


def test_planner_node_refuses_the_renamed_tolerance_parameter(master: Master) -> None:
    p = master.procs.start(
        "renamed_c",
        [sys.executable, "-m", "uamcts.ros.planner_node", "__ns:=/renamed", "_c:=2.5"],
    )
    assert p.wait(60) == 2
    log = (master.home / "renamed_c.log").read_text()
    assert "parameter ~c was renamed ~tolerance" in log, log


def _probe(master: Master, scenario: str, ns: str) -> dict[str, Any]:
    out = subprocess.run(
        [sys.executable, str(PROBE), scenario, ns],
        env=master.env, capture_output=True, text=True, timeout=90, check=False,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    rec = json.loads(out.stdout.strip().splitlines()[-1])
    assert "error" not in rec, rec
    return rec


def test_planner_node_refuses_bad_input_and_respects_its_limits(probe_nodes: Master) -> None:
    rec = _probe(probe_nodes, "planner", "/probe_planner")
    # nothing moved while the inputs were refused
    assert rec["commands_before_valid"] == []
    # every refusal is logged (rosout, level WARN) with its reason
    logged = " | ".join(rec["logged_warnings"])
    assert "holding still" in logged
    for reason in (
        "target 150 % is outside (0, 100)",
        "target is not a finite number",
        "level is not a finite number",
        "is stale",
        "level 200 % is outside [0, 115]",
        "level -3 % is outside",
        "has no time stamp",
        "in the future",
    ):
        assert reason in logged, logged
    # and the planner's diagnostics name the last one
    assert any("refused" in r for r in rec["refusals"])
    # exactly one command, planned from the valid level, inside the configured limits
    assert len(rec["commands"]) == 1, rec["commands"]
    stamp, alpha, d = rec["commands"][0]
    assert stamp == pytest.approx(rec["valid_stamp"], abs=1e-6)
    assert 1.5 <= alpha <= 1.75 and 0.1 <= d <= 0.5
    assert rec["done"] and rec["final_state"] == "done"


def test_perception_node_pauses_on_no_liquid_and_broken_images(probe_nodes: Master) -> None:
    rec = _probe(probe_nodes, "perception", "/probe_perception")
    res = {r["image"]: r for r in rec["results"]}
    assert res["empty after reset"]["answer"] == ["level", 0.0]
    kind, level = res["40 %"]["answer"]
    assert kind == "level" and abs(level - 40.0) < 3.0
    for name, reason in (
        ("no liquid after a pour", "no liquid found"),
        ("truncated data", "broken image"),
        ("mono8", "broken image: encoding 'mono8'"),
    ):
        kind, message = res[name]["answer"]
        assert kind == "error" and reason in message, res[name]
        assert res[name]["levels_for_it"] == []
    kind, level = res["55 %"]["answer"]
    assert kind == "level" and abs(level - 55.0) < 3.0
