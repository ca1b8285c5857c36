"""``ros-episode`` through the nodes: reset the robot, set the target, follow the loop.

:func:`node_episode` sets the planner node's parameters, resets the simulated robot,
publishes the target and follows the loop until the planner reports the goal reached or
the action limit (or a pause, fault or timeout); the record is rebuilt from what was seen
and the robot's ground truth. See ``docs/ros.md`` ("Running an episode").
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from uamcts.pouring.episode import EpisodeResult, StepRecord
from uamcts.ros._node import finite_or_nan
from uamcts.ros.client import join_name
from uamcts.ros.launcher import LaunchFailed
from uamcts.ros.outcome import Outcome, say, verdict
from uamcts.ros.protocol import (
    ERROR,
    RESET_SERVICE,
    SUCCEEDED,
    TARGET_TOPIC,
    TRUTH_SERVICE,
    RobotReport,
    same_stamp,
)
from uamcts.ros.runtime import RosModules
from uamcts.ros.settings import PlannerSettings, planner_overrides
from uamcts.ros.watcher import LoopWatcher, Progress, trigger, wait_for

__all__ = ["collect", "follow", "node_episode"]


def _set_planner_params(ros: RosModules, args: Any) -> None:
    """Set the planner parameters given on the command line; ``--iterations`` without
    ``--seconds`` also removes the node's ``~seconds`` (a pure iteration budget, as
    :meth:`PlannerSettings.from_values`). Then fill in ``args.tolerance`` and
    ``args.max_actions`` from the node, to judge the episode by its own."""
    rospy = ros.rospy

    def name(param: str) -> str:
        return join_name(args.ns, f"planner/{param}")

    given = planner_overrides(args)
    for param, value in given.items():
        rospy.set_param(name(param), value)
    if "iterations" in given and "seconds" not in given and rospy.has_param(name("seconds")):
        rospy.delete_param(name("seconds"))
    defaults = PlannerSettings()
    if args.tolerance is None:
        args.tolerance = float(rospy.get_param(name("tolerance"), defaults.tolerance))
    if args.max_actions is None:
        args.max_actions = int(rospy.get_param(name("max_actions"), defaults.max_actions))


def _no_failure() -> str | None:
    return None


def node_episode(
    ros: RosModules, args: Any, t0: float, *, failed: Callable[[], str | None] = _no_failure
) -> Outcome:
    """One episode through the running loop in ``args.ns``. ``failed``: what stopped the
    loop, if anything (a launched node's fatal error): before the loop is up it raises
    :class:`~uamcts.ros.launcher.LaunchFailed`, during the episode it ends it as a fault."""
    rospy = ros.rospy
    ns = args.ns
    watcher = LoopWatcher(ros, ns)
    target_pub = rospy.Publisher(
        join_name(ns, TARGET_TOPIC), ros.geometry_msgs.PointStamped, queue_size=1, latch=True
    )

    def loop_up() -> bool:
        why = failed()
        if why:
            raise LaunchFailed(why)
        nodes = watcher.snapshot().nodes
        return (
            any(n.endswith("/planner") for n in nodes)
            and any(n.endswith("/perception") for n in nodes)
            and watcher.report() is not None
        )

    try:
        if not wait_for(loop_up, args.startup_timeout, ros):
            return Outcome(
                "timeout",
                f"the loop is not up after {args.startup_timeout:g} s (nodes seen: "
                f"{sorted(watcher.snapshot().nodes) or 'none'}; robot report: "
                f"{'yes' if watcher.report() else 'no'})",
                None,
            )
        _set_planner_params(ros, args)
        if args.seed is not None:
            rospy.set_param(join_name(ns, "sim_robot/seed"), int(args.seed))
        old = watcher.report()
        old_episode = None if old is None else old.episode
        try:
            resp = trigger(ros, join_name(ns, RESET_SERVICE), args.startup_timeout)
        except (rospy.ROSException, rospy.ServiceException) as exc:
            return Outcome("fault", f"reset failed: {exc}", None)
        if not resp.success:
            return Outcome("fault", f"reset refused: {resp.message}", None)

        def new_episode() -> RobotReport | None:
            r = watcher.report()
            return r if r is not None and r.episode != old_episode else None

        rep = wait_for(new_episode, 10.0, ros)
        if not rep:
            return Outcome("timeout", "no report of the new episode after the reset", None)
        episode = rep.episode
        msg = ros.geometry_msgs.PointStamped()
        msg.header.stamp = rospy.Time.now()
        msg.point.z = float(args.target)
        target_pub.publish(msg)
        say(args, f"episode {episode}: target {args.target:.2f} % (tolerance {args.tolerance:g})")
        return follow(ros, args, watcher, episode, t0, failed)
    finally:
        watcher.close()
        target_pub.unregister()


def follow(
    ros: RosModules,
    args: Any,
    watcher: LoopWatcher,
    episode: int,
    t0: float,
    failed: Callable[[], str | None] = _no_failure,
) -> Outcome:
    """Print the episode's progress until it ends (``failed()`` ends it as a fault); then
    :func:`collect` its record."""
    deadline = time.monotonic() + args.timeout
    progress = Progress(args, episode)
    paused_since: float | None = None
    pauses: list[str] = []
    ending: tuple[str, str] | None = None
    while time.monotonic() < deadline and not ros.rospy.is_shutdown():
        seen = watcher.snapshot()
        report = seen.reports[-1] if seen.reports else None
        planner_msg = seen.planner_message
        progress.update(seen)
        if report is not None and report.episode == episode and report.faulted:
            cur = report.current
            ending = ("fault", f"robot fault in pour {cur.pour}: {cur.text}")
            break
        why = failed()
        if why:
            ending = ("fault", why)
            break
        mine = seen.planner.get("episode") == str(episode)
        state = seen.planner.get("state", "")
        if mine and state in ("done", "limit"):
            time.sleep(0.2)  # the last report may still be on its way
            progress.flush(watcher.snapshot())
            say(args, f"  planner: {planner_msg}")
            ending = ("done", planner_msg)
            break
        reason = ""
        if seen.perception[0] >= ERROR:
            reason = f"perception: {seen.perception[1]}"
        elif (mine and state == "paused") or seen.planner_level >= ERROR:
            reason = f"planner: {planner_msg}"
        now = time.monotonic()
        if reason:
            if paused_since is None:
                paused_since = now
                pauses.append(reason)
                say(args, f"  paused: {reason}")
            elif now - paused_since > args.pause_timeout:
                ending = ("paused", f"paused for {args.pause_timeout:g} s: {reason}")
                break
        elif paused_since is not None:
            paused_since = None
            say(args, "  resumed")
        time.sleep(0.05)
    if ending is None:
        ending = ("timeout", f"the episode did not end within {args.timeout:g} s")
    progress.flush(watcher.snapshot())
    result = collect(ros, args, watcher, episode)
    kind, reason = ending
    if kind == "done":
        kind = "success" if result is not None and result.success else "missed"
        if result is not None:
            reason = verdict(result)
    return Outcome(kind, reason, result, episode, time.monotonic() - t0, pauses, watcher.truth)


def collect(ros: RosModules, args: Any, watcher: LoopWatcher, episode: int) -> EpisodeResult:
    """The episode's record from what was seen and the robot's ground truth."""
    try:
        truth = json.loads(trigger(ros, join_name(args.ns, TRUTH_SERVICE), 10.0).message)
    except (ros.rospy.ROSException, ros.rospy.ServiceException, ValueError):
        truth = {}
    history = truth.get("history", []) if truth.get("episode") == episode else []
    watcher.truth = {k: v for k, v in truth.items() if k != "history"}
    seen = watcher.snapshot()
    reports = [r for r in seen.reports if r.episode == episode]
    levels = seen.levels
    done: dict[int, float] = {}  # pour -> its goal (command) stamp
    for r in reports:
        if r.current.pour > 0 and r.current.status == SUCCEEDED:
            done[r.current.pour] = r.current.goal_stamp
    steps: list[StepRecord] = []
    pours = sorted(done)
    for i, k in enumerate(pours):
        stamp = done[k]
        cmd = next((cm for cm in seen.commands if same_stamp(cm[0], stamp)), None)
        plan = seen.plan_for(stamp)
        before = finite_or_nan(plan.get("level_before"))
        if math.isnan(before):
            before = next((v for v, s in levels if same_stamp(s, stamp)), math.nan)
        if i + 1 < len(pours):
            after = finite_or_nan(seen.plan_for(done[pours[i + 1]]).get("level_before"))
        else:
            after = math.nan
        rec = history[k - 1] if 0 < k <= len(history) else {}
        steps.append(
            StepRecord(
                step=k - 1,
                level_before=before,
                alpha=cmd[1] if cmd else finite_or_nan(rec.get("alpha")),
                d=cmd[2] if cmd else finite_or_nan(rec.get("d")),
                predicted_level=finite_or_nan(plan.get("predicted_level")),
                mde=finite_or_nan(plan.get("mde")),
                true_level=finite_or_nan(rec.get("true_level_pct")),
                measured_level=after,
                iterations=int(finite_or_nan(plan["iterations"])) if plan.get("iterations") else 0,
                elapsed_s=finite_or_nan(plan.get("elapsed_s")),
            )
        )
    planner = seen.planner
    mine = planner.get("episode") == str(episode)
    final_measured = finite_or_nan(planner.get("final_level")) if mine else math.nan
    last_report = reports[-1].stamp if reports else 0.0
    if math.isnan(final_measured):
        after_last = [v for v, s in levels if s > last_report]
        final_measured = after_last[-1] if after_last else (levels[-1][0] if levels else math.nan)
    if steps:
        steps[-1] = replace(steps[-1], measured_level=final_measured)
    final_true = (
        finite_or_nan(truth.get("true_level_pct")) if truth.get("episode") == episode else math.nan
    )
    defaults = PlannerSettings()
    tolerance = defaults.tolerance if args.tolerance is None else float(args.tolerance)
    max_actions = defaults.max_actions if args.max_actions is None else int(args.max_actions)
    return EpisodeResult.judge(
        float(args.target), tolerance, steps, final_true, final_measured, max_actions
    )
