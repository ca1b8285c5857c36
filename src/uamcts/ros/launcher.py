"""Starting ``sim_loop.launch`` for ``ros-episode --launch``, and ``--print-env``.

:class:`LaunchedLoop` runs roslaunch as a child process and reads its output
(:class:`LaunchWatch`: a node that logs a fatal error or dies is a failure the command
stops on at once, instead of waiting out its start-up time); :func:`launch_args` turns
the command's options into launch arguments; :func:`print_env` prints the shell lines
that let a user run roslaunch by hand. See ``docs/ros.md`` ("Enabling ROS").
"""

from __future__ import annotations

import re
import shlex
import signal
import subprocess
import threading
import time
from collections.abc import Callable, Sequence
from typing import IO, Any

from uamcts.ros.runtime import RosUnavailableError, launch_dir, launch_environment, launch_file
from uamcts.ros.settings import planner_overrides

__all__ = ["LaunchFailed", "LaunchWatch", "LaunchedLoop", "launch_args", "print_env"]

_ESCAPES = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]|\x1b\][^\x07]*\x07")
_FATAL = re.compile(r"^\[FATAL\] \[[^\]]*\]: (?P<text>.+)$")
_DIED = re.compile(
    r"^\[(?P<node>[^\]\s]+)-\d+\] process has died \[pid \d+, exit code (?P<code>-?\d+)"
)

#: Seconds a fatal log line waits for the line saying which node died of it.
FATAL_GRACE_S = 3.0


class LaunchFailed(RuntimeError):
    """A launched node (or roslaunch itself) stopped: the loop cannot run; the message
    says why in one line (:meth:`LaunchWatch.failure`)."""


class LaunchWatch:
    """What roslaunch's output says went wrong, line by line (no ROS needed).

    A node's ``[FATAL]`` line is a failure (the nodes log one just before they exit on a
    setting they cannot use, such as a model file they cannot load); so is a node that
    dies with a non-zero exit code unless ``respawn`` (roslaunch then restarts it).
    :meth:`failure` says it in one line, naming the node once roslaunch has said which
    one died (or :data:`FATAL_GRACE_S` after the fatal line)."""

    def __init__(
        self, *, respawn: bool = False, clock: Callable[[], float] = time.monotonic
    ) -> None:
        self.respawn = respawn
        self.clock = clock
        self._fatal: tuple[str, float] | None = None
        self._died: tuple[str, int] | None = None
        self._exited: tuple[int, str] | None = None
        self.last_line = ""
        self._lock = threading.Lock()

    def feed(self, raw: str) -> None:
        """One line of roslaunch's output."""
        line = _ESCAPES.sub("", raw).strip()
        if not line:
            return
        with self._lock:
            self.last_line = line
            fatal = _FATAL.match(line)
            if fatal and self._fatal is None:
                self._fatal = (fatal.group("text").strip(), self.clock())
            died = _DIED.match(line)
            if died and self._died is None:
                code = int(died.group("code"))
                if code != 0 and (self._fatal is not None or not self.respawn):
                    self._died = ("/" + died.group("node").strip("/"), code)

    def exited(self, code: int) -> None:
        """roslaunch itself ended with ``code`` (before the command stopped it)."""
        with self._lock:
            if self._exited is None:
                self._exited = (code, self.last_line)

    def failure(self) -> str | None:
        """The failure in one line, or ``None`` while there is none."""
        with self._lock:
            fatal, died, exited = self._fatal, self._died, self._exited
        if died is not None:
            node, code = died
            why = f": {fatal[0]}" if fatal else ""
            return f"the node {node} stopped (exit code {code}){why}"
        if fatal is not None and (exited or self.clock() - fatal[1] >= FATAL_GRACE_S):
            return f"a launched node stopped: {fatal[0]}"
        if exited is not None:
            code, last = exited
            return f"roslaunch stopped (exit code {code})" + (f": {last}" if last else "")
        return None


class LaunchedLoop:
    """``roslaunch sim_loop.launch`` as a child process (stopped by :meth:`stop`); its
    output goes to ``log_path`` (if given) and through a :class:`LaunchWatch`
    (:meth:`failure`)."""

    def __init__(self, args: Sequence[str], env: dict[str, str], log_path: str | None) -> None:
        cmd = ["roslaunch", "--no-summary", "--sigint-timeout=5", "--sigterm-timeout=3"]
        cmd += [str(launch_file()), *args]
        self.watch = LaunchWatch(respawn="respawn:=true" in args)
        self._log: IO[bytes] | None = open(log_path, "wb") if log_path else None  # noqa: SIM115
        self._stopping = False
        try:
            self.proc = subprocess.Popen(
                cmd,
                env=env,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
        except FileNotFoundError as exc:
            if self._log is not None:
                self._log.close()
            raise RosUnavailableError(f"roslaunch not found ({exc}); install ros-core") from exc
        self._reader = threading.Thread(target=self._read, name="roslaunch-output", daemon=True)
        self._reader.start()

    def _read(self) -> None:
        """Copy roslaunch's output to the log and the watch, until it ends."""
        assert self.proc.stdout is not None
        for raw in iter(self.proc.stdout.readline, b""):
            if self._log is not None:
                self._log.write(raw)
                self._log.flush()
            self.watch.feed(raw.decode("utf-8", "replace"))
        code = self.proc.wait()
        if not self._stopping:
            self.watch.exited(code)

    def failure(self) -> str | None:
        """What went wrong in the launched loop, in one line (:class:`LaunchWatch`)."""
        return self.watch.failure()

    def stop(self, timeout: float = 20.0) -> None:
        self._stopping = True
        p = self.proc
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
            try:
                p.wait(timeout)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(5)
        self._reader.join(5.0)
        if self._log is not None:
            self._log.close()


def launch_args(args: Any) -> list[str]:
    """The ``NAME:=VALUE`` arguments of ``sim_loop.launch`` for a ``ros-episode`` command
    line (the planner options are launch arguments of the same names)."""
    out = [f"ns:={args.ns.strip('/') or 'uamcts'}"]
    out += [f"{name}:={value}" for name, value in planner_overrides(args).items()]
    if args.time_scale is not None:
        out.append(f"time_scale:={args.time_scale}")
    if args.seed is not None:
        out.append(f"seed:={args.seed}")
    if args.local:
        out.append("with_planner:=false")
    out.extend(args.launch_arg or [])
    return out


def print_env() -> str:
    """Shell lines that let ``roslaunch uamcts_ros sim_loop.launch`` find the package; every
    value is quoted, so the output can be ``eval``-ed whatever the paths contain."""
    env = launch_environment({})
    here = shlex.quote(str(launch_dir()))
    lines = [
        f'export ROS_PACKAGE_PATH={here}"${{ROS_PACKAGE_PATH:+:$ROS_PACKAGE_PATH}}"',
        f"export UAMCTS_PYTHON={shlex.quote(env['UAMCTS_PYTHON'])}",
        ': "${ROS_IP:=127.0.0.1}"; export ROS_IP',
        ': "${ROS_MASTER_URI:=http://127.0.0.1:11311}"; export ROS_MASTER_URI',
    ]
    return "\n".join(lines)
