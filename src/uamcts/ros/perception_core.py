"""The perception node's decisions: an image -> a level to publish, or a pause.

:class:`PerceptionCore` wraps a calibrated level meter; the node
(:mod:`uamcts.ros.perception_node`) only moves messages. See ``docs/ros.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from uamcts.ros.images import image_to_bgr
from uamcts.ros.protocol import (
    ERROR,
    LEVEL_MAX,
    OK,
    PREEMPTED,
    SUCCEEDED,
    WARN,
    InputRefused,
    RobotReport,
)

__all__ = ["NO_LIQUID_GRACE_S", "PerceptionCore", "PerceptionResult"]

#: Seconds (of image time) an image without liquid waits for the robot's report of a
#: reset before it is an ERROR (the ``~no_liquid_grace`` parameter's default).
NO_LIQUID_GRACE_S = 1.0


@dataclass(frozen=True)
class PerceptionResult:
    """The perception of one image: a level to publish, or ``None`` and the reason."""

    level: float | None
    diag_level: int
    message: str


class PerceptionCore:
    """The perception node's decisions: image -> level, or a reported pause.

    ``meter`` is a calibrated :class:`~uamcts.pouring.perception.LevelMeter` (anything with
    ``measure(image) -> level``). A broken image gives no level (the loop pauses: the
    planner waits for a measurement) and an ERROR status with the reason. An image without
    liquid is the empty container, level 0 %, while nothing has been poured since the reset
    (no pour of the episode completed, none executing or faulted, and the image was taken
    after the robot's last report: ``empty_after_reset``). Otherwise it is no level: at
    first a WARN, for up to ``no_liquid_grace`` seconds of image time, since the robot's
    report of a reset may still be on its way (images and reports travel on different
    topics, and an image of the newly emptied container can come first); then an ERROR
    (:meth:`overdue` says so when no image comes to tell). Levels are clipped to
    ``[0, level_max]``.
    """

    def __init__(
        self,
        meter: Any,
        *,
        level_max: float = LEVEL_MAX,
        empty_after_reset: bool = True,
        no_liquid_grace: float = NO_LIQUID_GRACE_S,
    ):
        self.meter = meter
        self.level_max = float(level_max)
        self.empty_after_reset = bool(empty_after_reset)
        self.no_liquid_grace = max(float(no_liquid_grace), 0.0)
        self.report: RobotReport | None = None
        self._unexplained: tuple[float, str] | None = None  # first such image: stamp, why
        self._said_error = False

    def on_report(self, report: RobotReport) -> None:
        self.report = report

    def _known_empty(self, stamp: float) -> bool:
        """Nothing has been poured since the reset: no pour completed, none executing or
        faulted (an interrupted pour of the simulated robot pours nothing)."""
        r = self.report
        return (
            self.empty_after_reset
            and r is not None
            and r.n_pours == 0
            and r.current.status in (SUCCEEDED, PREEMPTED)
            and stamp > r.stamp
        )

    def _no_liquid(self, stamp: float, reason: str) -> PerceptionResult:
        """An image without liquid that the robot's report does not explain."""
        if self._unexplained is None or stamp < self._unexplained[0]:
            self._unexplained = (stamp, reason)
        if stamp - self._unexplained[0] >= self.no_liquid_grace:
            self._said_error = True
            return PerceptionResult(None, ERROR, reason)
        return PerceptionResult(None, WARN, f"{reason} (waiting for the robot's report)")

    def overdue(self, now: float) -> PerceptionResult | None:
        """The ERROR of an image without liquid that no later image or report has
        explained ``no_liquid_grace`` seconds after it was taken (``now`` on the images'
        clock), once; ``None`` otherwise."""
        u = self._unexplained
        if u is None or self._said_error or now - u[0] < self.no_liquid_grace:
            return None
        if self._known_empty(u[0]):  # the report came: the next image reads 0 %
            return None
        self._said_error = True
        return PerceptionResult(None, ERROR, u[1])

    def process(
        self, height: Any, width: Any, encoding: Any, step: Any, data: Any, stamp: float
    ) -> PerceptionResult:
        from uamcts.pouring.perception import NoLiquidFound, PerceptionError

        try:
            img = image_to_bgr(height, width, encoding, step, data)
        except InputRefused as exc:
            return PerceptionResult(None, ERROR, str(exc))
        if not math.isfinite(stamp) or stamp <= 0.0:
            return PerceptionResult(None, ERROR, "broken image: no time stamp")
        try:
            level = float(self.meter.measure(img))
        except NoLiquidFound as exc:
            if self._known_empty(stamp):
                self._clear()
                return PerceptionResult(0.0, OK, "no liquid seen right after the reset: 0 %")
            return self._no_liquid(stamp, f"no liquid found: {exc}")
        except PerceptionError as exc:
            return PerceptionResult(None, ERROR, f"perception failed: {exc}")
        except (TypeError, ValueError) as exc:
            return PerceptionResult(None, ERROR, f"broken image: {exc}")
        if not math.isfinite(level):
            return PerceptionResult(None, ERROR, f"perception gave a non-finite level {level!r}")
        self._clear()
        clipped = min(max(level, 0.0), self.level_max)
        return PerceptionResult(clipped, OK, f"level {clipped:.2f} %")

    def _clear(self) -> None:
        self._unexplained = None
        self._said_error = False
