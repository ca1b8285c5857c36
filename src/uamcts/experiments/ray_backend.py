"""Experiments beyond one machine: :class:`RayBackend` runs the episodes as Ray tasks.

A local Ray (this machine's cores, loopback only, no dashboard) or a running cluster
(``address``); one CPU per task, at most ``n_jobs`` tasks in flight, results as they
finish. A lost worker or node costs only the episodes in flight: the others go on and
the end raises :class:`~uamcts.experiments.backend.WorkerDiedError` with the count, so
the reproduction says to run the same command again. Ray is imported on first use
(``pip install uamcts[ray]``). How to run it and how a study scales:
``docs/performance.md`` ("Beyond one machine").
"""

from __future__ import annotations

import contextlib
import importlib.util
import logging
import os
import signal
import socket
import threading
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

from uamcts.experiments.backend import WorkerDiedError

__all__ = ["RayBackend", "init_ray", "ray_available"]

T = TypeVar("T")

#: Ray's switch between "a node of a cluster" (its node IP) and "this machine only"
#: (loopback), the mode it uses on macOS and Windows; "0" keeps every Ray server of a
#: local Ray on 127.0.0.1 on Linux too.
_CLUSTER_MODE_VAR = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"
_LOOPBACK_HOSTS = ("localhost", "::1")

#: Seconds between two looks at the in-flight tasks, so that Ctrl-C and SIGTERM are
#: handled at once while the driver waits.
_WAIT_S = 0.5
#: Seconds to wait for a head node's port to answer before giving up on ``address``.
_PROBE_S = 10.0


def ray_available() -> bool:
    """Whether Ray is installed and imports (it is imported: call this when Ray is
    wanted). The remains of an uninstalled Ray (a folder without the package) do not
    count."""
    if importlib.util.find_spec("ray") is None:
        return False
    try:
        import ray
    except Exception:  # a broken installation
        return False
    return callable(getattr(ray, "init", None))


def _loopback_host(host: str) -> bool:
    return host in _LOOPBACK_HOSTS or host.startswith("127.")


def _is_loopback(address: str | None) -> bool:
    """Whether a Ray at ``address`` (None: a local one) lives on this machine's loopback."""
    return address is None or _loopback_host(_host_port(address)[0])


def _first_line(exc: BaseException) -> str:
    return (str(exc).strip().splitlines() or [type(exc).__name__])[0]


def _probe(address: str) -> None:
    """Refuse at once a ``HOST:PORT`` where nothing listens (Ray itself retries for
    minutes); other address forms (``auto``) go to Ray as they are."""
    host, port = _host_port(address)
    if not port.isdigit():
        return
    try:
        socket.create_connection((host, int(port)), timeout=_PROBE_S).close()
    except OSError as exc:
        raise ValueError(
            f"address {address}: no Ray head node answers there ({exc.strerror or exc})"
        ) from exc


def _host_port(address: str) -> tuple[str, str]:
    host, _, port = address.removeprefix("ray://").rpartition(":")
    host = host.strip("[]")
    if _loopback_host(host):
        return "127.0.0.1", port
    try:
        return socket.gethostbyname(host), port
    except OSError:
        return host, port


def _same_place(address: str, current: str) -> bool:
    """Whether ``address`` names the Ray at ``current`` (``auto`` names any)."""
    return address == "auto" or _host_port(address) == _host_port(current)


def _lost_errors(ray: Any) -> tuple[type[BaseException], ...]:
    """Ray's exceptions for a task whose worker or node went away (not the task's own
    errors, which Ray re-raises as the task's exception)."""
    names = (
        "WorkerCrashedError",
        "NodeDiedError",
        "LocalRayletDiedError",
        "ObjectLostError",  # with OwnerDiedError, ObjectReconstructionFailedError
        "OutOfMemoryError",
        "TaskCancelledError",  # cancelled by someone else: the episode did not run
    )
    return tuple(getattr(ray.exceptions, n) for n in names if hasattr(ray.exceptions, n))


@contextlib.contextmanager
def _loopback_only(ray: Any, on: bool) -> Iterator[None]:
    """While Ray starts or joins, treat this machine as a single node on 127.0.0.1
    (Ray's servers then bind to loopback only), if ``on``."""
    if not on:
        yield
        return
    constants = ray._private.ray_constants
    old_env = os.environ.get(_CLUSTER_MODE_VAR)
    old_mode = getattr(constants, "ENABLE_RAY_CLUSTER", None)
    os.environ[_CLUSTER_MODE_VAR] = "0"  # the Ray processes started now inherit it
    constants.ENABLE_RAY_CLUSTER = False  # read at import: Ray may be imported already
    try:
        yield
    finally:
        if old_env is None:
            os.environ.pop(_CLUSTER_MODE_VAR, None)
        else:
            os.environ[_CLUSTER_MODE_VAR] = old_env
        if old_mode is not None:
            constants.ENABLE_RAY_CLUSTER = old_mode


def init_ray(address: str | None = None, num_cpus: int | None = None) -> bool:
    """Start a local Ray (``address`` None: ``num_cpus`` CPUs, default this machine's,
    loopback only, no dashboard) or join the cluster at ``address``, unless this process
    is connected already; return whether it connected now. The driver's ``PYTHONPATH``
    goes to every worker (``runtime_env``), so that they import the same uamcts and the
    same plugin modules; usage statistics are off unless ``RAY_USAGE_STATS_ENABLED``
    says otherwise; the driver's SIGTERM handler stays as it was."""
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    import ray

    if address is not None:
        _probe(address)
    if ray.is_initialized():
        current = ray.get_runtime_context().gcs_address
        if address is not None and not _same_place(address, current):
            raise ValueError(
                f"address {address}: this process is connected to the Ray at {current} already"
            )
        return False
    env = {"PYTHONPATH": os.environ["PYTHONPATH"]} if os.environ.get("PYTHONPATH") else {}
    common: dict[str, Any] = {
        "runtime_env": {"env_vars": env} if env else None,
        "logging_level": logging.WARNING,
        "log_to_driver": False,
    }
    main = threading.current_thread() is threading.main_thread()
    sigterm = signal.getsignal(signal.SIGTERM) if main else None
    try:
        with _loopback_only(ray, _is_loopback(address)):
            if address is None:
                ray.init(
                    address="local",  # not a cluster named by RAY_ADDRESS
                    num_cpus=num_cpus or os.cpu_count() or 1,
                    include_dashboard=False,
                    **common,
                )
            else:
                try:
                    ray.init(address=address, **common)
                except ConnectionError as exc:
                    raise ValueError(
                        f"address {address}: cannot join a Ray cluster there ({_first_line(exc)})"
                    ) from exc
    finally:
        if main:  # ray.init installs its own (exit at once); keep the driver's
            signal.signal(signal.SIGTERM, sigterm)
    return True


def _cancel(ray: Any, pending: list[Any]) -> None:
    """Cancel the tasks of ``pending`` that have not finished, killing their workers.
    (Ray 2.61 can abort the driver when a task it cancels is finishing, so finished
    ones are left alone, and a Ray this backend connected to is left instead.)"""
    with contextlib.suppress(Exception):
        _, running = ray.wait(pending, num_returns=len(pending), timeout=0)
        for ref in running:
            ray.cancel(ref, force=True)


def _call(fn: Callable[..., T], *task: Any) -> T:
    """A Ray task: ``fn(*task)`` (``fn`` may be any picklable callable)."""
    return fn(*task)


class RayBackend:
    """Ray tasks, one CPU each: on a local Ray that this backend starts for each
    :meth:`execute` and shuts down after it (``address`` None), or on the running
    cluster at ``address`` (``HOST:PORT``). A Ray this process is connected to already
    is used as it is and left running.

    Tasks run with ``max_retries=0``: a lost episode is never re-run behind the
    driver's back; the next run of the same command runs it.
    """

    def __init__(self, address: str | None = None, *, num_cpus: int | None = None) -> None:
        if not ray_available():
            raise ImportError("RayBackend needs Ray: pip install uamcts[ray]")
        self.address = address
        self.num_cpus = num_cpus
        self._connected = False  # whether this backend called ray.init
        self._capacity: tuple[int, str] | None = None

    def _connect(self) -> Any:
        if init_ray(self.address, self.num_cpus):
            self._connected = True
        import ray

        return ray

    def _disconnect(self) -> None:
        """Shut down the Ray this backend started, or leave the cluster it joined."""
        if self._connected:
            import ray

            self._connected = False
            ray.shutdown()

    def capacity(self) -> tuple[int, str]:
        """The CPUs the tasks can use and how to name them: the cluster's (joined to
        count them), or this machine's for a local Ray not started yet."""
        import ray

        if self.address is None and not ray.is_initialized():
            n = self.num_cpus or os.cpu_count() or 1
            self._capacity = (n, f"this machine's {n} cores")
            return self._capacity
        ray = self._connect()
        n = max(1, int(ray.cluster_resources().get("CPU", 1)))
        self._capacity = (n, f"the Ray cluster's {n} CPUs")
        return self._capacity

    @property
    def starts_local_ray(self) -> bool:
        """Whether :meth:`execute` starts a Ray of its own on this machine (no
        ``address``, and this process is not connected to one already)."""
        import ray

        return self.address is None and (self._connected or not ray.is_initialized())

    def describe(self, jobs: int) -> str:
        """``jobs`` tasks in flight and where, as a message says it (the CPUs last counted
        by :meth:`capacity`; it is not asked again)."""
        n = self._capacity[0] if self._capacity else self.num_cpus or os.cpu_count() or 1
        if self.address is None:
            place = f"a local Ray on this machine's {n} cores"
        else:
            place = f"the Ray cluster at {self.address} ({n} CPUs)"
        more = " (--jobs -1: one per CPU)" if jobs < n else ""
        return f"{jobs} Ray task{'s' if jobs != 1 else ''} at a time on {place}{more}"

    def execute(
        self, tasks: Sequence[tuple[Any, ...]], fn: Callable[..., T], n_jobs: int
    ) -> Iterator[T]:
        """Yield ``fn(*task)`` for every task as the tasks finish, at most ``n_jobs``
        (and the cluster's CPUs) in flight. Tasks lost with their worker or node are
        counted, the others go on, and the end raises :class:`WorkerDiedError`. On
        interruption the tasks in flight end with their workers: this backend leaves the
        Ray it started or joined (which ends its tasks), or cancels them in a Ray it
        found connected."""
        if not tasks:  # nothing to run: no Ray to start (leave one that capacity joined)
            self._disconnect()
            return
        ray = self._connect()
        try:
            yield from self._run(ray, tasks, fn, n_jobs)
        finally:
            self._disconnect()

    def _run(
        self, ray: Any, tasks: Sequence[tuple[Any, ...]], fn: Callable[..., T], n_jobs: int
    ) -> Iterator[T]:
        remote = ray.remote(num_cpus=1, max_retries=0)(_call)
        fn_ref = ray.put(fn)  # shipped once, whatever callable it is
        cpus = max(1, int(ray.cluster_resources().get("CPU", 1)))
        in_flight = max(1, min(n_jobs, cpus))
        lost_errors = _lost_errors(ray)
        task_error = ray.exceptions.RayTaskError
        queue = iter(tasks)
        pending: list[Any] = []
        lost: list[BaseException] = []
        try:
            for task in queue:
                pending.append(remote.remote(fn_ref, *task))
                if len(pending) >= in_flight:
                    break
            while pending:
                done, pending = ray.wait(pending, num_returns=1, timeout=_WAIT_S)
                for ref in done:
                    for task in queue:  # keep the CPUs busy before handing a result on
                        pending.append(remote.remote(fn_ref, *task))
                        break
                    try:
                        result = ray.get(ref)
                    except lost_errors as exc:
                        lost.append(exc)
                        continue
                    except task_error as exc:  # fn raised: that exception, as locally
                        cause = getattr(exc, "cause", None)
                        if isinstance(cause, BaseException):
                            raise cause from exc
                        raise
                    yield result
        except BaseException:  # interrupted (Ctrl-C, SIGTERM), abandoned or failed
            if not self._connected:  # else leaving Ray (execute) ends the job's tasks
                _cancel(ray, pending)
            raise
        if lost:
            first = lost[0]
            raise WorkerDiedError(
                f"{len(lost)} of {len(tasks)} tasks lost with their Ray worker or node, "
                f"first: {type(first).__name__}: {_first_line(first)}"
            )
