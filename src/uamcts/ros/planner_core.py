"""The planner node's state machine: what to command, when to hold still, what to report.

:class:`PlannerCore` is fed the node's inputs and a clock and decides each step; the node
(:mod:`uamcts.ros.planner_node`) only moves messages. The rules are in ``docs/ros.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from uamcts.ros.protocol import (
    ABORTED,
    ERROR,
    OK,
    PREEMPTED,
    STAMP_EPS,
    SUCCEEDED,
    WARN,
    Event,
    InputRefused,
    RobotReport,
    check_level,
    check_target,
    same_stamp,
)
from uamcts.ros.settings import PlannerSettings

__all__ = ["Command", "PlanFactory", "PlanFn", "PlanOutcome", "PlannerCore"]


@dataclass(frozen=True)
class PlanOutcome:
    """A planner's decision for one level: the action and what it expected."""

    alpha: float
    d: float
    predicted_level: float = math.nan
    mde: float = math.nan
    iterations: int = 0
    elapsed_s: float = 0.0


PlanFn = Callable[[float], PlanOutcome]
PlanFactory = Callable[[PlannerSettings, float, int], PlanFn]
"""``factory(settings, x_ref, episode)`` returns the decision function of an episode."""


@dataclass(frozen=True)
class Command:
    """A pour command the planner publishes."""

    alpha: float
    d: float
    stamp: float
    level: float
    episode: int
    pour: int
    plan: PlanOutcome


class PlannerCore:
    """The planner node's decisions (``docs/ros.md``, "Protocol" and "Safety and faults").

    Feed it with :meth:`on_target`, :meth:`on_level`, :meth:`on_report` (or
    :meth:`on_bad_report`); :meth:`step` decides whether to command a pour now. Every method
    returns the events to log. ``clock()`` gives the current time (s, the stamps' clock).
    """

    def __init__(
        self,
        settings: PlannerSettings,
        plan_factory: PlanFactory,
        clock: Callable[[], float],
    ) -> None:
        self.settings = settings
        self._factory = plan_factory
        self._clock = clock
        self._plan_fn: PlanFn | None = None
        self._plan_key: tuple[float, int] | None = None
        self.target: tuple[float, float] | None = None
        self.report: RobotReport | None = None
        self.report_error: str | None = None
        self.level: tuple[float, float] | None = None
        self.pending: Command | None = None
        self.pending_since = 0.0
        self.rejections = 0
        self.state = "waiting"
        self.message = "starting"
        self.diag_level = OK
        self.last_refusal = ""
        self.episode_changed = False
        self.last_command: Command | None = None
        self.done: tuple[int, float, float] | None = None
        """``(episode, target stamp, final level)`` once the goal was reached: the planner
        stays done for that episode and target (noise in later measurements must not
        trigger another pour)."""

    # -- inputs ---------------------------------------------------------------------------------
    def configure(self, settings: PlannerSettings) -> None:
        """New settings (takes effect at the next decision)."""
        self.settings = settings
        self._plan_fn = None
        self._plan_key = None

    def on_target(self, value: Any, stamp: Any) -> list[Event]:
        now = self._clock()
        try:
            v = check_target(value, stamp, now)
        except InputRefused as exc:
            self.target = None
            self.last_refusal = f"refused target: {exc}"
            return [Event(WARN, f"{self.last_refusal}; holding still until a valid target")]
        self.target = (v, float(stamp))
        return [Event(OK, f"target {v:.2f} % (tolerance {self.settings.tolerance:g})")]

    def on_level(self, value: Any, stamp: Any) -> list[Event]:
        now = self._clock()
        s = self.settings
        try:
            v = check_level(value, stamp, now, max_age=s.max_age, level_max=s.level_max)
        except InputRefused as exc:
            self.level = None
            self.last_refusal = f"refused measurement: {exc}"
            return [Event(WARN, f"{self.last_refusal}; holding still")]
        self.level = (v, float(stamp))
        return []

    def on_bad_report(self, reason: str) -> list[Event]:
        self.report = None
        self.report_error = f"refused robot report: {reason}"
        self.last_refusal = self.report_error
        return [Event(WARN, f"{self.report_error}; holding still")]

    def on_report(self, report: RobotReport) -> list[Event]:
        events: list[Event] = []
        prev = self.report
        self.report = report
        self.report_error = None
        if prev is None or (report.episode, report.episode_start) != (
            prev.episode,
            prev.episode_start,
        ):
            if prev is not None:
                events.append(Event(OK, f"episode {report.episode} started (robot reset)"))
            self.pending = None
            self.rejections = 0
            self._plan_fn = None
            self._plan_key = None
            self.episode_changed = True
        p = self.pending
        cur = report.current
        if p is not None:
            if report.refused is not None and same_stamp(report.refused.goal_stamp, p.stamp):
                self.pending = None
                self.rejections += 1
                events.append(Event(WARN, f"robot refused pour {p.pour}: {report.refused.text}"))
            elif cur.pour > 0 and same_stamp(cur.goal_stamp, p.stamp):
                self.pending = None
        if cur.pour > 0 and (prev is None or prev.current != cur):
            if cur.status == SUCCEEDED:
                self.rejections = 0
            elif cur.status == PREEMPTED:
                events.append(
                    Event(
                        WARN,
                        f"pour {cur.pour} was interrupted ({cur.text}); planning again from "
                        "the next measurement",
                    )
                )
            elif cur.status == ABORTED:
                events.append(Event(ERROR, f"robot fault in pour {cur.pour}: {cur.text}"))
        return events

    # -- decision ------------------------------------------------------------------------------
    def _set(self, state: str, message: str, level: int = OK) -> None:
        self.state, self.message, self.diag_level = state, message, level

    def _plan_fn_for(self, x_ref: float, episode: int) -> PlanFn:
        key = (x_ref, episode)
        if self._plan_fn is None or self._plan_key != key:
            self._plan_fn = self._factory(self.settings, x_ref, episode)
            self._plan_key = key
        return self._plan_fn

    def step(self) -> tuple[Command | None, list[Event]]:
        """Decide: the command to publish now (or ``None``) and the events to log."""
        s = self.settings
        events: list[Event] = []
        now = self._clock()
        r = self.report
        if r is None:
            if self.report_error:
                self._set("waiting", self.report_error, WARN)
            else:
                self._set("waiting", "waiting for the robot's report (pour_status)")
            return None, events
        if r.faulted:
            self._set(
                "paused",
                f"robot fault in episode {r.episode}, pour {r.current.pour}: {r.current.text}; "
                "waiting for a reset",
                ERROR,
            )
            return None, events
        p = self.pending
        if p is not None:
            if now - self.pending_since <= s.command_timeout:
                self._set("commanded", f"pour {p.pour} sent, waiting for the robot")
                return None, events
            events.append(
                Event(
                    WARN,
                    f"no answer from the robot to pour {p.pour} in {s.command_timeout:g} s; "
                    "planning again from the next measurement",
                )
            )
            self.pending = None
        if r.busy:
            self._set("executing", f"robot executing pour {r.current.pour}")
            return None, events
        if self.target is None:
            self._set("waiting", "waiting for a target (target_level)")
            return None, events
        x_ref, t_stamp = self.target
        if t_stamp < r.episode_start:
            self._set(
                "waiting",
                f"waiting for a target for episode {r.episode} (the last one predates its reset)",
            )
            return None, events
        if self.level is None:
            self._set("waiting", "waiting for a measurement (level)")
            return None, events
        level, l_stamp = self.level
        if l_stamp <= r.stamp + STAMP_EPS:
            self._set("waiting", "waiting for a measurement taken after the robot's last report")
            return None, events
        age = now - l_stamp
        if age > s.max_age:
            self.level = None
            self._set(
                "waiting",
                f"the last measurement is {age:.2f} s old (max age {s.max_age:g} s); waiting "
                "for a fresh one",
                WARN,
            )
            return None, events
        if self.done is not None and self.done[:2] == (r.episode, t_stamp):
            self._set("done", self._done_message(self.done[2], x_ref, r.n_pours))
            return None, events
        if level >= x_ref - s.tolerance:
            self.done = (r.episode, t_stamp, level)
            msg = self._done_message(level, x_ref, r.n_pours)
            if self.state != "done":
                events.append(Event(OK, msg))
            self._set("done", msg)
            return None, events
        if r.n_pours >= s.max_actions:
            msg = (
                f"action limit: {r.n_pours} pours (max_actions {s.max_actions}), level "
                f"{level:.2f} % below {x_ref - s.tolerance:.2f} %"
            )
            if self.state != "limit":
                events.append(Event(WARN, msg))
            self._set("limit", msg, WARN)
            return None, events
        if self.rejections >= s.max_rejections:
            self._set(
                "paused",
                f"the robot refused {self.rejections} commands in a row (last: "
                f"{r.refused.text if r.refused else '?'}); waiting for a reset",
                ERROR,
            )
            return None, events
        outcome = self._plan_fn_for(x_ref, r.episode)(level)
        self.level = None  # one decision per measurement
        alpha, d = float(outcome.alpha), float(outcome.d)
        if not s.within_limits(alpha, d):
            events.append(
                Event(
                    ERROR,
                    f"planner proposed alpha {alpha!r}, d {d!r}, outside the limits alpha "
                    f"[{s.alpha_min:g}, {s.alpha_max:g}] d [{s.d_min:g}, {s.d_max:g}]; "
                    "not published",
                )
            )
            self._set("waiting", "refused the planner's action; waiting for a measurement", ERROR)
            return None, events
        cmd = Command(alpha, d, l_stamp, level, r.episode, r.n_pours + 1, outcome)
        self.pending = cmd
        self.pending_since = self._clock()
        self.last_command = cmd
        self._set(
            "commanded",
            f"pour {cmd.pour}: alpha {alpha:.2f} rad, d {d:.2f} s from level {level:.2f} %",
        )
        return cmd, events

    def _done_message(self, level: float, x_ref: float, n_pours: int) -> str:
        s = self.settings
        return (
            f"goal reached: level {level:.2f} % >= {x_ref - s.tolerance:.2f} % (target "
            f"{x_ref:.2f} +- {s.tolerance:g} %) after {n_pours} pours"
        )

    def values(self) -> dict[str, str]:
        """Key values for the node's diagnostic status."""
        r = self.report
        out = {
            "state": self.state,
            "episode": "" if r is None else str(r.episode),
            "pours": "" if r is None else str(r.n_pours),
            "target": "" if self.target is None else f"{self.target[0]:.4f}",
            "level": "" if self.level is None else f"{self.level[0]:.4f}",
            "last_refusal": self.last_refusal,
            "planner": self.settings.planner,
        }
        if self.state == "done" and self.done is not None:
            out["final_level"] = f"{self.done[2]:.4f}"
        return out
