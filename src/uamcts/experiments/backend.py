"""Parallel execution of independent tasks: the interface and the local backend.

A backend runs ``fn(*task)`` for every task and yields the results as they finish, in
any order; a worker that dies surfaces as :class:`WorkerDiedError`, whatever the
backend's own exception. The reproduction's results do not depend on the backend, the
number of jobs or the order (``docs/defaults.md``, "parallel runs"). :class:`LocalBackend`
runs joblib's loky processes on this machine; ``RayBackend``
(:mod:`uamcts.experiments.ray_backend`) runs Ray tasks on a local Ray or a cluster
(``docs/performance.md``, "Beyond one machine").
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from typing import Any, Protocol, TypeVar

__all__ = [
    "DEFAULT_JOBS",
    "Backend",
    "LocalBackend",
    "WorkerDiedError",
    "backend_capacity",
    "describe_workers",
    "execute",
]

T = TypeVar("T")

#: Worker processes of a run unless told otherwise.
DEFAULT_JOBS = 1


class WorkerDiedError(RuntimeError):
    """A worker process died (killed, out of memory) before it returned its result."""


class Backend(Protocol):
    """Runs independent tasks, possibly in other processes."""

    def execute(
        self, tasks: Sequence[tuple[Any, ...]], fn: Callable[..., T], n_jobs: int
    ) -> Iterator[T]:
        """Yield ``fn(*task)`` for every task, in completion order, on ``n_jobs``
        workers; raise :class:`WorkerDiedError` when a worker dies. ``fn`` and the
        tasks must be picklable."""
        ...


def _machine() -> tuple[int, str]:
    n = os.cpu_count() or 1
    return n, f"this machine's {n} cores"


def backend_capacity(backend: Backend | None) -> tuple[int, str]:
    """The CPUs ``backend`` runs its tasks on and how a message names them ("this
    machine's 2 cores"): its ``capacity()`` if it has one, else this machine's."""
    capacity = getattr(backend, "capacity", None)
    return capacity() if callable(capacity) else _machine()


def describe_workers(backend: Backend | None, jobs: int) -> str:
    """What runs a run's episodes at once, for a message: "2 worker processes", "4 Ray
    tasks at a time on ..." (the backend's ``describe(jobs)`` if it has one)."""
    describe = getattr(backend if backend is not None else LocalBackend(), "describe", None)
    return str(describe(jobs)) if callable(describe) else f"{jobs} job(s)"


class LocalBackend:
    """Processes on this machine: in this process for one job, else joblib's loky
    processes."""

    def capacity(self) -> tuple[int, str]:
        """This machine's cores."""
        return _machine()

    def describe(self, jobs: int) -> str:
        """``jobs`` worker processes, as a message says it."""
        if jobs == 1:
            return "1 worker process (--jobs 1)"
        return f"{jobs} worker processes"

    def execute(
        self, tasks: Sequence[tuple[Any, ...]], fn: Callable[..., T], n_jobs: int
    ) -> Iterator[T]:
        if not tasks:
            return
        if n_jobs == 1:
            for task in tasks:
                yield fn(*task)
            return
        from joblib import Parallel, delayed

        parallel = Parallel(n_jobs=n_jobs, backend="loky", return_as="generator_unordered")
        try:
            yield from parallel(delayed(fn)(*task) for task in tasks)
        except _worker_death_errors() as exc:
            raise WorkerDiedError(f"{type(exc).__name__}: {exc}") from exc
        except BaseException:  # interrupted (Ctrl-C, SIGTERM) or abandoned: no orphans
            _stop_workers()
            raise


def _stop_workers() -> None:
    """Kill the loky worker processes now instead of leaving them idle for minutes."""
    from joblib.externals.loky import get_reusable_executor

    get_reusable_executor().shutdown(wait=False, kill_workers=True)


def _worker_death_errors() -> tuple[type[BaseException], ...]:
    """Exceptions by which joblib/loky report a worker that was killed."""
    from concurrent.futures.process import BrokenProcessPool

    errors: list[type[BaseException]] = [BrokenProcessPool]
    try:
        from joblib.externals.loky.process_executor import TerminatedWorkerError

        errors.append(TerminatedWorkerError)
    except ImportError:  # pragma: no cover - older joblib
        pass
    return tuple(errors)


def execute(
    tasks: Sequence[tuple[Any, ...]],
    fn: Callable[..., T],
    n_jobs: int = DEFAULT_JOBS,
    *,
    backend: Backend | None = None,
) -> Iterator[T]:
    """``backend.execute(tasks, fn, n_jobs)``, on :class:`LocalBackend` by default."""
    return (backend or LocalBackend()).execute(tasks, fn, n_jobs)
