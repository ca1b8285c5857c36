"""The simulated robot node: executes pours on the plant, publishes camera images and state.

Run: ``python -m uamcts.ros.sim_robot_node [__name:=sim_robot] [_time_scale:=1.0 ...]``.

The node moves messages and runs the simulated world (plant, camera, ``~state_file`` for
restarts); what it accepts and reports is :class:`~uamcts.ros.robot_core.RobotCore`'s.
Topics, services and parameters: ``docs/ros.md``.
"""

from __future__ import annotations

import json
import os
import tempfile
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from uamcts.pouring.plant import PlantConfig, PouringPlant
from uamcts.pouring.robot import RobotFault, SimulatedRobot
from uamcts.ros._node import (
    LogThrottle,
    diagnostic_array,
    diagnostics_publisher,
    report_to_msg,
    stamp_of,
    start_node,
)
from uamcts.ros.images import bgr_to_image_fields
from uamcts.ros.protocol import (
    ABORTED,
    COMMAND_TOPIC,
    ERROR,
    IMAGE_TOPIC,
    JOINT_TOPIC,
    OK,
    STATUS_TOPIC,
    SUCCEEDED,
    TILT_JOINT,
    WARN,
    Event,
    InputRefused,
)
from uamcts.ros.robot_core import RobotCore

__all__ = ["CAMERA_FAULTS", "main"]

CAMERA_FAULTS = ("", "none", "no_liquid", "broken")


def _write_json(path: Path, doc: dict[str, Any]) -> None:
    """Write ``doc`` to ``path`` atomically (a reader sees the old or the new file)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            json.dump(doc, fh)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _tilt_at(t: float, alpha: float, d: float, omega: float) -> float:
    """Tilt (rad) at time ``t`` of the motion ``0 -> alpha -> hold d -> 0`` at ``omega``."""
    up = alpha / omega
    if t <= up:
        return omega * t
    if t <= up + d:
        return alpha
    return max(alpha - omega * (t - up - d), 0.0)


def _time_scale(value: Any, default: float) -> float:
    """``~time_scale`` (re-read at every pour), or ``default`` if it is not in [0, 100]."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        return default
    return v if 0.0 <= v <= 100.0 else default


def main(argv: Sequence[str] | None = None) -> int:
    ros, get = start_node("sim_robot", argv)
    rospy = ros.rospy
    try:
        from uamcts._validation import check_int, check_real

        time_scale = check_real("time_scale", get("time_scale", 1.0), low=0.0, high=100.0)
        camera_rate = check_real("camera_rate", get("camera_rate", 5.0), low=0.1, high=60.0)
        state_rate = check_real("state_rate", get("state_rate", 10.0), low=0.1, high=200.0)
        max_age = check_real("max_command_age", get("max_command_age", 5.0), low=0.0, low_open=True)
        camera_seed = check_int("camera_seed", get("camera_seed", 0), low=0)
        state_file = str(get("state_file", ""))
        cfg = PlantConfig()
    except (TypeError, ValueError) as exc:
        rospy.logfatal(f"invalid sim_robot parameters: {exc}")
        return 2
    if state_file == "auto":
        import rospkg

        state_file = os.path.join(rospkg.get_ros_home(), "uamcts_sim_robot.json")
    from uamcts.pouring.camera import CameraConfig, CameraSimulator

    camera = CameraSimulator(CameraConfig.for_receiver(cfg.receiver), seed=camera_seed)
    robot = SimulatedRobot(PouringPlant(cfg, seed=0))
    core = RobotCore(robot.alpha_range, robot.d_range, max_age, clock=rospy.get_time)
    lock = threading.Lock()
    log = LogThrottle(ros)
    name = rospy.get_name()
    path = Path(state_file) if state_file else None

    def save() -> None:
        if path is not None:
            _write_json(path, {"core": core.to_dict(), "world": robot.snapshot()})

    if path is not None and path.exists():
        try:
            doc = json.loads(path.read_text())
            robot.restore_snapshot(doc["world"])
            core.load(doc["core"])
        except (OSError, ValueError, KeyError, TypeError) as exc:
            rospy.logwarn(f"ignoring the saved state {path}: {exc}; starting a fresh world")
            robot = SimulatedRobot(PouringPlant(cfg, seed=0))
            core = RobotCore(robot.alpha_range, robot.d_range, max_age, clock=rospy.get_time)
        else:
            if core.restarted():
                rospy.logwarn(f"resumed with {core.goal.text}")
            rospy.loginfo(
                f"resumed episode {core.episode} after {core.n_pours} pours from {path} "
                f"(level {robot.true_level_pct:.2f} %)"
            )
    save()

    sm, gm = ros.sensor_msgs, ros.geometry_msgs
    status_pub = rospy.Publisher(
        STATUS_TOPIC, ros.actionlib_msgs.GoalStatusArray, queue_size=10, latch=True
    )
    image_pub = rospy.Publisher(IMAGE_TOPIC, sm.Image, queue_size=1)
    joint_pub = rospy.Publisher(JOINT_TOPIC, sm.JointState, queue_size=10)
    diag_pub = diagnostics_publisher(ros)
    queue: list[tuple[float, float, float]] = []
    tilt = {"value": 0.0}

    def publish_report() -> None:
        status_pub.publish(report_to_msg(ros, core.report()))

    def publish_diag(level: int, message: str) -> None:
        st = robot.plant.state
        values = {
            "episode": core.episode,
            "pours": core.n_pours,
            "busy": core.busy,
            "goal": f"{core.goal.status_name}: {core.goal.text}",
            "true_level": f"{st.true_level_pct:.4f}",
            "bottle_ml": f"{st.bottle_ml:.2f}",
            "spilled_ml": f"{st.spilled_ml:.2f}",
        }
        diag_pub.publish(diagnostic_array(ros, name, level, message, values))

    def on_command(msg: Any) -> None:
        with lock:
            try:
                a, d = core.accept(msg.vector.x, msg.vector.y, stamp_of(msg))
            except InputRefused as exc:
                event = Event(WARN, f"refused command: {exc}")
            else:
                queue.append((a, d, stamp_of(msg)))
                save()
                event = Event(OK, f"pour {core.goal.pour}: alpha {a:g} rad, d {d:g} s")
            publish_report()
        log(event)

    def on_reset(req: Any) -> Any:
        with lock:
            try:
                core.reset()
            except InputRefused as exc:
                return ros.std_srvs.TriggerResponse(success=False, message=str(exc))
            seed_param = get("seed", -1)
            try:
                seed = int(seed_param)
            except (TypeError, ValueError):
                seed = -1
            ss = np.random.SeedSequence([seed] if seed >= 0 else [2**31, core.episode])
            robot.reset(seed=np.random.default_rng(ss))
            queue.clear()
            save()
            publish_report()
            text = f"episode {core.episode}: full bottle, empty container"
        rospy.loginfo(text)
        return ros.std_srvs.TriggerResponse(success=True, message=text)

    def on_truth(req: Any) -> Any:
        with lock:
            st = robot.plant.state
            doc = {
                "episode": core.episode,
                "n_pours": core.n_pours,
                "busy": core.busy,
                "true_level_pct": st.true_level_pct,
                "bottle_ml": st.bottle_ml,
                "received_ml": st.received_ml,
                "spilled_ml": st.spilled_ml,
                "history": [c.to_dict() for c in robot.history],
            }
        return ros.std_srvs.TriggerResponse(success=True, message=json.dumps(doc))

    rospy.Subscriber(COMMAND_TOPIC, gm.Vector3Stamped, on_command, queue_size=5)
    rospy.Service("~reset", ros.std_srvs.Trigger, on_reset)
    rospy.Service("~ground_truth", ros.std_srvs.Trigger, on_truth)
    publish_report()
    publish_diag(OK, "ready")

    def publish_joint() -> None:
        js = sm.JointState()
        js.header.stamp = rospy.Time.now()
        js.name = [TILT_JOINT]
        js.position = [tilt["value"]]
        joint_pub.publish(js)

    def publish_image() -> None:
        fault = str(get("camera_fault", "") or "")
        if fault not in CAMERA_FAULTS:
            log(Event(WARN, f"unknown camera_fault {fault!r} (use one of {CAMERA_FAULTS})"))
            fault = ""
        with lock:  # the capture time: the level and its stamp belong together
            level = robot.true_level_pct
            stamp = rospy.Time.now()
        img = camera.render(0.0 if fault == "no_liquid" else level)
        h, w, enc, step, data = bgr_to_image_fields(img)
        msg = sm.Image()
        msg.header.stamp = stamp
        msg.header.frame_id = "camera"
        msg.height, msg.width, msg.encoding, msg.step = h, w, enc, step
        msg.is_bigendian = 0
        msg.data = data[: len(data) // 2] if fault == "broken" else data
        image_pub.publish(msg)

    def execute(a: float, d: float) -> None:
        t0 = time.monotonic()
        try:
            with lock:
                done = robot.execute(a, d)
        except RobotFault as exc:
            with lock:
                core.finish(ABORTED, exc.reason)
                save()
                publish_report()
            log(Event(ERROR, f"pour {core.goal.pour} aborted: {exc.reason}"))
            publish_diag(ERROR, f"fault: {exc.reason}")
            return
        omega = robot.plant.config.angular_speed_rad_s
        scale = _time_scale(get("time_scale", time_scale), time_scale)
        duration = done.duration_s * scale
        step = 1.0 / state_rate
        while not rospy.is_shutdown():
            t = time.monotonic() - t0
            if t >= duration:
                break
            tilt["value"] = _tilt_at(t / max(scale, 1e-9), a, d, omega)
            publish_joint()
            time.sleep(min(step, max(duration - t, 0.0)))
        if rospy.is_shutdown():
            return  # the pour is not saved: a restart reports it PREEMPTED
        tilt["value"] = 0.0
        publish_joint()
        with lock:
            core.finish(
                SUCCEEDED,
                f"poured {done.poured_ml:.1f} ml in {done.duration_s:.2f} s (simulated)",
            )
            save()
            publish_report()
        rospy.loginfo(f"pour {done.pour_index} done: {core.goal.text}")
        publish_diag(OK, f"pour {done.pour_index} done")

    cam_period = 1.0 / camera_rate
    state_period = 1.0 / state_rate
    next_cam = next_state = next_diag = time.monotonic()
    while not rospy.is_shutdown():
        with lock:
            job = queue.pop(0) if queue else None
        if job is not None:
            execute(job[0], job[1])
            continue
        now = time.monotonic()
        if now >= next_cam:
            publish_image()
            next_cam = max(next_cam + cam_period, now)
        if now >= next_state:
            publish_joint()
            next_state = max(next_state + state_period, now)
        if now >= next_diag:
            with lock:
                faulted = core.goal.status == ABORTED
            publish_diag(ERROR if faulted else OK, core.goal.text)
            next_diag = now + 1.0
        wait = min(next_cam, next_state, next_diag) - time.monotonic()
        time.sleep(min(max(wait, 0.0), 0.02))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
