"""``ros-episode --local``: plan in this process, drive the robot node with ``RosRobot``.

The episode runs through :func:`~uamcts.pouring.episode.run_episode`, the same as the
simulated experiments, with :class:`~uamcts.ros.client.RosRobot` as the robot and the
planner that the planner node would build (:mod:`uamcts.ros.planning`). See
``docs/ros.md`` ("Running an episode").
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from uamcts.ros.launcher import LaunchFailed
from uamcts.ros.outcome import Outcome, say, verdict
from uamcts.ros.protocol import RobotReport
from uamcts.ros.runtime import RosModules
from uamcts.ros.settings import PlannerSettings, planner_overrides
from uamcts.ros.watcher import LoopWatcher, wait_for

__all__ = ["local_episode"]


def _no_failure() -> str | None:
    return None


def local_episode(
    ros: RosModules, args: Any, t0: float, *, failed: Callable[[], str | None] = _no_failure
) -> Outcome:
    """One episode planned here against the robot node in ``args.ns``; ``failed``: what
    stopped a launched loop before the robot answered
    (:class:`~uamcts.ros.launcher.LaunchFailed`)."""
    from uamcts.pouring.episode import run_episode
    from uamcts.pouring.robot import RobotFault
    from uamcts.ros.client import RosRobot
    from uamcts.ros.planning import build_planner, build_task

    settings = PlannerSettings.from_values(planner_overrides(args))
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

        def robot_up() -> RobotReport | None:
            why = failed()
            if why:
                raise LaunchFailed(why)
            return watcher.report()

        first = wait_for(robot_up, args.startup_timeout, ros)
        if first is None:
            return Outcome("timeout", "no robot report: is the robot node running?", None)
        episode = first.episode + 1
        planner = build_planner(settings, task, episode)
        say(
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
            say(
                args,
                f"  pour {s.step + 1}: from level {s.level_before:.2f} %: alpha {s.alpha:.2f} "
                f"rad, d {s.d:.2f} s -> measured {s.measured_level:.2f} % (true "
                f"{s.true_level:.2f} %)",
            )
        kind = "success" if result.success else "missed"
        truth = {k: v for k, v in (robot.ground_truth() or {}).items() if k != "history"}
        return Outcome(kind, verdict(result), result, episode, time.monotonic() - t0, [], truth)
    finally:
        watcher.close()
        robot.close()
