"""Watching the loop for ``ros-episode``: every topic recorded, progress lines in order.

:class:`LoopWatcher` subscribes to the loop's topics and records what it sees;
:class:`Progress` prints an episode's progress lines in the order things happened. See
``docs/ros.md`` ("Running an episode").
"""

from __future__ import annotations

import copy
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from typing import Any, TypeVar

from uamcts.ros._node import finite_or_nan, report_from_msg
from uamcts.ros.client import join_name
from uamcts.ros.outcome import say
from uamcts.ros.protocol import (
    ACTIVE,
    COMMAND_TOPIC,
    DIAGNOSTICS_TOPIC,
    IMAGE_TOPIC,
    JOINT_TOPIC,
    LEVEL_TOPIC,
    PREEMPTED,
    STATUS_TOPIC,
    SUCCEEDED,
    TARGET_TOPIC,
    InputRefused,
    RobotReport,
    same_stamp,
)
from uamcts.ros.runtime import RosModules

__all__ = ["LoopWatcher", "Progress", "Seen", "trigger", "wait_for"]

T = TypeVar("T")


@dataclass
class Seen:
    """What a :class:`LoopWatcher` saw: message counts per topic, levels ``(level, stamp)``,
    commands ``(stamp, alpha, d)``, robot reports, the planner's diagnostic values (and per
    command stamp, its plan), the perception's and robot's last status, the nodes."""

    counts: dict[str, int] = field(default_factory=dict)
    levels: list[tuple[float, float]] = field(default_factory=list)
    commands: list[tuple[float, float, float]] = field(default_factory=list)
    reports: list[RobotReport] = field(default_factory=list)
    bad_reports: list[str] = field(default_factory=list)
    planner: dict[str, str] = field(default_factory=dict)
    planner_message: str = ""
    planner_level: int = 0
    plans: dict[str, dict[str, str]] = field(default_factory=dict)
    perception: tuple[int, str] = (0, "")
    robot: tuple[int, str] = (0, "")
    nodes: set[str] = field(default_factory=set)

    def plan_for(self, stamp: float) -> dict[str, str]:
        """The planner's values for the command of ``stamp`` (``{}`` if none was seen)."""
        return next((v for k, v in self.plans.items() if same_stamp(float(k), stamp)), {})


class LoopWatcher:
    """Subscribes to every topic of the loop and records what it sees (thread-safe)."""

    def __init__(self, ros: RosModules, namespace: str, *, images: bool = True) -> None:
        self._ros = ros
        self.ns = namespace
        self.lock = threading.Lock()
        self.seen = Seen()
        self.truth: dict[str, Any] = {}
        """The simulated robot's ground truth at the end of the episode (less its history)."""
        rospy, gm = ros.rospy, ros.geometry_msgs
        topics: list[tuple[str, Any, Any]] = [
            (LEVEL_TOPIC, gm.PointStamped, self._on_level),
            (COMMAND_TOPIC, gm.Vector3Stamped, self._on_command),
            (STATUS_TOPIC, ros.actionlib_msgs.GoalStatusArray, self._on_status),
            (DIAGNOSTICS_TOPIC, ros.diagnostic_msgs.DiagnosticArray, self._on_diag),
            (JOINT_TOPIC, ros.sensor_msgs.JointState, self._count(JOINT_TOPIC)),
            (TARGET_TOPIC, gm.PointStamped, self._count(TARGET_TOPIC)),
        ]
        if images:
            topics.append((IMAGE_TOPIC, ros.sensor_msgs.Image, self._count(IMAGE_TOPIC)))
        self._subs = [
            rospy.Subscriber(
                join_name(namespace, t),
                typ,
                cb,
                queue_size=1 if t == IMAGE_TOPIC else 50,
                buff_size=1 << 24 if t == IMAGE_TOPIC else 65536,
            )
            for t, typ, cb in topics
        ]

    def _bump(self, topic: str) -> None:
        self.seen.counts[topic] = self.seen.counts.get(topic, 0) + 1

    def _count(self, topic: str) -> Any:
        def cb(msg: Any) -> None:
            with self.lock:
                self._bump(topic)

        return cb

    def _on_level(self, msg: Any) -> None:
        with self.lock:
            self._bump(LEVEL_TOPIC)
            self.seen.levels.append((float(msg.point.z), float(msg.header.stamp.to_sec())))

    def _on_command(self, msg: Any) -> None:
        with self.lock:
            self._bump(COMMAND_TOPIC)
            self.seen.commands.append(
                (float(msg.header.stamp.to_sec()), float(msg.vector.x), float(msg.vector.y))
            )

    def _on_status(self, msg: Any) -> None:
        with self.lock:
            self._bump(STATUS_TOPIC)
            try:
                self.seen.reports.append(report_from_msg(msg))
            except InputRefused as exc:
                self.seen.bad_reports.append(str(exc))

    def _on_diag(self, msg: Any) -> None:
        with self.lock:
            self._bump(DIAGNOSTICS_TOPIC)
            for st in msg.status:
                self.seen.nodes.add(st.name)
                values = {kv.key: kv.value for kv in st.values}
                leaf = st.name.rsplit("/", 1)[-1]
                if leaf == "planner":
                    self.seen.planner = values
                    self.seen.planner_message = st.message
                    self.seen.planner_level = int(st.level)
                    if "command_stamp" in values:
                        self.seen.plans[values["command_stamp"]] = values
                elif leaf == "perception":
                    self.seen.perception = (int(st.level), st.message)
                elif leaf == "sim_robot":
                    self.seen.robot = (int(st.level), st.message)

    def snapshot(self) -> Seen:
        """A copy of what was seen so far (taken under the lock)."""
        with self.lock:
            s = self.seen
            return replace(s, **{f.name: copy.copy(getattr(s, f.name)) for f in fields(s)})

    def report(self) -> RobotReport | None:
        with self.lock:
            return self.seen.reports[-1] if self.seen.reports else None

    def close(self) -> None:
        for s in self._subs:
            s.unregister()


def wait_for(
    pred: Callable[[], T], timeout: float, ros: RosModules, poll: float = 0.05
) -> T | None:
    """``pred()`` once it is true, or ``None`` after ``timeout`` s (or at ROS shutdown)."""
    deadline = time.monotonic() + timeout
    while True:
        v = pred()
        if v:
            return v
        if time.monotonic() > deadline or ros.rospy.is_shutdown():
            return None
        time.sleep(poll)


def trigger(ros: RosModules, name: str, timeout: float) -> Any:
    """Call the ``std_srvs/Trigger`` service ``name`` (waiting up to ``timeout`` s for it)."""
    rospy = ros.rospy
    rospy.wait_for_service(name, timeout=timeout)
    return rospy.ServiceProxy(name, ros.std_srvs.Trigger)()


#: Seconds a command's line waits for the end of the previous command (its report may
#: arrive after the planner has already sent the next command) before it is printed.
_ORDER_GRACE_S = 2.0


class Progress:
    """Prints the progress lines of an episode in order: each pour's command before its
    end and after the end of the command before it, every robot report seen (not only
    the latest). Feed it :meth:`LoopWatcher.snapshot` s."""

    def __init__(self, args: Any, episode: int) -> None:
        self.args = args
        self.episode = episode
        self.printed_cmds = 0
        self.seen_reports = 0
        self.cmd_seen: dict[int, float] = {}
        self.pours_done: set[int] = set()
        self.ends: set[tuple[Any, ...]] = set()
        self.ended_stamps: list[float] = []  # goal stamps whose end line was printed

    def _ended(self, stamp: float) -> bool:
        return any(same_stamp(stamp, e) for e in self.ended_stamps)

    def _commands(self, seen: Seen, force_until: float | None = None) -> None:
        cmds = seen.commands
        for n, (stamp, alpha, d) in enumerate(cmds[self.printed_cmds :], start=self.printed_cmds):
            plan = seen.plan_for(stamp)
            first_seen = self.cmd_seen.setdefault(n, time.monotonic())
            forced = force_until is not None and stamp <= force_until + 1e-6
            if not plan and not forced and time.monotonic() - first_seen < 1.0:
                break  # the planner's diagnostics for it usually follow within milliseconds
            if (
                n > 0
                and not forced
                and not self._ended(cmds[n - 1][0])
                and time.monotonic() - first_seen < _ORDER_GRACE_S
            ):
                break  # the previous pour's end usually arrives within milliseconds
            self.printed_cmds = n + 1
            pour = plan.get("command_pour") or next(
                (
                    str(r.current.pour)
                    for r in reversed(seen.reports)
                    if r.current.pour > 0 and same_stamp(r.current.goal_stamp, stamp)
                ),
                "?",
            )
            say(
                self.args,
                f"  pour {pour}: from level {finite_or_nan(plan.get('level_before')):.2f} %: "
                f"alpha {alpha:.2f} rad, d {d:.2f} s (predicted "
                f"{finite_or_nan(plan.get('predicted_level')):.2f} %, MDE "
                f"{finite_or_nan(plan.get('mde')):.3g}, {plan.get('iterations', '?')} iterations)",
            )

    def update(self, seen: Seen) -> None:
        """Print what the reports and commands seen so far allow."""
        for rep in seen.reports[self.seen_reports :]:
            if rep.episode != self.episode:
                continue
            cur = rep.current
            if cur.pour > 0 and cur.status != ACTIVE:
                self._commands(seen, force_until=cur.goal_stamp)
            if cur.pour > 0 and cur.status == SUCCEEDED and cur.pour not in self.pours_done:
                self.pours_done.add(cur.pour)
                self.ended_stamps.append(cur.goal_stamp)
                say(self.args, f"  pour {cur.pour} done: {cur.text}")
            key = (cur.pour, cur.goal_stamp)
            if cur.status == PREEMPTED and key not in self.ends:
                self.ends.add(key)
                self.ended_stamps.append(cur.goal_stamp)
                say(self.args, f"  pour {cur.pour} interrupted: {cur.text}")
            ref = rep.refused
            if ref is not None and (ref.pour, ref.goal_stamp, -1) not in self.ends:
                self.ends.add((ref.pour, ref.goal_stamp, -1))
                self.ended_stamps.append(ref.goal_stamp)
                say(self.args, f"  robot refused a command: {ref.text}")
        self.seen_reports = len(seen.reports)
        self._commands(seen)

    def flush(self, seen: Seen) -> None:
        """Print what is still held back (the episode is over)."""
        self.update(seen)
        self._commands(seen, force_until=math.inf)
