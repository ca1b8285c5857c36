"""The robot node's bookkeeping: the episode, its goals, which commands to accept.

:class:`RobotCore` decides what the robot executes and what its latched report
(``pour_status``) says, and saves and restores that state across restarts; the simulated
robot node (:mod:`uamcts.ros.sim_robot_node`) and the tests' probe use it. See
``docs/ros.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

from uamcts.ros.protocol import (
    ABORTED,
    ACTIVE,
    PREEMPTED,
    REJECTED,
    SUCCEEDED,
    GoalReport,
    InputRefused,
    RobotReport,
    check_command,
)

__all__ = ["RobotCore"]


def _goal_list(g: GoalReport | None) -> list[Any] | None:
    return None if g is None else [g.episode, g.pour, g.status, g.text, g.goal_stamp]


def _goal_from(v: Any) -> GoalReport:
    episode, pour, status, text, stamp = v
    return GoalReport(int(episode), int(pour), int(status), str(text), float(stamp))


@dataclass
class RobotCore:
    """The robot node's bookkeeping: the episode, the goals, what to accept and report.

    ``settled_at`` is the time of the last change of the current goal that ended it (reset,
    completion, fault, interruption); a command must be planned from a later measurement.
    """

    alpha_range: tuple[float, float]
    d_range: tuple[float, float]
    max_command_age: float
    clock: Callable[[], float]
    episode: int = 0
    reset_goal: GoalReport | None = None
    current: GoalReport | None = None
    refused: GoalReport | None = None
    stamp: float = 0.0
    settled_at: float = 0.0

    def __post_init__(self) -> None:
        if self.current is None:
            self._new_episode(self.episode, "ready: full bottle, empty container")

    def _new_episode(self, episode: int, text: str) -> None:
        now = self.clock()
        self.episode = episode
        self.reset_goal = GoalReport(episode, 0, SUCCEEDED, text, now)
        self.current = self.reset_goal
        self.refused = None
        self.stamp = now
        self.settled_at = now

    @property
    def goal(self) -> GoalReport:
        """The current goal (the reset until a pour is accepted)."""
        assert self.current is not None
        return self.current

    @property
    def busy(self) -> bool:
        return self.goal.status == ACTIVE

    @property
    def n_pours(self) -> int:
        return self.report().n_pours

    def report(self) -> RobotReport:
        assert self.reset_goal is not None
        return RobotReport(self.stamp, self.reset_goal, self.goal, self.refused)

    def reset(self) -> None:
        """A new episode (full bottle, empty container)."""
        if self.busy:
            raise InputRefused("cannot reset while executing a pour")
        self._new_episode(self.episode + 1, "reset: full bottle, empty container")

    def accept(self, alpha: Any, d: Any, stamp: Any) -> tuple[float, float]:
        """Accept a command (the goal becomes ACTIVE) or raise :class:`InputRefused` (the
        refusal is recorded in the report)."""
        now = self.clock()
        try:
            a, dd = check_command(
                alpha,
                d,
                stamp,
                now,
                alpha_range=self.alpha_range,
                d_range=self.d_range,
                max_age=self.max_command_age,
                settled_at=self.settled_at,
                busy=self.busy,
            )
        except InputRefused as exc:
            try:
                goal_stamp = float(stamp)
            except (TypeError, ValueError):
                goal_stamp = 0.0
            if not math.isfinite(goal_stamp):
                goal_stamp = 0.0
            pour = self.goal.pour if self.busy else self.n_pours + 1
            self.refused = GoalReport(self.episode, pour, REJECTED, str(exc), goal_stamp)
            self.stamp = now
            raise
        self.current = GoalReport(
            self.episode, self.n_pours + 1, ACTIVE, f"executing alpha {a:g}, d {dd:g}", float(stamp)
        )
        self.refused = None
        self.stamp = now
        return a, dd

    def finish(self, status: int, text: str) -> None:
        """End the current goal with ``status`` (SUCCEEDED, ABORTED or PREEMPTED)."""
        if status not in (SUCCEEDED, ABORTED, PREEMPTED):
            raise ValueError(f"a goal ends SUCCEEDED, ABORTED or PREEMPTED, got {status!r}")
        if not self.busy:
            raise ValueError("no pour is being executed")
        now = self.clock()
        self.current = replace(self.goal, status=status, text=str(text))
        self.stamp = now
        self.settled_at = now

    def restarted(self) -> bool:
        """After a restart from saved state: a pour that was ACTIVE is reported PREEMPTED
        (it was not completed; the simulated world is as before it). Returns whether one
        was."""
        if self.busy:
            self.finish(
                PREEMPTED,
                "interrupted: the robot node restarted during this pour; nothing was poured",
            )
            return True
        return False

    def to_dict(self) -> dict[str, Any]:
        return {
            "episode": self.episode,
            "reset": _goal_list(self.reset_goal),
            "current": _goal_list(self.current),
            "refused": _goal_list(self.refused),
            "stamp": self.stamp,
            "settled_at": self.settled_at,
        }

    def load(self, doc: Any) -> None:
        """Restore :meth:`to_dict`; raises :class:`ValueError` for a broken document."""
        try:
            reset = _goal_from(doc["reset"])
            cur = _goal_from(doc["current"])
            ref = None if doc.get("refused") is None else _goal_from(doc["refused"])
            episode = int(doc["episode"])
            stamp = float(doc["stamp"])
            settled = float(doc["settled_at"])
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise ValueError(f"not a saved robot state: {exc!r}") from exc
        if reset.pour != 0 or cur.episode != episode or reset.episode != episode:
            raise ValueError("not a saved robot state: inconsistent goals")
        self.episode = episode
        self.reset_goal, self.current, self.refused = reset, cur, ref
        self.stamp, self.settled_at = stamp, settled
