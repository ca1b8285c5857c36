"""The loop's protocol: names, status codes, goal ids, robot reports and input checks.

What the nodes exchange and when they refuse an input is described in ``docs/ros.md``
(sections "Topics, services and parameters" and "Protocol"); this module is that description
in code, without ROS, shared by the nodes, the robot client and ``ros-episode``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

__all__ = [
    "ABORTED",
    "ACTIVE",
    "COMMAND_TOPIC",
    "DIAGNOSTICS_TOPIC",
    "ERROR",
    "FUTURE_TOLERANCE_S",
    "IMAGE_TOPIC",
    "JOINT_TOPIC",
    "LEVEL_MAX",
    "LEVEL_NAMES",
    "LEVEL_TOPIC",
    "OK",
    "PENDING",
    "PREEMPTED",
    "REJECTED",
    "RESET_SERVICE",
    "STALE",
    "STAMP_EPS",
    "STATUS_NAMES",
    "STATUS_TOPIC",
    "SUCCEEDED",
    "TARGET_TOPIC",
    "TILT_JOINT",
    "TRUTH_SERVICE",
    "WARN",
    "Event",
    "GoalReport",
    "InputRefused",
    "RobotReport",
    "check_command",
    "check_level",
    "check_target",
    "format_goal_id",
    "parse_goal_id",
    "parse_report",
    "same_stamp",
]

# -- constants --------------------------------------------------------------------------------
# actionlib_msgs/GoalStatus
PENDING, ACTIVE, PREEMPTED, SUCCEEDED, ABORTED, REJECTED = 0, 1, 2, 3, 4, 5
STATUS_NAMES = {
    PENDING: "PENDING",
    ACTIVE: "ACTIVE",
    PREEMPTED: "PREEMPTED",
    SUCCEEDED: "SUCCEEDED",
    ABORTED: "ABORTED",
    REJECTED: "REJECTED",
}
# diagnostic_msgs/DiagnosticStatus
OK, WARN, ERROR, STALE = 0, 1, 2, 3
LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR", STALE: "STALE"}

# topic and service names, relative to the nodes' namespace (docs/ros.md)
TARGET_TOPIC = "target_level"
LEVEL_TOPIC = "level"
COMMAND_TOPIC = "pour_command"
STATUS_TOPIC = "pour_status"
IMAGE_TOPIC = "camera/image_raw"
JOINT_TOPIC = "robot_state"
DIAGNOSTICS_TOPIC = "diagnostics"
RESET_SERVICE = "sim_robot/reset"
TRUTH_SERVICE = "sim_robot/ground_truth"
TILT_JOINT = "bottle_tilt"

LEVEL_MAX = 115.0
"""Default highest level (%) of a measurement: the planner refuses, the perception clips above."""

FUTURE_TOLERANCE_S = 0.5
"""A stamp up to this much later than the receiver's clock is accepted (clock jitter between
processes); later ones are refused as coming from the future."""

STAMP_EPS = 1e-6
"""Two stamps closer than this (s) are the same stamp."""


class InputRefused(ValueError):
    """An input message that a node refuses; the message is the logged reason."""


@dataclass(frozen=True)
class Event:
    """Something a node logs: a diagnostic level (``OK``, ``WARN``, ``ERROR``) and a message."""

    level: int
    message: str


def same_stamp(a: float, b: float) -> bool:
    """Whether two time stamps (s) are the same stamp (up to float round-off)."""
    return abs(a - b) < STAMP_EPS


# -- goals and robot reports -------------------------------------------------------------------
_GOAL_RE = re.compile(r"^episode/(\d+)/pour/(\d+)$")


def format_goal_id(episode: int, pour: int) -> str:
    """``"episode/E/pour/K"``: pour ``K`` (1, 2, ...) of episode ``E``; ``K = 0`` is the
    episode's reset."""
    return f"episode/{int(episode)}/pour/{int(pour)}"


def parse_goal_id(text: str) -> tuple[int, int]:
    """``(episode, pour)`` of a goal id; raises :class:`InputRefused` for another string."""
    m = _GOAL_RE.match(str(text))
    if m is None:
        raise InputRefused(f"goal id {text!r} is not of the form 'episode/E/pour/K'")
    return int(m.group(1)), int(m.group(2))


@dataclass(frozen=True)
class GoalReport:
    """One goal in a robot report: pour ``pour`` of ``episode`` (0 = the reset)."""

    episode: int
    pour: int
    status: int
    text: str
    goal_stamp: float

    @property
    def status_name(self) -> str:
        return STATUS_NAMES.get(self.status, str(self.status))


@dataclass(frozen=True)
class RobotReport:
    """What the robot last said (``pour_status``), parsed.

    ``stamp`` is when the robot sent it, ``reset`` the episode's reset goal (its stamp is when
    the reset was done), ``current`` the last accepted goal (the reset until a pour is
    accepted) and ``refused`` the last refused command, if the robot refused one since.
    """

    stamp: float
    reset: GoalReport
    current: GoalReport
    refused: GoalReport | None = None

    @property
    def episode(self) -> int:
        return self.current.episode

    @property
    def episode_start(self) -> float:
        """When the episode's reset was done."""
        return self.reset.goal_stamp

    @property
    def busy(self) -> bool:
        """The robot is executing a pour."""
        return self.current.status == ACTIVE

    @property
    def faulted(self) -> bool:
        """The last goal ended in a fault (ABORTED): the loop pauses until a reset."""
        return self.current.status == ABORTED

    @property
    def n_pours(self) -> int:
        """Pours completed in the episode."""
        c = self.current
        return c.pour if c.status == SUCCEEDED else max(c.pour - 1, 0)

    def entries(self) -> list[GoalReport]:
        """The goals of the report in message order: reset goal, current goal (if a pour),
        refused command (if any)."""
        out = [self.reset]
        if self.current.pour != 0:
            out.append(self.current)
        if self.refused is not None:
            out.append(self.refused)
        return out


def parse_report(stamp: float, entries: Sequence[tuple[str, float, int, str]]) -> RobotReport:
    """Parse a ``pour_status`` message given as its header stamp and its goals
    ``(goal id, goal stamp, status, text)``; raises :class:`InputRefused` if it does not
    follow the protocol (``docs/ros.md``)."""
    if not math.isfinite(stamp) or stamp <= 0.0:
        raise InputRefused(f"robot report without a valid time stamp ({stamp!r})")
    if not entries:
        raise InputRefused("robot report with an empty status list")
    reset: GoalReport | None = None
    current: GoalReport | None = None
    refused: GoalReport | None = None
    for goal_id, goal_stamp, status, text in entries:
        episode, pour = parse_goal_id(goal_id)
        if status not in STATUS_NAMES:
            raise InputRefused(f"robot report with an unknown status {status!r} for {goal_id}")
        g = GoalReport(episode, pour, int(status), str(text), float(goal_stamp))
        if status == REJECTED:
            refused = g
        elif pour == 0:
            reset = g
        elif current is None or pour > current.pour:
            current = g
    if reset is None:
        raise InputRefused("robot report without the episode's reset goal (pour 0)")
    if current is None:
        current = reset
    if current.episode != reset.episode or (refused and refused.episode != reset.episode):
        raise InputRefused("robot report mixing goals of different episodes")
    return RobotReport(float(stamp), reset, current, refused)


# -- input checks ------------------------------------------------------------------------------
def _check_stamp(what: str, stamp: Any, now: float, max_age: float | None) -> float:
    try:
        t = float(stamp)
    except (TypeError, ValueError):
        raise InputRefused(f"{what} has no usable time stamp ({stamp!r})") from None
    if not math.isfinite(t) or t <= 0.0:
        raise InputRefused(f"{what} has no time stamp (header.stamp is {t:g})")
    if t > now + FUTURE_TOLERANCE_S:
        raise InputRefused(f"{what} is stamped {t - now:.2f} s in the future (clocks out of sync?)")
    if max_age is not None and now - t > max_age:
        raise InputRefused(f"{what} is stale: {now - t:.2f} s old (max age {max_age:g} s)")
    return t


def _finite(what: str, value: Any) -> float:
    if isinstance(value, bool):
        raise InputRefused(f"{what} must be a number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputRefused(f"{what} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise InputRefused(f"{what} is not a finite number ({v!r})")
    return v


def check_level(
    value: Any, stamp: Any, now: float, *, max_age: float, level_max: float = LEVEL_MAX
) -> float:
    """A measured level (%) that may be planned from, or :class:`InputRefused`."""
    v = _finite("level", value)
    if not 0.0 <= v <= level_max:
        raise InputRefused(f"level {v:g} % is outside [0, {level_max:g}] %")
    _check_stamp(f"level {v:g} %", stamp, now, max_age)
    return v


def check_target(value: Any, stamp: Any, now: float) -> float:
    """A target level (%) in ``(0, 100)``, or :class:`InputRefused`."""
    v = _finite("target", value)
    if not 0.0 < v < 100.0:
        raise InputRefused(f"target {v:g} % is outside (0, 100) %")
    _check_stamp(f"target {v:g} %", stamp, now, None)
    return v


def check_command(
    alpha: Any,
    d: Any,
    stamp: Any,
    now: float,
    *,
    alpha_range: tuple[float, float],
    d_range: tuple[float, float],
    max_age: float,
    settled_at: float,
    busy: bool,
) -> tuple[float, float]:
    """The robot's acceptance test of a pour command (``docs/ros.md``); returns the action
    or raises :class:`InputRefused`."""
    if busy:
        raise InputRefused("the robot is executing another pour")
    a = _finite("alpha", alpha)
    dd = _finite("d", d)
    if not alpha_range[0] <= a <= alpha_range[1]:
        raise InputRefused(
            f"alpha {a:g} rad is outside the limits [{alpha_range[0]:g}, {alpha_range[1]:g}]"
        )
    if not d_range[0] <= dd <= d_range[1]:
        raise InputRefused(f"d {dd:g} s is outside the limits [{d_range[0]:g}, {d_range[1]:g}]")
    t = _check_stamp("command", stamp, now, max_age)
    if t <= settled_at + STAMP_EPS:
        raise InputRefused(
            "command planned from a measurement taken before the robot's last report "
            f"({settled_at - t:.2f} s earlier): the level it assumed is out of date"
        )
    return a, dd
