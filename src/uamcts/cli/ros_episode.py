"""``uamcts ros-episode``: run one pouring episode through the ROS loop and print the result.

This module is the command line: its options (:func:`add_parser`), their checks and the
exit status (:data:`~uamcts.ros.outcome.EXIT_CODES`). The episode itself runs in
:mod:`~uamcts.ros.node_episode` or, with ``--local``, :mod:`~uamcts.ros.local_episode`.
Options, output and exit status: ``docs/ros.md`` ("Running an episode").
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable
from typing import Any

from uamcts.cli._common import check_input_file, print_error
from uamcts.engine.registry import planner_names
from uamcts.ros.launcher import LaunchedLoop, LaunchFailed, launch_args, print_env
from uamcts.ros.local_episode import local_episode
from uamcts.ros.node_episode import node_episode
from uamcts.ros.outcome import EXIT_CODES, record, summary
from uamcts.ros.runtime import RosUnavailableError, import_ros, launch_environment
from uamcts.ros.settings import PLANNER_OPTIONS, PlannerSettings, planner_overrides
from uamcts.ros.watcher import LoopWatcher

__all__ = ["EXIT_CODES", "add_parser", "run"]


def _check(args: argparse.Namespace) -> None:
    """Refuse a bad command line (:class:`ValueError` or :class:`TypeError`). With
    ``--launch`` the nodes run here: a ``--model-file`` must exist, and goes to them as an
    absolute path (roslaunch starts its nodes in ``ROS_HOME``)."""
    PlannerSettings.from_values(planner_overrides(args))
    if not 0.0 < float(args.target) < 100.0:
        raise ValueError(f"target must be in (0, 100) %, got {args.target!r}")
    for name in ("timeout", "pause_timeout", "startup_timeout"):
        if not getattr(args, name) > 0:
            raise ValueError(f"--{name.replace('_', '-')} must be > 0")
    source = (getattr(args, "model_file", None) or "").strip()
    if args.launch and source and source not in _data_free_models():
        check_input_file(source, "--model-file")
        args.model_file = os.path.abspath(source)


def _data_free_models() -> tuple[str, ...]:
    """The model names ``~model_file`` takes instead of a file (``oracle``)."""
    from uamcts.models import get_model_spec, model_names

    return tuple(n for n in model_names() if get_model_spec(n).make is not None)


def _master_up(timeout: float, failed: Callable[[], str | None]) -> bool:
    import rosgraph

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if rosgraph.is_master_online():
            return True
        why = failed()
        if why:
            raise LaunchFailed(why)
        time.sleep(0.2)
    return False


def run(args: argparse.Namespace) -> int:
    """Run ``ros-episode`` for parsed options; returns the exit status."""
    if args.print_env:
        print(print_env())
        return 0
    try:
        _check(args)
    except (TypeError, ValueError) as exc:
        print_error(str(exc))
        return EXIT_CODES["usage"]
    launched: LaunchedLoop | None = None
    t0 = time.monotonic()
    try:
        ros = import_ros()
        if args.launch:
            env = launch_environment()
            for k in ("ROS_IP", "ROS_MASTER_URI", "ROS_PACKAGE_PATH", "UAMCTS_PYTHON"):
                if k in env:
                    os.environ[k] = env[k]
            launched = LaunchedLoop(launch_args(args), env, args.launch_log)
        failed = launched.failure if launched is not None else _no_failure
        if not _master_up(args.startup_timeout if args.launch else 5.0, failed):
            print(
                f"uamcts: no ROS master at {os.environ.get('ROS_MASTER_URI', '(unset)')}: "
                "start one (roscore) or use --launch",
                file=sys.stderr,
            )
            return EXIT_CODES["timeout"]
        ros.rospy.init_node("uamcts_episode", anonymous=True, disable_signals=True)
        counts_watcher = LoopWatcher(ros, args.ns, images=True)
        try:
            episode = local_episode if args.local else node_episode
            out = episode(ros, args, t0, failed=failed)
        finally:
            seen = counts_watcher.snapshot()
            counts_watcher.close()
    except RosUnavailableError as exc:
        print(f"uamcts: {exc}", file=sys.stderr)
        return EXIT_CODES["usage"]
    except LaunchFailed as exc:  # the loop never came up: say why, at once
        where = f" (roslaunch's output: {args.launch_log})" if args.launch_log else ""
        print_error(f"--launch: {exc}{where}")
        return EXIT_CODES["usage"]
    finally:
        if launched is not None:
            launched.stop()
    out.wall_s = out.wall_s or time.monotonic() - t0
    nodes = sorted(seen.nodes)
    if args.json:
        rec = record(out, seen.counts)
        rec["nodes"] = nodes
        rec["commands"] = [[a, d] for _, a, d in seen.commands]
        print(json.dumps(rec, allow_nan=True))
    else:
        print(summary(out))
        print(
            "messages: "
            + ", ".join(f"{k} {v}" for k, v in sorted(seen.counts.items()))
            + f"; nodes: {', '.join(nodes)}"
        )
    return EXIT_CODES.get(out.outcome, 3)


def _no_failure() -> str | None:
    """No launched loop to watch: nothing fails."""
    return None


def _add_planner_options(parser: argparse.ArgumentParser) -> None:
    """The options of :data:`~uamcts.ros.settings.PLANNER_OPTIONS`; their help shows the
    planner node's defaults (which apply unless the node's parameter is set)."""
    g = parser.add_argument_group(
        "planner (sets the planner node's parameters; default: keep them)"
    )
    for opt in PLANNER_OPTIONS:
        text = f"{opt.help} (planner default: {opt.default_text()})".replace("%", "%%")
        choices = planner_names() if opt.name == "planner" else None
        g.add_argument(opt.flag, type=opt.type, choices=choices, help=text)


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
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
    _add_planner_options(p)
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
    p.set_defaults(func=run)
    return p
