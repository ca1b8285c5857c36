"""``uamcts ros-episode``: one pouring episode through the ROS loop (``docs/ros.md``)."""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["add_parser"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    from uamcts.ros.command import add_ros_parser

    return add_ros_parser(sub)
