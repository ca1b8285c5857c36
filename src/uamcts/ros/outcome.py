"""How a ``ros-episode`` run ended, and the lines and record it prints (no ROS needed).

Both episode modes (:mod:`~uamcts.ros.node_episode`, :mod:`~uamcts.ros.local_episode`)
return an :class:`Outcome`; :mod:`uamcts.cli.ros_episode` prints it. See ``docs/ros.md``.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from typing import Any

from uamcts.pouring.episode import EpisodeResult

__all__ = ["EXIT_CODES", "Outcome", "record", "say", "summary", "verdict"]

EXIT_CODES = {"success": 0, "missed": 1, "usage": 2, "paused": 3, "fault": 3, "timeout": 3}
"""Exit status of ``ros-episode`` per outcome."""


@dataclass
class Outcome:
    """An episode's end: ``outcome`` (a key of :data:`EXIT_CODES`), why, and the record."""

    outcome: str
    reason: str
    result: EpisodeResult | None
    episode: int | None = None
    wall_s: float = 0.0
    pauses: list[str] = field(default_factory=list)
    truth: dict[str, Any] = field(default_factory=dict)
    """The simulated robot's hidden state at the end (``~ground_truth`` less the history)."""


def say(args: Any, text: str) -> None:
    """A progress line: on stdout, or on stderr with ``--json`` (stdout is the record)."""
    print(text, file=sys.stderr if args.json else sys.stdout, flush=True)


def verdict(result: EpisodeResult) -> str:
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


def summary(out: Outcome) -> str:
    """The ``result:`` line."""
    r = out.result
    if r is None:
        return f"result: {out.outcome}: {out.reason}"
    return (
        f"result: {out.outcome}: true final level {r.final_true_level:.2f} % (measured "
        f"{r.final_measured_level:.2f} %), target {r.x_ref:.2f} +- {r.tolerance:g} %, "
        f"{r.n_actions} pours, {out.wall_s:.1f} s"
        + ("" if out.outcome == "success" else f"; {out.reason}")
    )


def record(out: Outcome, watcher_counts: dict[str, int] | None = None) -> dict[str, Any]:
    """The ``--json`` record (without the nodes and commands, which the command adds)."""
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
