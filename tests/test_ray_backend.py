"""The Ray backend (``uamcts.experiments.ray_backend``): the same records as the local
backend, resuming across backends, a killed worker, the folder lock, interruption, and
the command line (``docs/performance.md``, "Beyond one machine").

With ``UAMCTS_TEST_RAY_ADDRESS`` set (``.ci/run`` starts a head node and sets it) the
tests join that cluster; otherwise they start a local Ray (2 CPUs) once for the module
and stop it at the end. Without Ray only the command-line checks run.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from functools import partial
from pathlib import Path

import pytest

import uamcts
from uamcts.cli import main
from uamcts.experiments import ray_backend
from uamcts.experiments.reproduce import (
    FolderLockedError,
    ReproduceSettings,
    load_results,
    run_reproduction,
)

HAVE_RAY = ray_backend.ray_available()
needs_ray = pytest.mark.skipif(
    not HAVE_RAY, reason="Ray is not installed (pip install uamcts[ray]; CI installs it)"
)
PLUGINS = Path(__file__).parent / "plugins"
ROOT = Path(__file__).parents[1]

#: 2 trials x 2 sizes x 2 planners at 200 iterations per decision (no clock involved).
SMALL = {"iterations": 200, "seconds": None, "sizes": (5, 40), "planners": ("mcts", "ua-mcts-1")}
TIMINGS = {"wall_s", "elapsed_s"}

if HAVE_RAY:  # the helpers below reach the Ray workers by value, not by module name
    from ray import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])


def _without_timings(x):
    if isinstance(x, dict):
        return {k: _without_timings(v) for k, v in x.items() if k not in TIMINGS}
    if isinstance(x, list):
        return [_without_timings(v) for v in x]
    return x


def _keyed(records):
    keys = [(r["planner"], r["dataset_size"], r["trial"]) for r in records]
    assert len(keys) == len(set(keys)), "an episode recorded twice"
    return {k: _without_timings(r) for k, r in zip(keys, records, strict=True)}


def _run(out, trials, backend=None, jobs=2, **kw):
    s = ReproduceSettings(trials=trials, **SMALL)
    return run_reproduction(s, out, jobs=jobs, progress=False, report=False, backend=backend, **kw)


@pytest.fixture(scope="module")
def cluster():
    """The address of the Ray this module's tests run on."""
    if not HAVE_RAY:
        pytest.skip("Ray is not installed")
    import ray

    address = os.environ.get("UAMCTS_TEST_RAY_ADDRESS") or None
    end = time.monotonic() + 60  # a head started along with the tests may still start
    while True:
        try:
            started = ray_backend.init_ray(address, num_cpus=2)
            break
        except ValueError:  # nothing answers at the address yet
            if time.monotonic() > end:
                raise
            time.sleep(1)
    yield ray.get_runtime_context().gcs_address
    if started:
        ray.shutdown()


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The local backend's records of the SMALL study, without timings."""
    res = _run(tmp_path_factory.mktemp("local") / "run", 2, jobs=1)
    assert res.ran == 8
    return _keyed(load_results(res.out / "results.jsonl"))


def _where():
    return uamcts.__file__, os.getpid()


def _report_pid_and_wait(fn, folder, target, *task):
    """``fn(*task)``; the ``target`` episode first writes its worker's pid into
    ``folder`` and waits (for a kill, or for a file named ``release``)."""
    if tuple(task[2:5]) == target:
        folder = Path(folder)
        (folder / f"{os.getpid()}.pid").write_text(str(os.getpid()))
        for _ in range(1200):
            if (folder / "release").exists():
                break
            time.sleep(0.05)
    return fn(*task)


class _Marked(ray_backend.RayBackend):
    """A Ray backend whose ``target`` episode reports its pid and waits."""

    def __init__(self, folder: Path, target: tuple[str, int, int]) -> None:
        super().__init__()
        self.folder, self.target = folder, target
        folder.mkdir()

    def execute(self, tasks, fn, n_jobs):
        wrapped = partial(_report_pid_and_wait, fn, str(self.folder), self.target)
        return super().execute(tasks, wrapped, n_jobs)

    def pids(self, timeout=60.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            found = [int(p.stem) for p in self.folder.glob("*.pid")]
            if found:
                return found
            time.sleep(0.05)
        raise AssertionError("the target episode never started")


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


@needs_ray
def test_workers_import_this_uamcts(cluster):
    where = list(ray_backend.RayBackend().execute([(), ()], _where, 2))
    assert {w[0] for w in where} == {uamcts.__file__}
    assert all(w[1] != os.getpid() for w in where)


@needs_ray
def test_iteration_budget_records_are_the_same_on_both_backends(cluster, reference, tmp_path):
    res = _run(tmp_path / "ray", 2, backend=ray_backend.RayBackend())
    assert res.ran == 8 and not res.interrupted
    assert _keyed(load_results(res.out / "results.jsonl")) == reference


@needs_ray
@pytest.mark.parametrize("first", ["local", "ray"])
def test_resume_across_backends(cluster, reference, tmp_path, first):
    backends = {"local": None, "ray": ray_backend.RayBackend()}
    second = "ray" if first == "local" else "local"
    out = tmp_path / "run"
    start = _run(out, 1, backend=backends[first])
    assert start.ran == 4
    end = _run(out, 2, backend=backends[second])
    assert (end.ran, end.skipped) == (4, 4)
    records = load_results(out / "results.jsonl")
    assert len(records) == 8 and _keyed(records) == reference


@needs_ray
def test_a_killed_worker_loses_only_its_episode(cluster, reference, tmp_path):
    target = ("mcts", 40, 0)
    backend = _Marked(tmp_path / "pids", target)
    killer = threading.Thread(target=lambda: os.kill(backend.pids()[0], signal.SIGKILL))
    killer.start()
    said = []
    out = tmp_path / "run"
    res = _run(out, 2, backend=backend, on_message=said.append)
    killer.join()
    assert res.interrupted and res.ran == 7
    assert len(list(backend.folder.glob("*.pid"))) == 1, "the lost episode ran again"
    text = "\n".join(said)
    assert "1 of 8 tasks lost" in text and "7 episodes recorded" in text
    assert "run the same command again to resume" in text
    recorded = _keyed(load_results(out / "results.jsonl"))
    assert target not in recorded and len(recorded) == 7
    # The same command runs the lost episode, and only it.
    again = _run(out, 2, backend=ray_backend.RayBackend())
    assert (again.ran, again.skipped, again.interrupted) == (1, 7, False)
    assert _keyed(load_results(out / "results.jsonl")) == reference


@needs_ray
def test_a_second_writer_is_refused_while_a_ray_run_holds_the_folder(cluster, tmp_path):
    backend = _Marked(tmp_path / "pids", ("mcts", 5, 0))
    out = tmp_path / "run"
    first: dict = {}
    runner = threading.Thread(target=lambda: first.update(res=_run(out, 1, backend=backend)))
    runner.start()
    try:
        backend.pids()  # the Ray run is under way, holding the lock
        with pytest.raises(FolderLockedError, match="being written by another run"):
            _run(out, 1)
    finally:
        (backend.folder / "release").write_text("")
        runner.join()
    assert first["res"].ran == 4 and len(load_results(out / "results.jsonl")) == 4


def _pid_of_task(*task):
    return task[4], os.getpid()


@needs_ray
def test_an_interruption_cancels_the_tasks_in_flight(cluster, tmp_path):
    backend = _Marked(tmp_path / "pids", ("mcts", 5, 0))
    results = backend.execute([(None, None, "mcts", 5, t) for t in (0, 1)], _pid_of_task, 2)
    assert next(results)[0] == 1  # trial 0 is waiting in its worker
    pid = backend.pids()[0]
    results.close()  # what the reproduction does on Ctrl-C or SIGTERM
    end = time.monotonic() + 20
    while _alive(pid) and time.monotonic() < end:
        time.sleep(0.1)
    assert not _alive(pid), "the cancelled task's worker still runs"


def _fail(x):
    raise ValueError(f"bad value {x}")


@needs_ray
def test_an_error_of_the_task_comes_back_as_itself(cluster):
    with pytest.raises(ValueError) as info:
        list(ray_backend.RayBackend().execute([(1,)], _fail, 1))
    assert str(info.value) == "bad value 1"  # one line, as from the local backend


@needs_ray
def test_a_sweep_runs_on_ray(cluster, tmp_path, capsys):
    out = tmp_path / "sweep"
    code = main(["sweep", "--budgets", "0.01", "--trials", "1", "--sizes", "5", "--planners",
                 "mcts", "--quiet", "--out", str(out), "--backend", "ray",
                 "--address", cluster])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    assert len(load_results(out / "seconds_0.01" / "results.jsonl")) == 1
    assert json.loads((out / "sweep.json").read_text())["rows"][0]["trials"] == 1


def _uamcts(*args, env=None, **kw):
    return subprocess.Popen(
        [sys.executable, "-m", "uamcts", *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, **kw,
    )  # fmt: skip


@needs_ray
def test_the_command_line_joins_a_cluster_with_a_plugin(cluster, tmp_path):
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(PLUGINS), env.get("PYTHONPATH")) if p)
    env.pop("UAMCTS_PLUGINS", None)
    out = tmp_path / "run"
    proc = _uamcts(
        "--plugin", "toy_uamcts_plugin", "reproduce", "--planners", "uct-numpy", "mcts",
        "--sizes", "5", "--trials", "1", "--iterations", "40", "--quiet", "--out", str(out),
        "--backend", "ray", "--address", cluster, "--jobs", "2", env=env,
    )  # fmt: skip
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr
    assert "ran 2 episodes (0 resumed) with 2 Ray tasks at a time on the Ray cluster at" in stdout
    records = load_results(out / "results.jsonl")
    assert sorted(r["planner"] for r in records) == ["mcts", "uct-numpy"]


def _descendants(pid):
    """The processes below ``pid`` (children, their children, ...), from /proc."""
    parent = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            parent[int(d.name)] = int(stat.rsplit(")", 1)[1].split()[1])
    found, todo = set(), [pid]
    while todo:
        p = todo.pop()
        kids = [c for c, pp in parent.items() if pp == p and c not in found]
        found.update(kids)
        todo += kids
    return found


@needs_ray
@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc to find the Ray processes")
def test_sigterm_stops_a_local_ray_run_and_its_ray(cluster, tmp_path):
    out = tmp_path / "run"
    proc = _uamcts(
        "reproduce", "--trials", "20", "--iterations", "200", "--sizes", "5", "40",
        "--planners", "mcts", "ua-mcts-1", "--quiet", "--out", str(out), "--backend", "ray",
        "--jobs", "2",
    )  # fmt: skip
    results = out / "results.jsonl"
    end = time.monotonic() + 120
    while time.monotonic() < end and proc.poll() is None:
        if results.exists() and results.read_text().count("\n") >= 2:
            break
        time.sleep(0.1)
    assert proc.poll() is None, proc.communicate()
    ray_processes = _descendants(proc.pid)  # the Ray it started: servers and workers
    assert len(ray_processes) > 2
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "interrupted: " in stderr and "run the same command again to resume" in stderr
    assert "Traceback" not in stderr
    end = time.monotonic() + 20
    while any(_alive(p) for p in ray_processes) and time.monotonic() < end:
        time.sleep(0.2)
    assert not [p for p in ray_processes if _alive(p)], "the stopped run left Ray processes"
    keys = [json.loads(x) for x in results.read_text().splitlines()]
    _keyed(keys)  # no episode twice


# -- the options, with or without Ray -------------------------------------------------


def _error_of(capsys, *args):
    code = main(list(args))
    err = capsys.readouterr().err
    return code, err


def test_backend_ray_without_ray_is_one_clear_line(capsys, monkeypatch, tmp_path):
    monkeypatch.setattr(ray_backend, "ray_available", lambda: False)
    out = tmp_path / "run"
    code, err = _error_of(capsys, "reproduce", "--iterations", "5", "--out", str(out),
                          "--backend", "ray")  # fmt: skip
    assert code == 2
    assert err == "uamcts: error: --backend ray needs Ray: pip install uamcts[ray]\n"
    assert not out.exists()
    code, err = _error_of(capsys, "sweep", "--out", str(out), "--backend", "ray")
    assert (code, err.count("\n")) == (2, 1) and "pip install uamcts[ray]" in err


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--address", "127.0.0.1:6379"], "--address needs --backend ray"),
        (["--backend", "ray", "--address", "nohost"], "must be HOST:PORT"),
        (["--backend", "ray", "--address", "127.0.0.1:1"], "no Ray head node answers there"),
    ],
)
def test_backend_options_are_checked_first(capsys, tmp_path, args, message):
    if "ray" in args and not HAVE_RAY:
        pytest.skip("Ray is not installed")
    out = tmp_path / "run"
    for command in (["reproduce", "--iterations", "5"], ["sweep"]):
        code, err = _error_of(capsys, *command, "--out", str(out), *args)
        assert code == 2 and err.count("\n") == 1 and message in err, err
        assert not out.exists()
