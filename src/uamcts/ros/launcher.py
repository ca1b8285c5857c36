"""Starting ``sim_loop.launch`` for ``ros-episode --launch``, and ``--print-env``.

:class:`LaunchedLoop` runs roslaunch as a child process; :func:`launch_args` turns the
command's options into launch arguments; :func:`print_env` prints the shell lines that let
a user run roslaunch by hand. See ``docs/ros.md`` ("Enabling ROS").
"""

from __future__ import annotations

import shlex
import signal
import subprocess
from collections.abc import Sequence
from typing import Any

from uamcts.ros.runtime import RosUnavailableError, launch_dir, launch_environment, launch_file
from uamcts.ros.settings import planner_overrides

__all__ = ["LaunchedLoop", "launch_args", "print_env"]


class LaunchedLoop:
    """``roslaunch sim_loop.launch`` as a child process (stopped by :meth:`stop`)."""

    def __init__(self, args: Sequence[str], env: dict[str, str], log_path: str | None) -> None:
        cmd = ["roslaunch", "--no-summary", "--sigint-timeout=5", "--sigterm-timeout=3"]
        cmd += [str(launch_file()), *args]
        self._log = open(log_path, "wb") if log_path else subprocess.DEVNULL  # noqa: SIM115
        try:
            self.proc = subprocess.Popen(
                cmd,
                env=env,
                stdin=subprocess.DEVNULL,
                stdout=self._log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
        except FileNotFoundError as exc:
            raise RosUnavailableError(f"roslaunch not found ({exc}); install ros-core") from exc

    def stop(self, timeout: float = 20.0) -> None:
        p = self.proc
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
            try:
                p.wait(timeout)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(5)
        if hasattr(self._log, "close"):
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
