"""Finding ROS 1 for the running Python, and the files of the launch package.

:func:`import_ros` imports rospy and the message modules, appending Debian's folder
(:data:`DEBIAN_DIST_PACKAGES`, or ``$UAMCTS_ROS_PYTHONPATH``) *after* the environment's own
site-packages when a plain import fails; :func:`launch_environment` is what roslaunch needs
to find the package ``uamcts_ros``. Nothing here runs at ``import uamcts``. Why and how:
``docs/ros.md`` ("Enabling ROS").
"""

from __future__ import annotations

import importlib
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "DEBIAN_DIST_PACKAGES",
    "DEBIAN_PACKAGES",
    "ENABLE_HINT",
    "LAUNCH_PACKAGE",
    "RosModules",
    "RosUnavailableError",
    "import_ros",
    "launch_dir",
    "launch_environment",
    "launch_file",
    "ros_available",
    "ros_search_path",
]

DEBIAN_DIST_PACKAGES = "/usr/lib/python3/dist-packages"
"""Where Debian installs rospy and the message packages."""

DEBIAN_PACKAGES: tuple[str, ...] = (
    "ros-core",
    "python3-rospy",
    "python3-std-msgs",
    "python3-sensor-msgs",
    "python3-geometry-msgs",
    "python3-std-srvs",
    "python3-actionlib-msgs",
    "python3-diagnostic-msgs",
)
"""The Debian packages the ROS parts need (``ros-core`` brings roscore and roslaunch)."""

PATH_VARIABLE = "UAMCTS_ROS_PYTHONPATH"
LAUNCH_PACKAGE = "uamcts_ros"
"""Name of the ROS package (``launch/package.xml``) that holds the launch file and the node
executables."""

ENABLE_HINT = (
    "ROS 1 (rospy) is not available to this Python. Install Debian's ROS packages with\n"
    "  sudo apt-get update && sudo apt-get install -y --no-install-recommends "
    + " ".join(DEBIAN_PACKAGES)
    + "\nuamcts then finds them in "
    + DEBIAN_DIST_PACKAGES
    + f" (set {PATH_VARIABLE} to use another location). See docs/ros.md."
)


class RosUnavailableError(ImportError):
    """rospy or a message package cannot be imported; the message says how to install it."""


@dataclass(frozen=True)
class RosModules:
    """The ROS modules the nodes use."""

    rospy: Any
    std_msgs: Any
    sensor_msgs: Any
    geometry_msgs: Any
    actionlib_msgs: Any
    diagnostic_msgs: Any
    std_srvs: Any


_CACHE: list[RosModules] = []


def ros_search_path() -> list[str]:
    """The folders :func:`import_ros` appends to ``sys.path`` when rospy is not importable."""
    raw = os.environ.get(PATH_VARIABLE)
    if raw is None:
        return [DEBIAN_DIST_PACKAGES]
    return [p for p in raw.split(os.pathsep) if p]


def _load() -> RosModules:
    def mod(name: str) -> Any:
        return importlib.import_module(name)

    return RosModules(
        rospy=mod("rospy"),
        std_msgs=mod("std_msgs.msg"),
        sensor_msgs=mod("sensor_msgs.msg"),
        geometry_msgs=mod("geometry_msgs.msg"),
        actionlib_msgs=mod("actionlib_msgs.msg"),
        diagnostic_msgs=mod("diagnostic_msgs.msg"),
        std_srvs=mod("std_srvs.srv"),
    )


def import_ros() -> RosModules:
    """Import rospy and the message modules, appending the Debian location to ``sys.path``
    if needed (see the module docstring). Raises :class:`RosUnavailableError` with the
    install command if they cannot be found."""
    if _CACHE:
        return _CACHE[0]
    try:
        modules = _load()
    except ImportError as first:
        added = False
        for folder in ros_search_path():
            if os.path.isdir(folder) and folder not in sys.path:
                sys.path.append(folder)
                added = True
        if added:
            importlib.invalidate_caches()
        try:
            modules = _load()
        except ImportError as exc:
            raise RosUnavailableError(f"{ENABLE_HINT}\n(import error: {exc})") from exc
        del first
    _CACHE.append(modules)
    return modules


def ros_available() -> bool:
    """Whether :func:`import_ros` succeeds (this may extend ``sys.path``, see above)."""
    try:
        import_ros()
    except RosUnavailableError:
        return False
    return True


def launch_dir() -> Path:
    """The folder of the ROS package ``uamcts_ros``: ``package.xml``, the launch file and the
    node executables (``nodes/``)."""
    return Path(__file__).resolve().parent / "launch"


def launch_file(name: str = "sim_loop.launch") -> Path:
    """A launch file of the package (default: the closed loop in simulation)."""
    path = launch_dir() / name
    if not path.is_file():
        raise FileNotFoundError(f"no launch file {name!r} in {launch_dir()}")
    return path


def launch_environment(base: dict[str, str] | None = None) -> dict[str, str]:
    """The environment for ``roslaunch`` of the package's launch files: ``launch_dir()``
    first on ``ROS_PACKAGE_PATH`` (so that roslaunch finds ``uamcts_ros``), ``UAMCTS_PYTHON``
    set to this interpreter (the nodes' ``launch-prefix``), and, when neither ``ROS_IP`` nor
    ``ROS_HOSTNAME`` is set, ``ROS_IP=127.0.0.1`` and a loopback ``ROS_MASTER_URI`` default,
    so that a local loop only listens on and talks to the loopback address."""
    env = dict(os.environ if base is None else base)
    here = str(launch_dir())
    old = [p for p in env.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p and p != here]
    env["ROS_PACKAGE_PATH"] = os.pathsep.join([here, *old])
    env.setdefault("UAMCTS_PYTHON", sys.executable)
    if not env.get("ROS_IP") and not env.get("ROS_HOSTNAME"):
        env["ROS_IP"] = "127.0.0.1"
        env.setdefault("ROS_MASTER_URI", "http://127.0.0.1:11311")
    return env
