"""What the three nodes share: message conversions, logging, parameters (needs rospy)."""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from uamcts.ros.protocol import (
    DIAGNOSTICS_TOPIC,
    ERROR,
    WARN,
    Event,
    GoalReport,
    InputRefused,
    RobotReport,
    format_goal_id,
    parse_report,
)
from uamcts.ros.runtime import RosModules, RosUnavailableError, import_ros

Getter = Callable[[str, Any], Any]
"""``get(name, default)``: a node's private parameter ``~name``, or ``default`` if unset."""

__all__ = [
    "LogThrottle",
    "diagnostic_array",
    "diagnostics_publisher",
    "finite_or_nan",
    "private_getter",
    "report_from_msg",
    "report_to_msg",
    "ros_or_exit",
    "stamp_of",
    "start_node",
    "to_time",
]


def ros_or_exit() -> RosModules:
    """:func:`import_ros`, or print how to enable ROS and exit with status 2."""
    try:
        return import_ros()
    except RosUnavailableError as exc:
        print(f"uamcts: {exc}", file=sys.stderr)
        raise SystemExit(2) from None


def start_node(name: str, argv: Sequence[str] | None) -> tuple[RosModules, Getter]:
    """:func:`ros_or_exit`, the plugin modules of ``UAMCTS_PLUGINS`` (their planners and
    models become valid parameter values), ``rospy.init_node(name)`` (``argv``: the node's
    command line, or ``sys.argv``) and the getter of the node's private parameters."""
    from uamcts.plugins import load_plugins

    ros = ros_or_exit()
    load_plugins()
    ros.rospy.init_node(name, argv=None if argv is None else list(argv))
    return ros, private_getter(ros)


def diagnostics_publisher(ros: RosModules) -> Any:
    """The node's publisher of its status on ``diagnostics``."""
    return ros.rospy.Publisher(
        DIAGNOSTICS_TOPIC, ros.diagnostic_msgs.DiagnosticArray, queue_size=20
    )


def stamp_of(msg: Any) -> float:
    """``header.stamp`` of a message in seconds (0.0 for an unset stamp)."""
    return float(msg.header.stamp.to_sec())


def to_time(ros: RosModules, t: float) -> Any:
    """A ``rospy.Time`` of ``t`` seconds."""
    return ros.rospy.Time.from_sec(float(t))


def report_from_msg(msg: Any) -> RobotReport:
    """Parse an ``actionlib_msgs/GoalStatusArray`` (``pour_status``); raises
    :class:`~uamcts.ros.protocol.InputRefused` if it breaks the protocol."""
    try:
        entries = [
            (s.goal_id.id, s.goal_id.stamp.to_sec(), int(s.status), s.text) for s in msg.status_list
        ]
        stamp = stamp_of(msg)
    except AttributeError as exc:
        raise InputRefused(f"malformed robot report: {exc}") from None
    return parse_report(stamp, entries)


def report_to_msg(ros: RosModules, report: RobotReport) -> Any:
    """The ``actionlib_msgs/GoalStatusArray`` of a report."""
    am = ros.actionlib_msgs
    msg = am.GoalStatusArray()
    msg.header.stamp = to_time(ros, report.stamp)
    msg.header.frame_id = ""

    def one(g: GoalReport) -> Any:
        s = am.GoalStatus()
        s.goal_id.id = format_goal_id(g.episode, g.pour)
        s.goal_id.stamp = to_time(ros, g.goal_stamp)
        s.status = g.status
        s.text = g.text
        return s

    msg.status_list = [one(g) for g in report.entries()]
    return msg


def diagnostic_array(
    ros: RosModules,
    name: str,
    level: int,
    message: str,
    values: Mapping[str, Any] | None = None,
) -> Any:
    """A ``diagnostic_msgs/DiagnosticArray`` with one status."""
    dm = ros.diagnostic_msgs
    arr = dm.DiagnosticArray()
    arr.header.stamp = ros.rospy.Time.now()
    st = dm.DiagnosticStatus()
    st.level = int(level)
    st.name = name
    st.message = message
    st.hardware_id = ""
    st.values = [dm.KeyValue(str(k), str(v)) for k, v in (values or {}).items()]
    arr.status = [st]
    return arr


class LogThrottle:
    """Logs events through rospy, repeating one message at most every ``period`` s (the
    repeats in between are counted and mentioned at the next one)."""

    def __init__(self, ros: RosModules, period: float = 2.0) -> None:
        self._ros = ros
        self._period = period
        self._last: dict[str, tuple[float, int]] = {}

    def __call__(self, event: Event) -> None:
        now = time.monotonic()
        key = event.message
        last = self._last.get(key)
        if last is not None and now - last[0] < self._period:
            self._last[key] = (last[0], last[1] + 1)
            return
        repeats = 0 if last is None else last[1]
        self._last[key] = (now, 0)
        if len(self._last) > 256:
            self._last = {k: v for k, v in self._last.items() if now - v[0] < self._period}
        text = event.message + (f" (and {repeats} more times)" if repeats else "")
        rospy = self._ros.rospy
        if event.level >= ERROR:
            rospy.logerr(text)
        elif event.level >= WARN:
            rospy.logwarn(text)
        else:
            rospy.loginfo(text)


def private_getter(ros: RosModules) -> Getter:
    """``get(name, default)`` of the node's private parameters."""

    def get(name: str, default: Any) -> Any:
        return ros.rospy.get_param("~" + name, default)

    return get


def finite_or_nan(v: Any) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return math.nan
    return f if math.isfinite(f) else math.nan
