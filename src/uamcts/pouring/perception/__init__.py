"""Camera level measurement: the paper's perception pipeline (Sec. V-B, Fig. 2) with OpenCV.

From one BGR image of the transparent receiving container holding dyed liquid,
:class:`LevelMeter` reads the level from the aspect ratio of the dye's largest blob.
Modules:

* :mod:`.meter`: :class:`LevelMeter` and :class:`PipelineDebug` (the pipeline);
* :mod:`.checks`: the argument checks of the meter;
* :mod:`.errors`: the exceptions and :func:`require_cv2`;
* :mod:`.image_io`: :func:`perceive_image` on an image file, :func:`imwrite`;
* :mod:`.panel`: :func:`stage_panel` and :func:`write_stage_panel` (the stages side by side).

OpenCV is optional for the package: this package imports without it, and everything that
needs it raises an :class:`ImportError` naming ``pip install uamcts[camera]``. See
``docs/perception.md`` for the pipeline, its errors and the bias of the paper's formula.
"""

from __future__ import annotations

from uamcts.pouring.perception.errors import (
    NoLiquidFound,
    NotCalibratedError,
    PerceptionError,
    require_cv2,
)
from uamcts.pouring.perception.image_io import imwrite, perceive_image
from uamcts.pouring.perception.meter import LevelMeter, PipelineDebug
from uamcts.pouring.perception.panel import stage_panel, write_stage_panel

__all__ = [
    "LevelMeter",
    "NoLiquidFound",
    "NotCalibratedError",
    "PerceptionError",
    "PipelineDebug",
    "imwrite",
    "perceive_image",
    "require_cv2",
    "stage_panel",
    "write_stage_panel",
]
