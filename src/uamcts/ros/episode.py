"""``uamcts ros-episode``, under its historical module name.

The command line is :mod:`uamcts.ros.command` (``uamcts.cli`` registers it from here); the
episode modes are :mod:`uamcts.ros.node_episode` and :mod:`uamcts.ros.local_episode`. See
``docs/ros.md`` ("Running an episode").
"""

from __future__ import annotations

from uamcts.ros.command import EXIT_CODES, add_ros_parser, main
from uamcts.ros.watcher import LoopWatcher

__all__ = ["EXIT_CODES", "LoopWatcher", "add_ros_parser", "main"]

if __name__ == "__main__":
    raise SystemExit(main())
