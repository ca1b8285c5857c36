"""A ROS probe for tests/test_ros_integration.py (not a test module itself).

``python tests/ros_probe.py SCENARIO NAMESPACE`` joins the running master as a node, feeds
one node of the loop with test input, records what it answers and prints one JSON object.
Every wait is bounded; the process exits by itself.
"""

from __future__ import annotations

import contextlib
import json
import math
import sys
import time
from typing import Any

from uamcts.pouring.plant import DEFAULT_ALPHA_GRID, DEFAULT_D_GRID
from uamcts.ros._node import report_from_msg, report_to_msg
from uamcts.ros.client import join_name
from uamcts.ros.images import bgr_to_image_fields
from uamcts.ros.protocol import SUCCEEDED, InputRefused
from uamcts.ros.robot_core import RobotCore
from uamcts.ros.runtime import import_ros

ros = import_ros()
rospy = ros.rospy
gm = ros.geometry_msgs

LIMITS = ((DEFAULT_ALPHA_GRID[0], DEFAULT_ALPHA_GRID[-1]), (DEFAULT_D_GRID[0], DEFAULT_D_GRID[-1]))


def wait(pred: Any, timeout: float) -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        v = pred()
        if v:
            return v
        time.sleep(0.02)
    return None


def stamped(value: float, stamp: float | None) -> Any:
    msg = gm.PointStamped()
    msg.header.stamp = rospy.Time(0) if stamp is None else rospy.Time.from_sec(stamp)
    msg.point.z = value
    return msg


class Recorder:
    """Records commands, levels, robot reports and diagnostics of one namespace."""

    def __init__(self, ns: str) -> None:
        self.commands: list[tuple[float, float, float]] = []
        self.levels: list[tuple[float, float]] = []
        self.reports: list[Any] = []
        self.diags: list[tuple[str, int, str, dict[str, str], float]] = []
        self.logs: list[tuple[str, int, str]] = []
        from rosgraph_msgs.msg import Log

        rospy.Subscriber("/rosout", Log, self._log, queue_size=100)
        rospy.Subscriber(join_name(ns, "pour_command"), gm.Vector3Stamped, self._cmd)
        rospy.Subscriber(join_name(ns, "level"), gm.PointStamped, self._level)
        rospy.Subscriber(
            join_name(ns, "pour_status"), ros.actionlib_msgs.GoalStatusArray, self._status
        )
        rospy.Subscriber(
            join_name(ns, "diagnostics"), ros.diagnostic_msgs.DiagnosticArray, self._diag
        )

    def _cmd(self, m: Any) -> None:
        self.commands.append((m.header.stamp.to_sec(), m.vector.x, m.vector.y))

    def _level(self, m: Any) -> None:
        self.levels.append((m.point.z, m.header.stamp.to_sec()))

    def _status(self, m: Any) -> None:
        with contextlib.suppress(InputRefused):
            self.reports.append(report_from_msg(m))

    def _log(self, m: Any) -> None:
        self.logs.append((m.name, int(m.level), m.msg))

    def _diag(self, m: Any) -> None:
        for s in m.status:
            values = {kv.key: kv.value for kv in s.values}
            self.diags.append((s.name, int(s.level), s.message, values, time.monotonic()))

    def seen(self, leaf: str) -> bool:
        return any(d[0].endswith("/" + leaf) for d in self.diags)


def connected(*pubs: Any) -> bool:
    return all(p.get_num_connections() > 0 for p in pubs)


# -- the planner node ----------------------------------------------------------------------------
def planner(ns: str) -> dict[str, Any]:
    rec = Recorder(ns)
    status = rospy.Publisher(
        join_name(ns, "pour_status"), ros.actionlib_msgs.GoalStatusArray, queue_size=5, latch=True
    )
    target = rospy.Publisher(join_name(ns, "target_level"), gm.PointStamped, queue_size=10)
    level = rospy.Publisher(join_name(ns, "level"), gm.PointStamped, queue_size=10)
    up = wait(lambda: rec.seen("planner") and connected(status, target, level), 30.0)
    if not up:
        return {"error": "planner node not up"}
    robot = RobotCore(LIMITS[0], LIMITS[1], 5.0, clock=rospy.get_time)
    status.publish(report_to_msg(ros, robot.report()))
    time.sleep(0.3)

    def now() -> float:
        return rospy.get_time()

    def send(pub: Any, value: float, stamp: float | None, pause: float = 0.15) -> None:
        pub.publish(stamped(value, stamp))
        time.sleep(pause)

    send(target, 150.0, now())  # refused: outside (0, 100)
    send(level, 10.0, now())
    send(level, 10.0, now())
    send(target, math.nan, now())  # refused
    send(level, 10.0, now())
    send(level, math.nan, now())  # refused: NaN (and forgets the valid level before it)
    send(target, 50.0, now())  # valid from here on
    send(level, 10.0, now() - 5.0)  # refused: stale (max_age 1 s)
    send(level, 200.0, now())  # refused: outside [0, 115]
    send(level, -3.0, now())  # refused
    send(level, 10.0, None)  # refused: no time stamp
    send(level, 10.0, now() + 10.0)  # refused: from the future
    time.sleep(0.5)
    before_valid = list(rec.commands)
    valid = now()
    send(level, 10.0, valid, 0.0)
    got = wait(lambda: rec.commands, 15.0)
    first = rec.commands[0] if got else None
    # while the command is pending and then executing, fresh levels move nothing
    send(level, 11.0, now())
    if first is not None:
        robot.accept(first[1], first[2], first[0])
        status.publish(report_to_msg(ros, robot.report()))
        time.sleep(0.2)
        send(level, 12.0, now())
        robot.finish(SUCCEEDED, "probe: done")
        status.publish(report_to_msg(ros, robot.report()))
        time.sleep(0.3)
    send(level, 60.0, now())  # >= 47.5: goal reached
    done = wait(lambda: [d for d in rec.diags if d[3].get("state") == "done"], 5.0)
    time.sleep(0.3)
    send(level, 46.0, now())  # noise below the goal after it was reached: still done
    time.sleep(0.5)
    refusals = sorted({d[3].get("last_refusal", "") for d in rec.diags} - {""})
    logged = [msg for name, lvl, msg in rec.logs if name.endswith("/planner") and lvl >= 4]
    return {
        "logged_warnings": logged,
        "commands_before_valid": before_valid,
        "valid_stamp": valid,
        "commands": rec.commands,
        "refusals": refusals,
        "done": bool(done),
        "final_state": rec.diags[-1][3].get("state") if rec.diags else None,
    }


# -- the perception node -------------------------------------------------------------------------
def perception(ns: str) -> dict[str, Any]:
    from uamcts.pouring.camera import CameraSimulator

    rec = Recorder(ns)
    status = rospy.Publisher(
        join_name(ns, "pour_status"), ros.actionlib_msgs.GoalStatusArray, queue_size=5, latch=True
    )
    image = rospy.Publisher(join_name(ns, "camera/image_raw"), ros.sensor_msgs.Image, queue_size=5)
    if not wait(lambda: rec.seen("perception") and connected(status, image), 30.0):
        return {"error": "perception node not up"}
    robot = RobotCore(LIMITS[0], LIMITS[1], 5.0, clock=rospy.get_time)
    status.publish(report_to_msg(ros, robot.report()))
    time.sleep(0.3)
    sim = CameraSimulator(None, seed=7)
    results = []

    def show(name: str, level: float, *, fault: str = "") -> None:
        h, w, enc, step, data = bgr_to_image_fields(sim.render(level))
        msg = ros.sensor_msgs.Image()
        stamp = rospy.get_time()
        msg.header.stamp = rospy.Time.from_sec(stamp)
        msg.height, msg.width, msg.encoding, msg.step = h, w, enc, step
        msg.data = data
        if fault == "truncated":
            msg.data = data[:-100]
        elif fault == "mono8":
            msg.encoding = "mono8"
        t0 = time.monotonic()
        image.publish(msg)

        def answer() -> Any:
            lv = [v for v, s in rec.levels if abs(s - stamp) < 1e-6]
            if lv:
                return ("level", lv[0])
            errs = [d for d in rec.diags if d[0].endswith("/perception") and d[4] > t0]
            errs = [d for d in errs if d[1] >= 2]
            return ("error", errs[0][2]) if errs else None

        got = wait(answer, 5.0)
        time.sleep(0.1)
        again = [v for v, s in rec.levels if abs(s - stamp) < 1e-6]
        results.append({"image": name, "answer": got, "levels_for_it": again})

    show("empty after reset", 0.0)
    t = rospy.get_time()
    robot.accept(2.0, 0.5, t)
    robot.finish(SUCCEEDED, "probe: poured")
    status.publish(report_to_msg(ros, robot.report()))
    time.sleep(0.3)
    show("40 %", 40.0)
    show("no liquid after a pour", 0.0)
    show("truncated data", 40.0, fault="truncated")
    show("mono8", 40.0, fault="mono8")
    show("55 %", 55.0)
    return {"results": results}


# -- the robot node ------------------------------------------------------------------------------
def robot(ns: str) -> dict[str, Any]:
    rec = Recorder(ns)
    cmd = rospy.Publisher(join_name(ns, "pour_command"), gm.Vector3Stamped, queue_size=10)
    if not wait(lambda: rec.reports and connected(cmd), 30.0):
        return {"error": "robot node not up"}
    truth_name = join_name(ns, "sim_robot/ground_truth")
    rospy.wait_for_service(truth_name, timeout=10.0)
    truth = rospy.ServiceProxy(truth_name, ros.std_srvs.Trigger)
    # A reset just now, so that a command planned 0.5 s before it is older than the
    # robot's last report but not stale (however long the tests before took).
    reset_name = join_name(ns, "sim_robot/reset")
    rospy.wait_for_service(reset_name, timeout=10.0)
    n_reports = len(rec.reports)
    if not rospy.ServiceProxy(reset_name, ros.std_srvs.Trigger)().success:
        return {"error": "reset refused"}
    if not wait(lambda: len(rec.reports) > n_reports, 10.0):
        return {"error": "no report of the reset"}
    last = rec.reports[-1]
    before = json.loads(truth().message)
    cases = [
        ("older than the last report", 2.0, 0.5, last.stamp - 0.5),
        ("alpha outside the limits", 3.0, 0.5, rospy.get_time()),
        ("d outside the limits", 2.0, 9.0, rospy.get_time()),
        ("alpha NaN", math.nan, 0.5, rospy.get_time()),
        ("stale", 2.0, 0.5, rospy.get_time() - 30.0),
    ]
    out = []
    for name, a, d, stamp in cases:
        m = gm.Vector3Stamped()
        m.header.stamp = rospy.Time.from_sec(stamp)
        m.vector.x, m.vector.y = a, d
        n0 = len(rec.reports)
        cmd.publish(m)

        def refusal(n0: int = n0, stamp: float = stamp) -> Any:
            for r in rec.reports[n0:]:
                if r.refused is not None and abs(r.refused.goal_stamp - stamp) < 1e-6:
                    return r.refused.text
            return None

        out.append({"case": name, "refused": wait(refusal, 5.0)})
    after = json.loads(truth().message)
    return {"cases": out, "before": before, "after": after}


SCENARIOS = {"planner": planner, "perception": perception, "robot": robot}


def main() -> int:
    scenario, ns = sys.argv[1], sys.argv[2]
    rospy.init_node(f"probe_{scenario}", anonymous=True, disable_signals=True)
    try:
        out = SCENARIOS[scenario](ns)
    finally:
        rospy.signal_shutdown("probe done")
    print(json.dumps(out, allow_nan=True))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
