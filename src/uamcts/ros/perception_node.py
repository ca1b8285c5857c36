"""The perception node: camera images -> measured levels, with the paper's LevelMeter.

Run: ``python -m uamcts.ros.perception_node [__name:=perception] [_meter:=simulated ...]``.

The node moves messages and builds the meter (:func:`build_meter`: ``~meter`` ``simulated``
or ``manual``); what it publishes is :class:`~uamcts.ros.perception_core.PerceptionCore`'s.
Topics and parameters: ``docs/ros.md``.
"""

from __future__ import annotations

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
)
from uamcts.ros.perception_core import NO_LIQUID_GRACE_S, PerceptionCore
from uamcts.ros.protocol import (
    ERROR,
    IMAGE_TOPIC,
    LEVEL_MAX,
    LEVEL_TOPIC,
    OK,
    STATUS_TOPIC,
    WARN,
    Event,
    InputRefused,
)

__all__ = ["build_meter", "main"]


def build_meter(get: Any) -> Any:
    """The LevelMeter the parameters describe (``~meter`` and the ``manual`` meter's
    parameters in ``docs/ros.md``)."""
    from uamcts.pouring.perception import LevelMeter

    kind = str(get("meter", "simulated"))
    if kind == "simulated":
        from uamcts.pouring.camera import nominal_meter

        return nominal_meter()
    if kind != "manual":
        raise ValueError(f"meter must be 'simulated' or 'manual', got {kind!r}")
    ar_full = get("ar_full", None)
    if ar_full is None:
        raise ValueError("meter 'manual' needs ~ar_full (the full container's aspect ratio)")
    return LevelMeter(
        get("roi", None),
        get("hsv_low", None),
        get("hsv_high", None),
        get("blur_ksize", 5),
        ar_full,
        ar_empty=get("ar_empty", 0.0),
        min_area=get("min_area", 0.0),
    )


def main(argv: Sequence[str] | None = None) -> int:
    ros, get = start_node("perception", argv)
    rospy = ros.rospy
    try:
        meter = build_meter(get)
        core = PerceptionCore(
            meter,
            level_max=float(get("level_max", LEVEL_MAX)),
            empty_after_reset=bool(get("empty_after_reset", True)),
            no_liquid_grace=float(get("no_liquid_grace", NO_LIQUID_GRACE_S)),
        )
    except (ImportError, TypeError, ValueError) as exc:
        rospy.logfatal(f"cannot set up the level meter: {exc}")
        return 2
    rospy.loginfo(f"level meter ready: {meter!r}")
    lock = threading.Lock()
    log = LogThrottle(ros)
    name = rospy.get_name()
    gm = ros.geometry_msgs
    level_pub = rospy.Publisher(LEVEL_TOPIC, gm.PointStamped, queue_size=5)
    diag_pub = diagnostics_publisher(ros)
    state: dict[str, Any] = {
        "level": OK,
        "message": "waiting for images",
        "count": 0,
        "failures": 0,
        "at": 0.0,
    }

    def publish_diag() -> None:
        values = {
            "images": state["count"],
            "failures": state["failures"],
            "last_level": state.get("last_level", ""),
        }
        diag_pub.publish(
            diagnostic_array(ros, name, int(state["level"]), str(state["message"]), values)
        )
        state["at"] = time.monotonic()

    def on_status(msg: Any) -> None:
        try:
            report = report_from_msg(msg)
        except InputRefused as exc:
            log(Event(WARN, f"ignoring a malformed robot report: {exc}"))
            return
        with lock:
            core.on_report(report)

    def show(result: Any, header: Any = None) -> None:
        """Publish ``result`` (a level, or why there is none) and its status; with the
        lock held, so that the status published last is the latest."""
        changed = (result.diag_level, result.level is None) != (
            state["level"],
            state.get("paused", False),
        ) or (result.level is None and result.message != state["message"])
        if result.level is None:
            state["failures"] = int(state["failures"]) + 1
            paused = result.diag_level >= ERROR
            what = "loop paused, no level published" if paused else "no level yet"
            log(Event(int(result.diag_level), f"{what}: {result.message}"))
        else:
            out = gm.PointStamped()
            out.header = header
            out.point.x, out.point.y, out.point.z = 0.0, 0.0, result.level
            level_pub.publish(out)
            state["last_level"] = f"{result.level:.4f}"
            if state.get("paused"):
                log(Event(OK, "images usable again: publishing levels"))
        state["level"], state["message"] = result.diag_level, result.message
        state["paused"] = result.level is None
        if changed or time.monotonic() - float(state["at"]) >= 1.0:
            publish_diag()

    def on_image(msg: Any) -> None:
        with lock:
            result = core.process(
                msg.height, msg.width, msg.encoding, msg.step, msg.data, stamp_of(msg)
            )
            state["count"] = int(state["count"]) + 1
            show(result, msg.header)

    rospy.Subscriber(STATUS_TOPIC, ros.actionlib_msgs.GoalStatusArray, on_status, queue_size=10)
    rospy.Subscriber(IMAGE_TOPIC, ros.sensor_msgs.Image, on_image, queue_size=1, buff_size=1 << 24)
    publish_diag()
    while not rospy.is_shutdown():
        with lock:
            late = core.overdue(rospy.get_time())
            if late is not None:
                show(late)
            elif time.monotonic() - float(state["at"]) >= 1.0:
                publish_diag()
        time.sleep(0.1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
