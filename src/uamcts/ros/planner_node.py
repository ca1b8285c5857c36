"""The planner node: measured level + target -> the next pour ``(alpha, d)``.

Run: ``python -m uamcts.ros.planner_node [__name:=planner] [_planner:=ua-mcts-1 ...]``.

The node moves messages; its parameters are the fields of
:class:`~uamcts.ros.settings.PlannerSettings` (read at start and again at each new episode
or target) and its decisions are :class:`~uamcts.ros.planner_core.PlannerCore`'s. Topics and
parameters: ``docs/ros.md``.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Sequence
from typing import Any

from uamcts.ros._node import (
    LogThrottle,
    diagnostic_array,
    diagnostics_publisher,
    report_from_msg,
    stamp_of,
    start_node,
    to_time,
)
from uamcts.ros.planner_core import PlannerCore
from uamcts.ros.planning import load_model, make_plan_fn
from uamcts.ros.protocol import (
    COMMAND_TOPIC,
    LEVEL_TOPIC,
    STATUS_TOPIC,
    TARGET_TOPIC,
    InputRefused,
)
from uamcts.ros.settings import PlannerSettings

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    ros, get = start_node("planner", argv)
    rospy = ros.rospy
    try:
        settings = PlannerSettings.from_params(get)
    except (TypeError, ValueError) as exc:
        rospy.logfatal(f"invalid planner parameters: {exc}")
        return 2
    t0 = time.perf_counter()
    try:
        load_model(settings)
    except (OSError, ValueError) as exc:
        rospy.logfatal(f"cannot load the model: {exc}")
        return 2
    rospy.loginfo(
        f"planner {settings.planner}, budget {settings.budget} per decision, model "
        f"{settings.model_file or '(fitted)'} "
        f"ready in {time.perf_counter() - t0:.2f} s; limits alpha [{settings.alpha_min:g}, "
        f"{settings.alpha_max:g}] rad, d [{settings.d_min:g}, {settings.d_max:g}] s"
    )
    core = PlannerCore(settings, make_plan_fn, clock=rospy.get_time)
    done = get("done", None)
    if isinstance(done, list) and len(done) == 3:
        try:
            core.done = (int(done[0]), float(done[1]), float(done[2]))
        except (TypeError, ValueError):
            core.done = None
    lock = threading.Lock()
    log = LogThrottle(ros)
    gm = ros.geometry_msgs
    name = rospy.get_name()

    cmd_pub = rospy.Publisher(COMMAND_TOPIC, gm.Vector3Stamped, queue_size=1)
    diag_pub = diagnostics_publisher(ros)
    reload = {"wanted": False}

    def on_target(msg: Any) -> None:
        with lock:
            events = core.on_target(msg.point.z, stamp_of(msg))
            if core.target is not None:
                reload["wanted"] = True
        for e in events:
            log(e)

    def on_level(msg: Any) -> None:
        with lock:
            events = core.on_level(msg.point.z, stamp_of(msg))
        for e in events:
            log(e)

    def on_status(msg: Any) -> None:
        try:
            report = report_from_msg(msg)
        except InputRefused as exc:
            with lock:
                events = core.on_bad_report(str(exc))
        else:
            with lock:
                events = core.on_report(report)
        for e in events:
            log(e)

    rospy.Subscriber(TARGET_TOPIC, gm.PointStamped, on_target, queue_size=5)
    rospy.Subscriber(LEVEL_TOPIC, gm.PointStamped, on_level, queue_size=1)
    rospy.Subscriber(STATUS_TOPIC, ros.actionlib_msgs.GoalStatusArray, on_status, queue_size=10)

    def publish_status(extra: dict[str, str] | None = None) -> None:
        values = core.values()
        if extra:
            values.update(extra)
        diag_pub.publish(diagnostic_array(ros, name, core.diag_level, core.message, values))

    last_key: tuple[str, str, str] | None = None
    last_diag = 0.0
    last_done = core.done
    # Give subscribers a moment to connect before the first decision (a restarted planner
    # has its inputs within milliseconds, and a command sent before the robot is connected
    # would be lost), and never command while no robot listens.
    settle_until = time.monotonic() + float(get("startup_delay", 1.0))
    rate = rospy.Rate(50)
    while not rospy.is_shutdown():
        if time.monotonic() < settle_until or cmd_pub.get_num_connections() == 0:
            if time.monotonic() - last_diag >= 1.0:
                diag_pub.publish(
                    diagnostic_array(
                        ros, name, 0, "starting: waiting for a robot on pour_command", core.values()
                    )
                )
                last_diag = time.monotonic()
            try:
                rate.sleep()
            except rospy.ROSInterruptException:
                break
            continue
        with lock:
            if core.episode_changed or reload["wanted"]:
                core.episode_changed = False
                reload["wanted"] = False
                try:
                    new = PlannerSettings.from_params(get)
                    if new != core.settings:
                        load_model(new)
                        core.configure(new)
                        rospy.loginfo("planner parameters reloaded")
                except (OSError, TypeError, ValueError) as exc:
                    rospy.logerr(f"invalid planner parameters, keeping the old ones: {exc}")
            cmd, events = core.step()
        for e in events:
            log(e)
        extra = None
        if cmd is not None:
            s = core.settings
            # belt and braces: nothing outside the configured limits is ever published
            if s.within_limits(cmd.alpha, cmd.d):
                msg = gm.Vector3Stamped()
                msg.header.stamp = to_time(ros, cmd.stamp)
                msg.header.frame_id = ""
                msg.vector.x, msg.vector.y, msg.vector.z = cmd.alpha, cmd.d, 0.0
                cmd_pub.publish(msg)
                p = cmd.plan
                extra = {
                    "command_stamp": f"{cmd.stamp:.9f}",
                    "command_pour": str(cmd.pour),
                    "alpha": f"{cmd.alpha:.6g}",
                    "d": f"{cmd.d:.6g}",
                    "level_before": f"{cmd.level:.4f}",
                    "predicted_level": f"{p.predicted_level:.4f}",
                    "mde": f"{p.mde:.6g}" if math.isfinite(p.mde) else "nan",
                    "iterations": str(p.iterations),
                    "elapsed_s": f"{p.elapsed_s:.4f}",
                }
                rospy.loginfo(core.message)
            else:  # pragma: no cover - PlannerCore checks the same limits
                rospy.logerr(f"refusing to publish out-of-limit action {cmd.alpha}, {cmd.d}")
        if core.done != last_done:
            last_done = core.done
            if core.done is not None:
                rospy.set_param("~done", list(core.done))
        now = time.monotonic()
        key = (core.state, core.message, core.last_refusal)
        if extra is not None or key != last_key or now - last_diag >= 1.0:
            publish_status(extra)
            last_key, last_diag = key, now
        try:
            rate.sleep()
        except rospy.ROSInterruptException:
            break
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
