"""A :class:`~uamcts.pouring.robot.Robot` that drives a robot node over ROS.

:class:`RosRobot` publishes pour commands on ``pour_command`` and waits for the robot's report
on ``pour_status`` and for the next measurement on ``level`` (``docs/ros.md``). It is a
:class:`~uamcts.pouring.episode.PourExecutor`, so
:func:`~uamcts.pouring.episode.run_episode` runs an episode through ROS unchanged::

    from uamcts.ros.client import RosRobot
    with RosRobot("/uamcts") as robot:
        result = run_episode(planner, task, robot, plant_seed=3)

Each command is stamped with the measurement it follows (the last level :meth:`measure`
returned), so the robot refuses it if a pour happened in between. The simulated robot's
``~reset`` and ``~ground_truth`` services give the reset and the true levels; against a
robot without them (``reset_service=None`` / ``truth_service=None``) ``reset`` only waits for
a measurement and the true levels are ``nan``.
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections.abc import Callable
from typing import Any, TypeVar

from uamcts.pouring.plant import DEFAULT_ALPHA_GRID, DEFAULT_D_GRID, SeedLike
from uamcts.pouring.robot import PourCompletion, Robot, RobotFault
from uamcts.ros.protocol import (
    ABORTED,
    ACTIVE,
    COMMAND_TOPIC,
    DIAGNOSTICS_TOPIC,
    ERROR,
    LEVEL_TOPIC,
    PREEMPTED,
    REJECTED,
    RESET_SERVICE,
    STATUS_TOPIC,
    SUCCEEDED,
    TRUTH_SERVICE,
    InputRefused,
    RobotReport,
    check_level,
    same_stamp,
)
from uamcts.ros.runtime import RosModules, import_ros

__all__ = ["RosRobot", "join_name"]

T = TypeVar("T")


def join_name(namespace: str, name: str) -> str:
    """``namespace/name`` with exactly one slash (``""`` or ``"/"`` is the root)."""
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    return f"{ns}/{name.lstrip('/')}"


class RosRobot(Robot):
    """A robot node reached over ROS (see the module docstring).

    Parameters
    ----------
    namespace:
        Namespace of the loop's topics and services (``"/uamcts"`` in the launch file).
    alpha_range, d_range:
        The robot's action limits; commands outside are refused here, before publishing.
    timeout:
        Seconds to wait for the robot to finish a pour (its report), and for a reset.
    measure_timeout:
        Seconds to wait for a fresh measurement.
    max_age:
        Oldest measurement (s) :meth:`measure` accepts.
    reset_service, truth_service:
        Service names relative to ``namespace`` (``None``: the robot has none).
    init_node:
        Call ``rospy.init_node`` (anonymous, without signal handlers) if this process is not
        a node yet.
    """

    def __init__(
        self,
        namespace: str = "/uamcts",
        *,
        alpha_range: tuple[float, float] = (DEFAULT_ALPHA_GRID[0], DEFAULT_ALPHA_GRID[-1]),
        d_range: tuple[float, float] = (DEFAULT_D_GRID[0], DEFAULT_D_GRID[-1]),
        timeout: float = 60.0,
        measure_timeout: float = 10.0,
        max_age: float = 1.0,
        reset_service: str | None = RESET_SERVICE,
        truth_service: str | None = TRUTH_SERVICE,
        init_node: bool = True,
        node_name: str = "uamcts_robot_client",
    ) -> None:
        ros = import_ros()
        self._ros: RosModules = ros
        rospy = ros.rospy
        if init_node and not rospy.core.is_initialized():
            rospy.init_node(node_name, anonymous=True, disable_signals=True)
        self._ns = namespace
        self._alpha_range = (float(alpha_range[0]), float(alpha_range[1]))
        self._d_range = (float(d_range[0]), float(d_range[1]))
        self.timeout = float(timeout)
        self.measure_timeout = float(measure_timeout)
        self.max_age = float(max_age)
        self._reset_name = None if reset_service is None else join_name(namespace, reset_service)
        self._truth_name = None if truth_service is None else join_name(namespace, truth_service)
        self._cond = threading.Condition()
        self._levels: list[tuple[float, float]] = []
        self._report: RobotReport | None = None
        self._report_error = ""
        self._perception_error = ""
        self._last_read: tuple[float, float] | None = None
        gm = ros.geometry_msgs
        self._pub = rospy.Publisher(
            join_name(namespace, COMMAND_TOPIC), gm.Vector3Stamped, queue_size=1
        )
        self._subs = [
            rospy.Subscriber(
                join_name(namespace, LEVEL_TOPIC), gm.PointStamped, self._on_level, queue_size=5
            ),
            rospy.Subscriber(
                join_name(namespace, STATUS_TOPIC),
                ros.actionlib_msgs.GoalStatusArray,
                self._on_status,
                queue_size=10,
            ),
            rospy.Subscriber(
                join_name(namespace, DIAGNOSTICS_TOPIC),
                ros.diagnostic_msgs.DiagnosticArray,
                self._on_diag,
                queue_size=20,
            ),
        ]

    # -- callbacks ---------------------------------------------------------------------------
    def _on_level(self, msg: Any) -> None:
        with self._cond:
            self._levels.append((float(msg.point.z), float(msg.header.stamp.to_sec())))
            del self._levels[:-20]
            self._cond.notify_all()

    def _on_status(self, msg: Any) -> None:
        from uamcts.ros._node import report_from_msg

        with self._cond:
            try:
                self._report = report_from_msg(msg)
                self._report_error = ""
            except InputRefused as exc:
                self._report_error = str(exc)
            self._cond.notify_all()

    def _on_diag(self, msg: Any) -> None:
        for st in msg.status:
            if st.name.endswith("/perception"):
                with self._cond:
                    self._perception_error = st.message if st.level >= ERROR else ""

    def _wait(self, fn: Callable[[], T | None], timeout: float) -> T | None:
        """Wait until ``fn()`` (called under the lock) is not ``None``, at most ``timeout``."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                value = fn()
                if value is not None:
                    return value
                left = deadline - time.monotonic()
                if left <= 0 or self._ros.rospy.is_shutdown():
                    return None
                self._cond.wait(min(left, 0.1))

    # -- the Robot interface -----------------------------------------------------------------
    @property
    def alpha_range(self) -> tuple[float, float]:
        return self._alpha_range

    @property
    def d_range(self) -> tuple[float, float]:
        return self._d_range

    @property
    def report(self) -> RobotReport | None:
        """The robot's last report."""
        with self._cond:
            return self._report

    def _service(self, name: str, timeout: float) -> Any:
        rospy = self._ros.rospy
        try:
            rospy.wait_for_service(name, timeout=timeout)
            proxy = rospy.ServiceProxy(name, self._ros.std_srvs.Trigger)
            return proxy()
        except (rospy.ROSException, rospy.ServiceException) as exc:
            raise RobotFault("unavailable", f"service {name}: {exc}") from exc

    def reset(self, seed: SeedLike = None) -> float:
        """Call the robot's reset service (after setting its ``~seed`` parameter to ``seed``,
        an int, if given), wait for the new episode's report and return a fresh
        measurement."""
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int)):
            raise TypeError(f"seed must be None or an int for a ROS robot, got {seed!r}")
        if self._reset_name is not None:
            if seed is not None:
                self._ros.rospy.set_param(self._reset_name.rsplit("/", 1)[0] + "/seed", seed)
            self._wait(lambda: self._report, min(self.timeout, 5.0))  # the latched report
            with self._cond:
                old = None if self._report is None else self._report.episode
            before = self._ros.rospy.get_time()
            resp = self._service(self._reset_name, self.timeout)
            if not resp.success:
                raise RobotFault("rejected", f"reset refused: {resp.message}")

            def started() -> RobotReport | None:
                r = self._report
                if r is None:
                    return None
                new = r.episode != old if old is not None else r.episode_start >= before - 1.0
                return r if new else None

            if self._wait(started, self.timeout) is None:
                raise RobotFault("timeout", "no report of the new episode after the reset")
        self._last_read = None
        return self.measure()

    def _fresh(self) -> tuple[float, float] | None:
        r = self._report
        if r is None:
            return None
        now = self._ros.rospy.get_time()
        for value, stamp in reversed(self._levels):
            if stamp <= r.stamp:
                break
            if self._last_read is not None and stamp <= self._last_read[1]:
                break
            try:
                check_level(value, stamp, now, max_age=self.max_age)
            except InputRefused:
                continue
            return value, stamp
        return None

    def measure(self) -> float:
        """The first valid level measured after the robot's last report and after the last
        one returned; raises :class:`RobotFault` (``"unavailable"``) if none comes within
        ``measure_timeout`` (the reason names the perception's error, if it reports one)."""
        got = self._wait(self._fresh, self.measure_timeout)
        if got is None:
            with self._cond:
                why = self._perception_error or self._report_error
            raise RobotFault(
                "unavailable",
                f"no fresh measurement in {self.measure_timeout:g} s"
                + (f" (perception: {why})" if why else ""),
            )
        self._last_read = got
        return got[0]

    def execute(self, alpha: float, d: float) -> PourCompletion:
        a, dd = self.check_action(alpha, d)
        with self._cond:
            read = self._last_read
            r = self._report
        if read is None or r is None or read[1] <= r.stamp:
            self.measure()
            read = self._last_read
        assert read is not None
        rospy = self._ros.rospy
        deadline = time.monotonic() + min(self.timeout, 10.0)
        while self._pub.get_num_connections() == 0:
            if time.monotonic() > deadline:
                raise RobotFault(
                    "unavailable", "no robot subscribes to pour_command", alpha=a, d=dd
                )
            time.sleep(0.05)
        msg = self._ros.geometry_msgs.Vector3Stamped()
        msg.header.stamp = rospy.Time.from_sec(read[1])
        msg.vector.x, msg.vector.y, msg.vector.z = a, dd, 0.0
        stamp = read[1]
        self._pub.publish(msg)

        def answer() -> tuple[int, str, int] | None:
            r = self._report
            if r is None:
                return None
            if r.refused is not None and same_stamp(r.refused.goal_stamp, stamp):
                return (REJECTED, r.refused.text, r.refused.pour)
            c = r.current
            if c.pour > 0 and same_stamp(c.goal_stamp, stamp) and c.status != ACTIVE:
                return (c.status, c.text, c.pour)
            return None

        got = self._wait(answer, self.timeout)
        if got is None:
            raise RobotFault("timeout", f"no report in {self.timeout:g} s", alpha=a, d=dd)
        status, text, pour = got
        if status == REJECTED:
            raise RobotFault("rejected", text, alpha=a, d=dd)
        if status == ABORTED:
            raise RobotFault("aborted", text, alpha=a, d=dd)
        if status == PREEMPTED:
            raise RobotFault("aborted", f"interrupted: {text}", alpha=a, d=dd)
        if status != SUCCEEDED:  # pragma: no cover - the protocol has no other end
            raise RobotFault("aborted", f"unexpected status {status}: {text}", alpha=a, d=dd)
        measured = self.measure()
        truth = self.ground_truth()
        hist = truth.get("history", []) if truth else []
        rec = hist[pour - 1] if 0 < pour <= len(hist) else {}
        return PourCompletion(
            alpha=a,
            d=dd,
            measured_level_pct=measured,
            true_level_pct=float(rec.get("true_level_pct", math.nan)),
            duration_s=float(rec.get("duration_s", math.nan)),
            poured_ml=float(rec.get("poured_ml", math.nan)),
            spilled_ml=float(rec.get("spilled_ml", math.nan)),
            pour_index=pour,
        )

    def ground_truth(self) -> dict[str, Any] | None:
        """The simulated robot's hidden state (``~ground_truth``), or ``None`` without it."""
        if self._truth_name is None:
            return None
        resp = self._service(self._truth_name, min(self.timeout, 10.0))
        try:
            doc = json.loads(resp.message)
        except ValueError as exc:
            raise RobotFault("unavailable", f"ground truth is not JSON: {exc}") from exc
        return doc if isinstance(doc, dict) else None

    def close(self) -> None:
        for s in self._subs:
            s.unregister()
        self._pub.unregister()
        self._subs = []
