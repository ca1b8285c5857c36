"""The decision logic of the ROS nodes, without ROS.

The nodes (:mod:`~uamcts.ros.planner_node`, :mod:`~uamcts.ros.sim_robot_node`,
:mod:`~uamcts.ros.perception_node`) only move messages in and out; what they accept, refuse,
command and report is decided here, in plain Python that the unit tests drive with a fake
clock. The protocol (``docs/ros.md``):

* **Measurements** (``level``) carry the capture time of their image. The planner refuses a
  level that is not a finite number in ``[0, level_max]``, that has no time stamp, that is
  older than ``max_age`` or that comes from the future, and then holds still until a valid
  one arrives.
* **Targets** (``target_level``) carry the time they were set; a target must lie in
  ``(0, 100)``. A refused target clears the current one: the planner holds still until a
  valid target arrives. A target applies to the robot's current episode only if it was set
  after that episode's reset (so a target left over from an earlier episode never moves the
  robot).
* **Commands** (``pour_command``) carry the time stamp of the measurement they were planned
  from. The robot executes a command only when idle, with a finite action inside its limits,
  planned from a measurement taken after its last report and not older than its own
  ``max_command_age``; so a command is executed at most once, and never one planned from a
  level that a later pour has made wrong.
* **Robot reports** (``pour_status``, latched) name the episode's reset goal
  (``episode/E/pour/0``, stamped with the reset time), the last accepted goal
  (``episode/E/pour/K``, stamped with its command's stamp; ACTIVE while executing, then
  SUCCEEDED, ABORTED on a fault, PREEMPTED if the robot was restarted during it) and, if the
  last command was refused, that one (REJECTED, with the reason). The planner plans only
  from a measurement taken after the robot's last report.

Each of these rules holds across restarts: every node's state can be rebuilt from the
latched report, the latched target and the next measurement.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from uamcts._validation import check_int, check_real
from uamcts.engine.registry import get_planner_spec
from uamcts.pouring.plant import DEFAULT_ALPHA_GRID, DEFAULT_D_GRID
from uamcts.pouring.task import MDE_KINDS

__all__ = [
    "ABORTED",
    "ACTIVE",
    "ERROR",
    "OK",
    "PREEMPTED",
    "REJECTED",
    "STALE",
    "SUCCEEDED",
    "WARN",
    "Command",
    "Event",
    "GoalReport",
    "InputRefused",
    "PerceptionCore",
    "PerceptionResult",
    "PlanOutcome",
    "PlannerCore",
    "PlannerSettings",
    "RobotCore",
    "RobotReport",
    "bgr_to_image_fields",
    "check_command",
    "check_level",
    "check_target",
    "format_goal_id",
    "image_to_bgr",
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

FUTURE_TOLERANCE_S = 0.5
"""A stamp up to this much later than the receiver's clock is accepted (clock jitter between
processes); later ones are refused as coming from the future."""

_STAMP_EPS = 1e-6


class InputRefused(ValueError):
    """An input message that a node refuses; the message is the logged reason."""


def same_stamp(a: float, b: float) -> bool:
    """Whether two time stamps (s) are the same stamp (up to float round-off)."""
    return abs(a - b) < _STAMP_EPS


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
    follow the protocol (module docstring)."""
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
    value: Any, stamp: Any, now: float, *, max_age: float, level_max: float = 115.0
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
    """The robot's acceptance test of a pour command (module docstring); returns the action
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
    if t <= settled_at + _STAMP_EPS:
        raise InputRefused(
            "command planned from a measurement taken before the robot's last report "
            f"({settled_at - t:.2f} s earlier): the level it assumed is out of date"
        )
    return a, dd


# -- the planner -------------------------------------------------------------------------------
@dataclass(frozen=True)
class PlannerSettings:
    """The planner node's parameters (ROS parameters ``~name``, ``docs/ros.md``).

    ``iterations = 0`` and ``seconds = 0`` mean "no limit of that kind"; at least one must be
    set. ``model_file``: a GP model file (``GPModel.save``), ``"oracle"`` for the noise-free
    plant (simulation only), or ``""`` to fit a GP at start-up on ``train_size`` simulated
    pours of data seed ``data_seed``. Actions are the grid points (0.25 rad, 0.1 s) inside
    ``[alpha_min, alpha_max] x [d_min, d_max]``.
    """

    planner: str = "ua-mcts-1"
    seconds: float = 0.5
    iterations: int = 0
    h: float = 10.0
    tau: float = 0.1
    w: float = 2.0
    c_uct: float = math.sqrt(2.0)
    model_file: str = ""
    data_seed: int = 0
    train_size: int = 40
    c: float = 2.5
    n_max: int = 8
    mde: str = "variance"
    max_actions: int = 10
    alpha_min: float = DEFAULT_ALPHA_GRID[0]
    alpha_max: float = DEFAULT_ALPHA_GRID[-1]
    d_min: float = DEFAULT_D_GRID[0]
    d_max: float = DEFAULT_D_GRID[-1]
    max_age: float = 1.0
    level_max: float = 115.0
    seed: int = 0
    command_timeout: float = 30.0
    max_rejections: int = 3

    def __post_init__(self) -> None:
        def put(name: str, value: Any) -> None:
            object.__setattr__(self, name, value)

        get_planner_spec(self.planner)
        put("seconds", check_real("seconds", self.seconds, low=0.0, high=600.0))
        put("iterations", check_int("iterations", self.iterations, low=0))
        if self.seconds == 0.0 and self.iterations == 0:
            raise ValueError("a budget is required: set seconds > 0 and/or iterations > 0")
        put("h", check_real("h", self.h, low=0.0))
        put("tau", check_real("tau", self.tau, low=0.0, low_open=True))
        put("w", check_real("w", self.w, low=0.0))
        put("c_uct", check_real("c_uct", self.c_uct, low=0.0, low_open=True))
        if not isinstance(self.model_file, str):
            raise TypeError(f"model_file must be a string, got {self.model_file!r}")
        put("data_seed", check_int("data_seed", self.data_seed, low=0))
        put("train_size", check_int("train_size", self.train_size, low=2, high=1000))
        put("c", check_real("c", self.c, low=0.0, high=50.0, low_open=True))
        put("n_max", check_int("n_max", self.n_max, low=0))
        if self.mde not in MDE_KINDS:
            raise ValueError(f"mde must be one of {', '.join(MDE_KINDS)}; got {self.mde!r}")
        put("max_actions", check_int("max_actions", self.max_actions, low=1))
        for name in ("alpha_min", "alpha_max"):
            put(name, check_real(name, getattr(self, name), low=0.0, high=math.pi))
        for name in ("d_min", "d_max"):
            put(name, check_real(name, getattr(self, name), low=0.0, high=30.0))
        if not self.alpha_min <= self.alpha_max:
            raise ValueError(f"alpha_min ({self.alpha_min:g}) must be <= alpha_max")
        if not self.d_min <= self.d_max:
            raise ValueError(f"d_min ({self.d_min:g}) must be <= d_max")
        if not self.alphas or not self.durations:
            raise ValueError(
                f"no grid action lies inside alpha [{self.alpha_min:g}, {self.alpha_max:g}] "
                f"rad x d [{self.d_min:g}, {self.d_max:g}] s (grid: alpha "
                f"{list(DEFAULT_ALPHA_GRID)}, d {DEFAULT_D_GRID[0]:g}..{DEFAULT_D_GRID[-1]:g})"
            )
        put("max_age", check_real("max_age", self.max_age, low=0.0, low_open=True))
        put("level_max", check_real("level_max", self.level_max, low=1.0, high=1000.0))
        put("seed", check_int("seed", self.seed, low=0))
        put(
            "command_timeout",
            check_real("command_timeout", self.command_timeout, low=0.0, low_open=True),
        )
        put("max_rejections", check_int("max_rejections", self.max_rejections, low=1))

    @property
    def alphas(self) -> tuple[float, ...]:
        """The tilts of the grid inside the limits."""
        return tuple(a for a in DEFAULT_ALPHA_GRID if self.alpha_min <= a <= self.alpha_max)

    @property
    def durations(self) -> tuple[float, ...]:
        """The hold durations of the grid inside the limits."""
        return tuple(d for d in DEFAULT_D_GRID if self.d_min <= d <= self.d_max)

    def within_limits(self, alpha: float, d: float) -> bool:
        """Whether ``(alpha, d)`` is finite and inside the configured limits."""
        return (
            math.isfinite(alpha)
            and math.isfinite(d)
            and self.alpha_min <= alpha <= self.alpha_max
            and self.d_min <= d <= self.d_max
        )

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_params(cls, get: Callable[[str, Any], Any]) -> PlannerSettings:
        """Settings from a parameter getter ``get(name, default)`` (``rospy.get_param`` of
        the private names)."""
        defaults = cls()
        return cls(**{name: get(name, getattr(defaults, name)) for name in cls.names()})


@dataclass(frozen=True)
class PlanOutcome:
    """A planner's decision for one level: the action and what it expected."""

    alpha: float
    d: float
    predicted_level: float = math.nan
    mde: float = math.nan
    iterations: int = 0
    elapsed_s: float = 0.0


PlanFn = Callable[[float], PlanOutcome]
PlanFactory = Callable[[PlannerSettings, float, int], PlanFn]
"""``factory(settings, x_ref, episode)`` returns the decision function of an episode."""


@dataclass(frozen=True)
class Command:
    """A pour command the planner publishes."""

    alpha: float
    d: float
    stamp: float
    level: float
    episode: int
    pour: int
    plan: PlanOutcome


@dataclass(frozen=True)
class Event:
    """Something a node logs: a diagnostic level and a message."""

    level: int
    message: str


class PlannerCore:
    """The planner node's decisions (module docstring).

    Feed it with :meth:`on_target`, :meth:`on_level`, :meth:`on_report` (or
    :meth:`on_bad_report`); :meth:`step` decides whether to command a pour now. Every method
    returns the events to log. ``clock()`` gives the current time (s, the stamps' clock).
    """

    def __init__(
        self,
        settings: PlannerSettings,
        plan_factory: PlanFactory,
        clock: Callable[[], float],
    ) -> None:
        self.settings = settings
        self._factory = plan_factory
        self._clock = clock
        self._plan_fn: PlanFn | None = None
        self._plan_key: tuple[float, int] | None = None
        self.target: tuple[float, float] | None = None
        self.report: RobotReport | None = None
        self.report_error: str | None = None
        self.level: tuple[float, float] | None = None
        self.pending: Command | None = None
        self.pending_since = 0.0
        self.rejections = 0
        self.state = "waiting"
        self.message = "starting"
        self.diag_level = OK
        self.last_refusal = ""
        self.episode_changed = False
        self.last_command: Command | None = None
        self.done: tuple[int, float, float] | None = None
        """``(episode, target stamp, final level)`` once the goal was reached: the planner
        stays done for that episode and target (noise in later measurements must not
        trigger another pour)."""

    # -- inputs ---------------------------------------------------------------------------------
    def configure(self, settings: PlannerSettings) -> None:
        """New settings (takes effect at the next decision)."""
        self.settings = settings
        self._plan_fn = None
        self._plan_key = None

    def on_target(self, value: Any, stamp: Any) -> list[Event]:
        now = self._clock()
        try:
            v = check_target(value, stamp, now)
        except InputRefused as exc:
            self.target = None
            self.last_refusal = f"refused target: {exc}"
            return [Event(WARN, f"{self.last_refusal}; holding still until a valid target")]
        self.target = (v, float(stamp))
        return [Event(OK, f"target {v:.2f} % (tolerance {self.settings.c:g})")]

    def on_level(self, value: Any, stamp: Any) -> list[Event]:
        now = self._clock()
        s = self.settings
        try:
            v = check_level(value, stamp, now, max_age=s.max_age, level_max=s.level_max)
        except InputRefused as exc:
            self.level = None
            self.last_refusal = f"refused measurement: {exc}"
            return [Event(WARN, f"{self.last_refusal}; holding still")]
        self.level = (v, float(stamp))
        return []

    def on_bad_report(self, reason: str) -> list[Event]:
        self.report = None
        self.report_error = f"refused robot report: {reason}"
        self.last_refusal = self.report_error
        return [Event(WARN, f"{self.report_error}; holding still")]

    def on_report(self, report: RobotReport) -> list[Event]:
        events: list[Event] = []
        prev = self.report
        self.report = report
        self.report_error = None
        if prev is None or (report.episode, report.episode_start) != (
            prev.episode,
            prev.episode_start,
        ):
            if prev is not None:
                events.append(Event(OK, f"episode {report.episode} started (robot reset)"))
            self.pending = None
            self.rejections = 0
            self._plan_fn = None
            self._plan_key = None
            self.episode_changed = True
        p = self.pending
        cur = report.current
        if p is not None:
            if report.refused is not None and same_stamp(report.refused.goal_stamp, p.stamp):
                self.pending = None
                self.rejections += 1
                events.append(Event(WARN, f"robot refused pour {p.pour}: {report.refused.text}"))
            elif cur.pour > 0 and same_stamp(cur.goal_stamp, p.stamp):
                self.pending = None
        if cur.pour > 0 and (prev is None or prev.current != cur):
            if cur.status == SUCCEEDED:
                self.rejections = 0
            elif cur.status == PREEMPTED:
                events.append(
                    Event(
                        WARN,
                        f"pour {cur.pour} was interrupted ({cur.text}); planning again from "
                        "the next measurement",
                    )
                )
            elif cur.status == ABORTED:
                events.append(Event(ERROR, f"robot fault in pour {cur.pour}: {cur.text}"))
        return events

    # -- decision ------------------------------------------------------------------------------
    def _set(self, state: str, message: str, level: int = OK) -> None:
        self.state, self.message, self.diag_level = state, message, level

    def _plan_fn_for(self, x_ref: float, episode: int) -> PlanFn:
        key = (x_ref, episode)
        if self._plan_fn is None or self._plan_key != key:
            self._plan_fn = self._factory(self.settings, x_ref, episode)
            self._plan_key = key
        return self._plan_fn

    def step(self) -> tuple[Command | None, list[Event]]:
        """Decide: the command to publish now (or ``None``) and the events to log."""
        s = self.settings
        events: list[Event] = []
        now = self._clock()
        r = self.report
        if r is None:
            if self.report_error:
                self._set("waiting", self.report_error, WARN)
            else:
                self._set("waiting", "waiting for the robot's report (pour_status)")
            return None, events
        if r.faulted:
            self._set(
                "paused",
                f"robot fault in episode {r.episode}, pour {r.current.pour}: {r.current.text}; "
                "waiting for a reset",
                ERROR,
            )
            return None, events
        p = self.pending
        if p is not None:
            if now - self.pending_since <= s.command_timeout:
                self._set("commanded", f"pour {p.pour} sent, waiting for the robot")
                return None, events
            events.append(
                Event(
                    WARN,
                    f"no answer from the robot to pour {p.pour} in {s.command_timeout:g} s; "
                    "planning again from the next measurement",
                )
            )
            self.pending = None
        if r.busy:
            self._set("executing", f"robot executing pour {r.current.pour}")
            return None, events
        if self.target is None:
            self._set("waiting", "waiting for a target (target_level)")
            return None, events
        x_ref, t_stamp = self.target
        if t_stamp < r.episode_start:
            self._set(
                "waiting",
                f"waiting for a target for episode {r.episode} (the last one predates its reset)",
            )
            return None, events
        if self.level is None:
            self._set("waiting", "waiting for a measurement (level)")
            return None, events
        level, l_stamp = self.level
        if l_stamp <= r.stamp + _STAMP_EPS:
            self._set("waiting", "waiting for a measurement taken after the robot's last report")
            return None, events
        age = now - l_stamp
        if age > s.max_age:
            self.level = None
            self._set(
                "waiting",
                f"the last measurement is {age:.2f} s old (max age {s.max_age:g} s); waiting "
                "for a fresh one",
                WARN,
            )
            return None, events
        if self.done is not None and self.done[:2] == (r.episode, t_stamp):
            self._set("done", self._done_message(self.done[2], x_ref, r.n_pours))
            return None, events
        if level >= x_ref - s.c:
            self.done = (r.episode, t_stamp, level)
            msg = self._done_message(level, x_ref, r.n_pours)
            if self.state != "done":
                events.append(Event(OK, msg))
            self._set("done", msg)
            return None, events
        if r.n_pours >= s.max_actions:
            msg = (
                f"action limit: {r.n_pours} pours (max_actions {s.max_actions}), level "
                f"{level:.2f} % below {x_ref - s.c:.2f} %"
            )
            if self.state != "limit":
                events.append(Event(WARN, msg))
            self._set("limit", msg, WARN)
            return None, events
        if self.rejections >= s.max_rejections:
            self._set(
                "paused",
                f"the robot refused {self.rejections} commands in a row (last: "
                f"{r.refused.text if r.refused else '?'}); waiting for a reset",
                ERROR,
            )
            return None, events
        outcome = self._plan_fn_for(x_ref, r.episode)(level)
        self.level = None  # one decision per measurement
        alpha, d = float(outcome.alpha), float(outcome.d)
        if not s.within_limits(alpha, d):
            events.append(
                Event(
                    ERROR,
                    f"planner proposed alpha {alpha!r}, d {d!r}, outside the limits alpha "
                    f"[{s.alpha_min:g}, {s.alpha_max:g}] d [{s.d_min:g}, {s.d_max:g}]; "
                    "not published",
                )
            )
            self._set("waiting", "refused the planner's action; waiting for a measurement", ERROR)
            return None, events
        cmd = Command(alpha, d, l_stamp, level, r.episode, r.n_pours + 1, outcome)
        self.pending = cmd
        self.pending_since = self._clock()
        self.last_command = cmd
        self._set(
            "commanded",
            f"pour {cmd.pour}: alpha {alpha:.2f} rad, d {d:.2f} s from level {level:.2f} %",
        )
        return cmd, events

    def _done_message(self, level: float, x_ref: float, n_pours: int) -> str:
        s = self.settings
        return (
            f"goal reached: level {level:.2f} % >= {x_ref - s.c:.2f} % (target "
            f"{x_ref:.2f} +- {s.c:g} %) after {n_pours} pours"
        )

    def values(self) -> dict[str, str]:
        """Key values for the node's diagnostic status."""
        r = self.report
        out = {
            "state": self.state,
            "episode": "" if r is None else str(r.episode),
            "pours": "" if r is None else str(r.n_pours),
            "target": "" if self.target is None else f"{self.target[0]:.4f}",
            "level": "" if self.level is None else f"{self.level[0]:.4f}",
            "last_refusal": self.last_refusal,
            "planner": self.settings.planner,
        }
        if self.state == "done" and self.done is not None:
            out["final_level"] = f"{self.done[2]:.4f}"
        return out


# -- the robot ---------------------------------------------------------------------------------
def _goal_list(g: GoalReport | None) -> list[Any] | None:
    return None if g is None else [g.episode, g.pour, g.status, g.text, g.goal_stamp]


def _goal_from(v: Any) -> GoalReport:
    episode, pour, status, text, stamp = v
    return GoalReport(int(episode), int(pour), int(status), str(text), float(stamp))


@dataclass
class RobotCore:
    """The robot node's bookkeeping: the episode, the goals, what to accept and report.

    ``settled_at`` is the time of the last change of the current goal that ended it (reset,
    completion, fault, interruption); a command must be planned from a later measurement.
    """

    alpha_range: tuple[float, float]
    d_range: tuple[float, float]
    max_command_age: float
    clock: Callable[[], float]
    episode: int = 0
    reset_goal: GoalReport | None = None
    current: GoalReport | None = None
    refused: GoalReport | None = None
    stamp: float = 0.0
    settled_at: float = 0.0

    def __post_init__(self) -> None:
        if self.current is None:
            self._new_episode(self.episode, "ready: full bottle, empty container")

    def _new_episode(self, episode: int, text: str) -> None:
        now = self.clock()
        self.episode = episode
        self.reset_goal = GoalReport(episode, 0, SUCCEEDED, text, now)
        self.current = self.reset_goal
        self.refused = None
        self.stamp = now
        self.settled_at = now

    @property
    def goal(self) -> GoalReport:
        """The current goal (the reset until a pour is accepted)."""
        assert self.current is not None
        return self.current

    @property
    def busy(self) -> bool:
        return self.goal.status == ACTIVE

    @property
    def n_pours(self) -> int:
        return self.report().n_pours

    def report(self) -> RobotReport:
        assert self.reset_goal is not None
        return RobotReport(self.stamp, self.reset_goal, self.goal, self.refused)

    def reset(self) -> None:
        """A new episode (full bottle, empty container)."""
        if self.busy:
            raise InputRefused("cannot reset while executing a pour")
        self._new_episode(self.episode + 1, "reset: full bottle, empty container")

    def accept(self, alpha: Any, d: Any, stamp: Any) -> tuple[float, float]:
        """Accept a command (the goal becomes ACTIVE) or raise :class:`InputRefused` (the
        refusal is recorded in the report)."""
        now = self.clock()
        try:
            a, dd = check_command(
                alpha,
                d,
                stamp,
                now,
                alpha_range=self.alpha_range,
                d_range=self.d_range,
                max_age=self.max_command_age,
                settled_at=self.settled_at,
                busy=self.busy,
            )
        except InputRefused as exc:
            try:
                goal_stamp = float(stamp)
            except (TypeError, ValueError):
                goal_stamp = 0.0
            if not math.isfinite(goal_stamp):
                goal_stamp = 0.0
            pour = self.goal.pour if self.busy else self.n_pours + 1
            self.refused = GoalReport(self.episode, pour, REJECTED, str(exc), goal_stamp)
            self.stamp = now
            raise
        self.current = GoalReport(
            self.episode, self.n_pours + 1, ACTIVE, f"executing alpha {a:g}, d {dd:g}", float(stamp)
        )
        self.refused = None
        self.stamp = now
        return a, dd

    def finish(self, status: int, text: str) -> None:
        """End the current goal with ``status`` (SUCCEEDED, ABORTED or PREEMPTED)."""
        if status not in (SUCCEEDED, ABORTED, PREEMPTED):
            raise ValueError(f"a goal ends SUCCEEDED, ABORTED or PREEMPTED, got {status!r}")
        if not self.busy:
            raise ValueError("no pour is being executed")
        now = self.clock()
        self.current = replace(self.goal, status=status, text=str(text))
        self.stamp = now
        self.settled_at = now

    def restarted(self) -> bool:
        """After a restart from saved state: a pour that was ACTIVE is reported PREEMPTED
        (it was not completed; the simulated world is as before it). Returns whether one
        was."""
        if self.busy:
            self.finish(
                PREEMPTED,
                "interrupted: the robot node restarted during this pour; nothing was poured",
            )
            return True
        return False

    def to_dict(self) -> dict[str, Any]:
        return {
            "episode": self.episode,
            "reset": _goal_list(self.reset_goal),
            "current": _goal_list(self.current),
            "refused": _goal_list(self.refused),
            "stamp": self.stamp,
            "settled_at": self.settled_at,
        }

    def load(self, doc: Any) -> None:
        """Restore :meth:`to_dict`; raises :class:`ValueError` for a broken document."""
        try:
            reset = _goal_from(doc["reset"])
            cur = _goal_from(doc["current"])
            ref = None if doc.get("refused") is None else _goal_from(doc["refused"])
            episode = int(doc["episode"])
            stamp = float(doc["stamp"])
            settled = float(doc["settled_at"])
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise ValueError(f"not a saved robot state: {exc!r}") from exc
        if reset.pour != 0 or cur.episode != episode or reset.episode != episode:
            raise ValueError("not a saved robot state: inconsistent goals")
        self.episode = episode
        self.reset_goal, self.current, self.refused = reset, cur, ref
        self.stamp, self.settled_at = stamp, settled


# -- images and perception ---------------------------------------------------------------------
def image_to_bgr(height: Any, width: Any, encoding: Any, step: Any, data: Any) -> np.ndarray:
    """The BGR ``uint8`` array of a ``sensor_msgs/Image`` (``bgr8`` or ``rgb8``), or
    :class:`InputRefused` naming what is broken."""
    try:
        h, w, st = int(height), int(width), int(step)
    except (TypeError, ValueError):
        raise InputRefused("broken image: height, width and step must be integers") from None
    if h < 1 or w < 1:
        raise InputRefused(f"broken image: empty ({w} x {h} pixels)")
    enc = str(encoding).lower()
    if enc not in ("bgr8", "rgb8"):
        raise InputRefused(f"broken image: encoding {encoding!r} (expected bgr8 or rgb8)")
    if st < 3 * w:
        raise InputRefused(f"broken image: step {st} is less than 3 x width ({3 * w})")
    buf = data if isinstance(data, bytes | bytearray | memoryview) else bytes(data)
    if len(buf) != st * h:
        raise InputRefused(
            f"broken image: {len(buf)} bytes of data, expected step x height = {st * h}"
        )
    rows = np.frombuffer(buf, dtype=np.uint8).reshape(h, st)
    img = np.ascontiguousarray(rows[:, : 3 * w].reshape(h, w, 3))
    if enc == "rgb8":
        img = np.ascontiguousarray(img[:, :, ::-1])
    return img


def bgr_to_image_fields(img: np.ndarray) -> tuple[int, int, str, int, bytes]:
    """``(height, width, "bgr8", step, data)`` of a BGR ``uint8`` image."""
    arr = np.ascontiguousarray(img, dtype=np.uint8)
    if arr.ndim != 3 or arr.shape[2] != 3:
        raise ValueError(f"image must have shape (height, width, 3), got {arr.shape}")
    h, w = arr.shape[:2]
    return h, w, "bgr8", 3 * w, arr.tobytes()


@dataclass(frozen=True)
class PerceptionResult:
    """The perception of one image: a level to publish, or ``None`` and the reason."""

    level: float | None
    diag_level: int
    message: str


class PerceptionCore:
    """The perception node's decisions: image -> level, or a reported pause.

    ``meter`` is a calibrated :class:`~uamcts.pouring.perception.LevelMeter` (anything with
    ``measure(image) -> level``). A broken image or one without liquid gives no level (the
    loop pauses: the planner waits for a measurement) and an ERROR status with the reason;
    there is one exception: while nothing has been poured since the reset (no pour of the
    episode completed, none executing or faulted, and the image was taken after the robot's
    last report) the container is known to be empty, and an image without liquid reads 0 %
    (``empty_after_reset``). Levels are clipped to ``[0, level_max]``.
    """

    def __init__(self, meter: Any, *, level_max: float = 115.0, empty_after_reset: bool = True):
        self.meter = meter
        self.level_max = float(level_max)
        self.empty_after_reset = bool(empty_after_reset)
        self.report: RobotReport | None = None

    def on_report(self, report: RobotReport) -> None:
        self.report = report

    def _known_empty(self, stamp: float) -> bool:
        """Nothing has been poured since the reset: no pour completed, none executing or
        faulted (an interrupted pour of the simulated robot pours nothing)."""
        r = self.report
        return (
            self.empty_after_reset
            and r is not None
            and r.n_pours == 0
            and r.current.status in (SUCCEEDED, PREEMPTED)
            and stamp > r.stamp
        )

    def process(
        self, height: Any, width: Any, encoding: Any, step: Any, data: Any, stamp: float
    ) -> PerceptionResult:
        from uamcts.pouring.perception import NoLiquidFound, PerceptionError

        try:
            img = image_to_bgr(height, width, encoding, step, data)
        except InputRefused as exc:
            return PerceptionResult(None, ERROR, str(exc))
        if not math.isfinite(stamp) or stamp <= 0.0:
            return PerceptionResult(None, ERROR, "broken image: no time stamp")
        try:
            level = float(self.meter.measure(img))
        except NoLiquidFound as exc:
            if self._known_empty(stamp):
                return PerceptionResult(0.0, OK, "no liquid seen right after the reset: 0 %")
            return PerceptionResult(None, ERROR, f"no liquid found: {exc}")
        except PerceptionError as exc:
            return PerceptionResult(None, ERROR, f"perception failed: {exc}")
        except (TypeError, ValueError) as exc:
            return PerceptionResult(None, ERROR, f"broken image: {exc}")
        if not math.isfinite(level):
            return PerceptionResult(None, ERROR, f"perception gave a non-finite level {level!r}")
        clipped = min(max(level, 0.0), self.level_max)
        return PerceptionResult(clipped, OK, f"level {clipped:.2f} %")
