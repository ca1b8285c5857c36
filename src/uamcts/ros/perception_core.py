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
    InputRefused,
    RobotReport,
)

__all__ = ["PerceptionCore", "PerceptionResult"]


@dataclass(frozen=True)
class PerceptionResult:
    """The perception of one image: a level to publish, or ``None`` and the reason."""

    level: float | None
    diag_level: int
    message: str


class PerceptionCore:
    """The perception node's decisions: image -> level, or a reported pause.

    ``meter`` is a calibrated :class:`~uamcts.pouring.perception.LevelMeter` (anything with
    ``measure(image) -> level``). A broken image or one without liquid gives no level (the
    loop pauses: the planner waits for a measurement) and an ERROR status with the reason;
    there is one exception: while nothing has been poured since the reset (no pour of the
    episode completed, none executing or faulted, and the image was taken after the robot's
    last report) the container is known to be empty, and an image without liquid reads 0 %
    (``empty_after_reset``). Levels are clipped to ``[0, level_max]``.
    """

    def __init__(self, meter: Any, *, level_max: float = LEVEL_MAX, empty_after_reset: bool = True):
        self.meter = meter
        self.level_max = float(level_max)
        self.empty_after_reset = bool(empty_after_reset)
        self.report: RobotReport | None = None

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
                return PerceptionResult(0.0, OK, "no liquid seen right after the reset: 0 %")
            return PerceptionResult(None, ERROR, f"no liquid found: {exc}")
        except PerceptionError as exc:
            return PerceptionResult(None, ERROR, f"perception failed: {exc}")
        except (TypeError, ValueError) as exc:
            return PerceptionResult(None, ERROR, f"broken image: {exc}")
        if not math.isfinite(level):
            return PerceptionResult(None, ERROR, f"perception gave a non-finite level {level!r}")
        clipped = min(max(level, 0.0), self.level_max)
        return PerceptionResult(clipped, OK, f"level {clipped:.2f} %")
