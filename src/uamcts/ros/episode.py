"""``uamcts ros-episode``: run one pouring episode through the ROS loop and print the result.

By default the episode runs through the nodes: the command resets the simulated robot, sets
the target and watches the planner, the robot and the perception until the planner reports
the goal reached or the action limit (or the loop pauses too long, or faults). With
``--local`` it plans in this process instead and drives the robot node with
:class:`~uamcts.ros.client.RosRobot` through the same
:func:`~uamcts.experiments.episode.run_episode` as the simulated experiments. With
``--launch`` it first starts ``sim_loop.launch`` (roslaunch starts a master too if none runs)
and stops it at the end.

Exit status: 0 the goal was reached (true final level within the tolerance), 1 the episode
ended without it, 3 the loop paused, faulted or timed out, 2 a usage error or no ROS.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from uamcts.experiments.episode import EpisodeResult, StepRecord
from uamcts.ros.client import join_name
from uamcts.ros.core import (
    ACTIVE,
    COMMAND_TOPIC,
    DIAGNOSTICS_TOPIC,
    ERROR,
    IMAGE_TOPIC,
    JOINT_TOPIC,
    LEVEL_TOPIC,
    PREEMPTED,
    RESET_SERVICE,
    STATUS_TOPIC,
    SUCCEEDED,
    TARGET_TOPIC,
    TRUTH_SERVICE,
    InputRefused,
    PlannerSettings,
    RobotReport,
    same_stamp,
)
from uamcts.ros.runtime import (
    RosModules,
    RosUnavailableError,
    import_ros,
    launch_dir,
    launch_environment,
    launch_file,
)

__all__ = ["EXIT_CODES", "LoopWatcher", "add_ros_parser", "main"]

EXIT_CODES = {"success": 0, "missed": 1, "usage": 2, "paused": 3, "fault": 3, "timeout": 3}

# command-line option -> (planner parameter, launch argument)
_PLANNER_OPTIONS = {
    "planner": ("planner", "planner"),
    "seconds": ("seconds", "seconds"),
    "iterations": ("iterations", "iterations"),
    "h": ("h", "h"),
    "tau": ("tau", "tau"),
    "w": ("w", "w"),
    "model_file": ("model_file", "model_file"),
    "max_actions": ("max_actions", "max_actions"),
    "c": ("c", "c"),
}


# -- watching the loop --------------------------------------------------------------------------
@dataclass
class _Seen:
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


class LoopWatcher:
    """Subscribes to every topic of the loop and records what it sees (thread-safe)."""

    def __init__(self, ros: RosModules, namespace: str, *, images: bool = True) -> None:
        self._ros = ros
        self.ns = namespace
        self.lock = threading.Lock()
        self.seen = _Seen()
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
        from uamcts.ros._node import report_from_msg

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

    def report(self) -> RobotReport | None:
        with self.lock:
            return self.seen.reports[-1] if self.seen.reports else None

    def close(self) -> None:
        for s in self._subs:
            s.unregister()


# -- the launched loop --------------------------------------------------------------------------
class LaunchedLoop:
    """``roslaunch sim_loop.launch`` as a child process (stopped by :meth:`stop`)."""

    def __init__(self, args: Sequence[str], env: dict[str, str], log_path: str | None) -> None:
        cmd = ["roslaunch", "--no-summary", "--sigint-timeout=5", "--sigterm-timeout=3"]
        cmd += [str(launch_file()), *args]
        self._log = open(log_path, "wb") if log_path else subprocess.DEVNULL  # noqa: SIM115
        try:
            self.proc = subprocess.Popen(
                cmd,
                env=env,
                stdin=subprocess.DEVNULL,
                stdout=self._log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
        except FileNotFoundError as exc:
            raise RosUnavailableError(f"roslaunch not found ({exc}); install ros-core") from exc

    def stop(self, timeout: float = 20.0) -> None:
        p = self.proc
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
            try:
                p.wait(timeout)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(5)
        if hasattr(self._log, "close"):
            self._log.close()


# -- running an episode -------------------------------------------------------------------------
@dataclass
class Outcome:
    outcome: str
    reason: str
    result: EpisodeResult | None
    episode: int | None = None
    wall_s: float = 0.0
    pauses: list[str] = field(default_factory=list)
    truth: dict[str, Any] = field(default_factory=dict)
    """The simulated robot's hidden state at the end (``~ground_truth`` less the history)."""


def _print(args: argparse.Namespace, text: str) -> None:
    """A progress line: on stdout, or on stderr with ``--json`` (stdout is the record)."""
    print(text, file=sys.stderr if args.json else sys.stdout, flush=True)


def _verdict(result: EpisodeResult) -> str:
    """Why an episode that ended is a success or not."""
    r = result
    if r.success:
        return (
            f"true final level {r.final_true_level:.2f} % within {r.x_ref:.2f} +- {r.tolerance:g} %"
        )
    if r.hit_action_limit:
        return f"action limit reached at {r.final_measured_level:.2f} % (measured)"
    if math.isnan(r.final_true_level):
        return "no true level (not a simulated robot?)"
    side = "above" if r.final_true_level > r.x_ref else "below"
    return (
        f"true final level {r.final_true_level:.2f} % is {side} {r.x_ref:.2f} +- {r.tolerance:g} %"
    )


def _wait_for(pred: Any, timeout: float, ros: RosModules, poll: float = 0.05) -> Any:
    deadline = time.monotonic() + timeout
    while True:
        v = pred()
        if v:
            return v
        if time.monotonic() > deadline or ros.rospy.is_shutdown():
            return None
        time.sleep(poll)


def _trigger(ros: RosModules, name: str, timeout: float) -> Any:
    rospy = ros.rospy
    rospy.wait_for_service(name, timeout=timeout)
    return rospy.ServiceProxy(name, ros.std_srvs.Trigger)()


def _planner_overrides(args: argparse.Namespace) -> dict[str, Any]:
    return {
        param: getattr(args, opt)
        for opt, (param, _) in _PLANNER_OPTIONS.items()
        if getattr(args, opt) is not None
    }


def _node_episode(ros: RosModules, args: argparse.Namespace, t0: float) -> Outcome:
    rospy = ros.rospy
    ns = args.ns
    watcher = LoopWatcher(ros, ns)
    target_pub = rospy.Publisher(
        join_name(ns, TARGET_TOPIC), ros.geometry_msgs.PointStamped, queue_size=1, latch=True
    )
    try:
        up = _wait_for(
            lambda: (
                any(n.endswith("/planner") for n in watcher.seen.nodes)
                and any(n.endswith("/perception") for n in watcher.seen.nodes)
                and watcher.report() is not None
            ),
            args.startup_timeout,
            ros,
        )
        if not up:
            return Outcome(
                "timeout",
                f"the loop is not up after {args.startup_timeout:g} s (nodes seen: "
                f"{sorted(watcher.seen.nodes) or 'none'}; robot report: "
                f"{'yes' if watcher.report() else 'no'})",
                None,
            )
        for param, value in _planner_overrides(args).items():
            rospy.set_param(join_name(ns, f"planner/{param}"), value)
        # judge the episode with the planner node's own tolerance and action limit
        if args.c is None:
            args.c = float(rospy.get_param(join_name(ns, "planner/c"), 2.5))
        if args.max_actions is None:
            args.max_actions = int(rospy.get_param(join_name(ns, "planner/max_actions"), 10))
        if args.seed is not None:
            rospy.set_param(join_name(ns, "sim_robot/seed"), int(args.seed))
        old = watcher.report()
        old_episode = None if old is None else old.episode
        try:
            resp = _trigger(ros, join_name(ns, RESET_SERVICE), args.startup_timeout)
        except (rospy.ROSException, rospy.ServiceException) as exc:
            return Outcome("fault", f"reset failed: {exc}", None)
        if not resp.success:
            return Outcome("fault", f"reset refused: {resp.message}", None)

        def new_episode() -> RobotReport | None:
            r = watcher.report()
            return r if r is not None and r.episode != old_episode else None

        rep = _wait_for(new_episode, 10.0, ros)
        if not rep:
            return Outcome("timeout", "no report of the new episode after the reset", None)
        episode = rep.episode
        msg = ros.geometry_msgs.PointStamped()
        msg.header.stamp = rospy.Time.now()
        msg.point.z = float(args.target)
        target_pub.publish(msg)
        _print(args, f"episode {episode}: target {args.target:.2f} % (tolerance {args.c or 2.5:g})")
        return _follow(ros, args, watcher, episode, t0)
    finally:
        watcher.close()
        target_pub.unregister()


#: Seconds a command's line waits for the end of the previous command (its report may
#: arrive after the planner has already sent the next command) before it is printed.
_ORDER_GRACE_S = 2.0


class _Progress:
    """Prints the progress lines of an episode in order: each pour's command before its
    end and after the end of the command before it, every robot report seen (not only
    the latest)."""

    def __init__(self, args: argparse.Namespace, episode: int) -> None:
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

    def _commands(
        self,
        cmds: list[tuple[float, float, float]],
        reports: list[RobotReport],
        plans: dict[str, dict[str, str]],
        force_until: float | None = None,
    ) -> None:
        for n, (stamp, alpha, d) in enumerate(cmds[self.printed_cmds :], start=self.printed_cmds):
            plan = next((v for k, v in plans.items() if same_stamp(float(k), stamp)), {})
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
                    for r in reversed(reports)
                    if r.current.pour > 0 and same_stamp(r.current.goal_stamp, stamp)
                ),
                "?",
            )
            _print(
                self.args,
                f"  pour {pour}: from level {_f(plan.get('level_before')):.2f} %: alpha "
                f"{alpha:.2f} rad, d {d:.2f} s (predicted "
                f"{_f(plan.get('predicted_level')):.2f} %, MDE {_f(plan.get('mde')):.3g}, "
                f"{plan.get('iterations', '?')} iterations)",
            )

    def update(
        self,
        cmds: list[tuple[float, float, float]],
        reports: list[RobotReport],
        plans: dict[str, dict[str, str]],
    ) -> None:
        for rep in reports[self.seen_reports :]:
            if rep.episode != self.episode:
                continue
            cur = rep.current
            if cur.pour > 0 and cur.status != ACTIVE:
                self._commands(cmds, reports, plans, force_until=cur.goal_stamp)
            if cur.pour > 0 and cur.status == SUCCEEDED and cur.pour not in self.pours_done:
                self.pours_done.add(cur.pour)
                self.ended_stamps.append(cur.goal_stamp)
                _print(self.args, f"  pour {cur.pour} done: {cur.text}")
            key = (cur.pour, cur.goal_stamp)
            if cur.status == PREEMPTED and key not in self.ends:
                self.ends.add(key)
                self.ended_stamps.append(cur.goal_stamp)
                _print(self.args, f"  pour {cur.pour} interrupted: {cur.text}")
            ref = rep.refused
            if ref is not None and (ref.pour, ref.goal_stamp, -1) not in self.ends:
                self.ends.add((ref.pour, ref.goal_stamp, -1))
                self.ended_stamps.append(ref.goal_stamp)
                _print(self.args, f"  robot refused a command: {ref.text}")
        self.seen_reports = len(reports)
        self._commands(cmds, reports, plans)

    def flush(
        self,
        cmds: list[tuple[float, float, float]],
        reports: list[RobotReport],
        plans: dict[str, dict[str, str]],
    ) -> None:
        """Print what is still held back (the episode is over)."""
        self.update(cmds, reports, plans)
        self._commands(cmds, reports, plans, force_until=math.inf)


def _follow(
    ros: RosModules, args: argparse.Namespace, watcher: LoopWatcher, episode: int, t0: float
) -> Outcome:
    deadline = time.monotonic() + args.timeout
    progress = _Progress(args, episode)
    paused_since: float | None = None
    pauses: list[str] = []
    ending: tuple[str, str] | None = None
    while time.monotonic() < deadline and not ros.rospy.is_shutdown():
        with watcher.lock:
            seen = watcher.seen
            cmds = list(seen.commands)
            reports = list(seen.reports)
            report = reports[-1] if reports else None
            planner = dict(seen.planner)
            planner_msg, planner_level = seen.planner_message, seen.planner_level
            perception = seen.perception
            plans = dict(seen.plans)

        progress.update(cmds, reports, plans)
        if report is not None and report.episode == episode and report.faulted:
            cur = report.current
            ending = ("fault", f"robot fault in pour {cur.pour}: {cur.text}")
            break
        mine = planner.get("episode") == str(episode)
        state = planner.get("state", "")
        if mine and state in ("done", "limit"):
            time.sleep(0.2)  # the last report may still be on its way
            with watcher.lock:
                progress.flush(list(seen.commands), list(seen.reports), dict(seen.plans))
            _print(args, f"  planner: {planner_msg}")
            ending = ("done", planner_msg)
            break
        reason = ""
        if perception[0] >= ERROR:
            reason = f"perception: {perception[1]}"
        elif (mine and state == "paused") or planner_level >= ERROR:
            reason = f"planner: {planner_msg}"
        now = time.monotonic()
        if reason:
            if paused_since is None:
                paused_since = now
                pauses.append(reason)
                _print(args, f"  paused: {reason}")
            elif now - paused_since > args.pause_timeout:
                ending = ("paused", f"paused for {args.pause_timeout:g} s: {reason}")
                break
        elif paused_since is not None:
            paused_since = None
            _print(args, "  resumed")
        time.sleep(0.05)
    if ending is None:
        ending = ("timeout", f"the episode did not end within {args.timeout:g} s")
    with watcher.lock:
        last = watcher.seen
        progress.flush(list(last.commands), list(last.reports), dict(last.plans))
    result = _collect(ros, args, watcher, episode)
    kind, reason = ending
    if kind == "done":
        kind = "success" if result is not None and result.success else "missed"
        if result is not None:
            reason = _verdict(result)
    return Outcome(kind, reason, result, episode, time.monotonic() - t0, pauses, watcher.truth)


def _f(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def _collect(
    ros: RosModules, args: argparse.Namespace, watcher: LoopWatcher, episode: int
) -> EpisodeResult | None:
    """The episode's record from what was seen and the robot's ground truth."""
    try:
        truth = json.loads(_trigger(ros, join_name(args.ns, TRUTH_SERVICE), 10.0).message)
    except (ros.rospy.ROSException, ros.rospy.ServiceException, ValueError):
        truth = {}
    history = truth.get("history", []) if truth.get("episode") == episode else []
    watcher.truth = {k: v for k, v in truth.items() if k != "history"}
    with watcher.lock:
        seen = watcher.seen
        reports = [r for r in seen.reports if r.episode == episode]
        commands = list(seen.commands)
        plans = dict(seen.plans)
        planner = dict(seen.planner)
        levels = list(seen.levels)
    done: dict[int, float] = {}  # pour -> its goal (command) stamp
    for r in reports:
        if r.current.pour > 0 and r.current.status == SUCCEEDED:
            done[r.current.pour] = r.current.goal_stamp
    steps: list[StepRecord] = []
    x_ref = float(args.target)
    c = float(args.c) if args.c is not None else 2.5
    pours = sorted(done)
    for i, k in enumerate(pours):
        stamp = done[k]
        cmd = next((cm for cm in commands if same_stamp(cm[0], stamp)), None)
        plan = next((v for key, v in plans.items() if same_stamp(float(key), stamp)), {})
        before = _f(plan.get("level_before"))
        if math.isnan(before):
            before = next((v for v, s in levels if same_stamp(s, stamp)), math.nan)
        if i + 1 < len(pours):
            nxt = next(
                (v for key, v in plans.items() if same_stamp(float(key), done[pours[i + 1]])), {}
            )
            after = _f(nxt.get("level_before"))
        else:
            after = math.nan
        rec = history[k - 1] if 0 < k <= len(history) else {}
        steps.append(
            StepRecord(
                step=k - 1,
                level_before=before,
                alpha=cmd[1] if cmd else _f(rec.get("alpha")),
                d=cmd[2] if cmd else _f(rec.get("d")),
                predicted_level=_f(plan.get("predicted_level")),
                mde=_f(plan.get("mde")),
                true_level=_f(rec.get("true_level_pct")),
                measured_level=after,
                iterations=int(_f(plan.get("iterations")) if plan.get("iterations") else 0),
                elapsed_s=_f(plan.get("elapsed_s")),
            )
        )
    final_measured = (
        _f(planner.get("final_level")) if planner.get("episode") == str(episode) else math.nan
    )
    last_report = reports[-1].stamp if reports else 0.0
    if math.isnan(final_measured):
        after_last = [v for v, s in levels if s > last_report]
        final_measured = after_last[-1] if after_last else (levels[-1][0] if levels else math.nan)
    if steps:
        last = steps[-1]
        steps[-1] = replace(last, measured_level=final_measured)
    final_true = _f(truth.get("true_level_pct")) if truth.get("episode") == episode else math.nan
    max_actions = int(args.max_actions) if args.max_actions is not None else 10
    return EpisodeResult.judge(x_ref, c, steps, final_true, final_measured, max_actions)


def _local_episode(ros: RosModules, args: argparse.Namespace, t0: float) -> Outcome:
    from uamcts.experiments.episode import run_episode
    from uamcts.pouring.robot import RobotFault
    from uamcts.ros.client import RosRobot
    from uamcts.ros.planning import build_planner, build_task

    defaults = PlannerSettings()
    kw = {k: v for k, v in _planner_overrides(args).items() if k in PlannerSettings.names()}
    settings = PlannerSettings(**{**defaults.__dict__, **kw})
    task = build_task(settings, float(args.target))
    robot = RosRobot(
        args.ns,
        alpha_range=(settings.alpha_min, settings.alpha_max),
        d_range=(settings.d_min, settings.d_max),
        timeout=max(args.timeout, 1.0),
        measure_timeout=args.pause_timeout,
    )
    watcher = LoopWatcher(ros, args.ns, images=False)
    try:
        if not _wait_for(lambda: watcher.report() is not None, args.startup_timeout, ros):
            return Outcome("timeout", "no robot report: is the robot node running?", None)
        episode = watcher.report().episode + 1  # type: ignore[union-attr]
        planner = build_planner(settings, task, episode)
        _print(
            args,
            f"episode {episode}: target {args.target:.2f} % (local planner {settings.planner})",
        )
        try:
            result = run_episode(
                planner,
                task,
                robot,
                max_actions=settings.max_actions,
                plant_seed=args.seed,
            )
        except RobotFault as exc:
            return Outcome("fault", str(exc), None, episode, time.monotonic() - t0)
        for s in result.steps:
            _print(
                args,
                f"  pour {s.step + 1}: from level {s.level_before:.2f} %: alpha {s.alpha:.2f} "
                f"rad, d {s.d:.2f} s -> measured {s.measured_level:.2f} % (true "
                f"{s.true_level:.2f} %)",
            )
        kind = "success" if result.success else "missed"
        truth = {k: v for k, v in (robot.ground_truth() or {}).items() if k != "history"}
        return Outcome(kind, _verdict(result), result, episode, time.monotonic() - t0, [], truth)
    finally:
        watcher.close()
        robot.close()


def _summary(out: Outcome) -> str:
    r = out.result
    if r is None:
        return f"result: {out.outcome}: {out.reason}"
    return (
        f"result: {out.outcome}: true final level {r.final_true_level:.2f} % (measured "
        f"{r.final_measured_level:.2f} %), target {r.x_ref:.2f} +- {r.tolerance:g} %, "
        f"{r.n_actions} pours, {out.wall_s:.1f} s"
        + ("" if out.outcome == "success" else f"; {out.reason}")
    )


def _record(out: Outcome, watcher_counts: dict[str, int] | None = None) -> dict[str, Any]:
    return {
        "outcome": out.outcome,
        "reason": out.reason,
        "episode": out.episode,
        "wall_s": out.wall_s,
        "pauses": out.pauses,
        "result": None if out.result is None else out.result.to_dict(),
        "messages": watcher_counts or {},
        "ground_truth": out.truth,
    }


# -- the command --------------------------------------------------------------------------------
def print_env() -> str:
    """Shell lines that let ``roslaunch uamcts_ros sim_loop.launch`` find the package."""
    env = launch_environment({})
    lines = [
        f'export ROS_PACKAGE_PATH="{launch_dir()}${{ROS_PACKAGE_PATH:+:$ROS_PACKAGE_PATH}}"',
        f'export UAMCTS_PYTHON="{env["UAMCTS_PYTHON"]}"',
        ': "${ROS_IP:=127.0.0.1}"; export ROS_IP',
        ': "${ROS_MASTER_URI:=http://127.0.0.1:11311}"; export ROS_MASTER_URI',
    ]
    return "\n".join(lines)


def _launch_args(args: argparse.Namespace) -> list[str]:
    out = [f"ns:={args.ns.strip('/') or 'uamcts'}"]
    for opt, (_, arg) in _PLANNER_OPTIONS.items():
        v = getattr(args, opt)
        if v is not None:
            out.append(f"{arg}:={v}")
    if args.time_scale is not None:
        out.append(f"time_scale:={args.time_scale}")
    if args.seed is not None:
        out.append(f"seed:={args.seed}")
    if args.local:
        out.append("with_planner:=false")
    out.extend(args.launch_arg or [])
    return out


def _cmd(args: argparse.Namespace) -> int:
    if args.print_env:
        print(print_env())
        return 0
    try:
        check = PlannerSettings(
            **{k: v for k, v in _planner_overrides(args).items() if k != "model_file"}
        )
        del check
        if not 0.0 < float(args.target) < 100.0:
            raise ValueError(f"target must be in (0, 100) %, got {args.target!r}")
        for name in ("timeout", "pause_timeout", "startup_timeout"):
            if not getattr(args, name) > 0:
                raise ValueError(f"--{name.replace('_', '-')} must be > 0")
    except (TypeError, ValueError) as exc:
        print(f"uamcts: error: {exc}", file=sys.stderr)
        return 2
    launched: LaunchedLoop | None = None
    t0 = time.monotonic()
    try:
        ros = import_ros()
        if args.launch:
            env = launch_environment()
            for k in ("ROS_IP", "ROS_MASTER_URI", "ROS_PACKAGE_PATH", "UAMCTS_PYTHON"):
                if k in env:
                    os.environ[k] = env[k]
            launched = LaunchedLoop(_launch_args(args), env, args.launch_log)
        rospy = ros.rospy
        if not _master_up(ros, args.startup_timeout if args.launch else 5.0):
            print(
                f"uamcts: no ROS master at {os.environ.get('ROS_MASTER_URI', '(unset)')}: "
                "start one (roscore) or use --launch",
                file=sys.stderr,
            )
            return 3
        rospy.init_node("uamcts_episode", anonymous=True, disable_signals=True)
        counts_watcher = LoopWatcher(ros, args.ns, images=True)
        try:
            out = _local_episode(ros, args, t0) if args.local else _node_episode(ros, args, t0)
        finally:
            with counts_watcher.lock:
                counts = dict(counts_watcher.seen.counts)
                nodes = sorted(counts_watcher.seen.nodes)
                commands = list(counts_watcher.seen.commands)
            counts_watcher.close()
    except RosUnavailableError as exc:
        print(f"uamcts: {exc}", file=sys.stderr)
        return 2
    finally:
        if launched is not None:
            launched.stop()
    out.wall_s = out.wall_s or time.monotonic() - t0
    if args.json:
        rec = _record(out, counts)
        rec["nodes"] = nodes
        rec["commands"] = [[a, d] for _, a, d in commands]
        print(json.dumps(rec, allow_nan=True))
    else:
        print(_summary(out))
        print(
            "messages: "
            + ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
            + f"; nodes: {', '.join(nodes)}"
        )
    return EXIT_CODES.get(out.outcome, 3)


def _master_up(ros: RosModules, timeout: float) -> bool:
    import rosgraph

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if rosgraph.is_master_online():
            return True
        time.sleep(0.2)
    return False


def add_ros_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``ros-episode`` on the ``uamcts`` command's subparsers."""
    p = subparsers.add_parser(
        "ros-episode",
        help="run one pouring episode through the ROS nodes (docs/ros.md)",
        description=__doc__.split("\n\n", 1)[0] if __doc__ else None,
    )
    p.add_argument("--target", type=float, default=50.0, help="target level in %% (0-100)")
    p.add_argument("--seed", type=int, default=None, help="plant seed for the reset")
    p.add_argument("--ns", default="/uamcts", help="namespace of the loop (default /uamcts)")
    p.add_argument(
        "--launch", action="store_true", help="start sim_loop.launch first, stop it afterwards"
    )
    p.add_argument(
        "--launch-arg",
        action="append",
        metavar="NAME:=VALUE",
        help="extra roslaunch argument (repeatable), e.g. camera_rate:=10",
    )
    p.add_argument("--launch-log", help="write roslaunch's output to this file")
    p.add_argument(
        "--local",
        action="store_true",
        help="plan in this process (run_episode with the ROS robot client) instead of the "
        "planner node",
    )
    g = p.add_argument_group("planner (sets the planner node's parameters; default: keep them)")
    g.add_argument("--planner", choices=["mcts", "ua-mcts-0", "mcts-inflated", "ua-mcts-1"])
    g.add_argument("--seconds", type=float, help="planning time per decision (0: none)")
    g.add_argument("--iterations", type=int, help="iterations per decision (0: none)")
    g.add_argument("--h", type=float)
    g.add_argument("--tau", type=float)
    g.add_argument("--w", type=float)
    g.add_argument("--model-file", help="GP model JSON, or 'oracle'")
    g.add_argument("--max-actions", type=int)
    g.add_argument("--c", type=float, help="goal tolerance, %% level (default 2.5)")
    p.add_argument("--time-scale", type=float, help="with --launch: real s per simulated s")
    p.add_argument("--timeout", type=float, default=300.0, help="episode time limit, s")
    p.add_argument(
        "--pause-timeout", type=float, default=60.0, help="give up after a pause this long, s"
    )
    p.add_argument(
        "--startup-timeout", type=float, default=60.0, help="wait this long for the loop, s"
    )
    p.add_argument("--json", action="store_true", help="print the record as one JSON line")
    p.add_argument(
        "--print-env", action="store_true", help="print the shell lines that enable roslaunch"
    )
    p.set_defaults(func=_cmd)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m uamcts.ros.episode``: the same as ``uamcts ros-episode``."""
    parser = argparse.ArgumentParser(prog="uamcts")
    add_ros_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["ros-episode", *(sys.argv[1:] if argv is None else argv)])
    return int(args.func(args))


if __name__ == "__main__":
    raise SystemExit(main())
