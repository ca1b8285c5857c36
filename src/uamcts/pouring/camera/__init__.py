"""A simulated camera that looks at the receiving container, and the camera level sensor.

Paper Sec. V-B reads the level from an RGB image of the dyed liquid
(:mod:`uamcts.pouring.perception`); this package renders such images so that the pipeline
can be run, tested and stressed without a robot. Modules:

* :mod:`.config`: :class:`CameraConfig` (camera, container, scene) and its projection
  :class:`CameraGeometry`;
* :mod:`.scene` and :mod:`.render`: the static layers and :class:`CameraSimulator`;
* :mod:`.sensor`: :func:`nominal_meter`, :class:`CameraLevelSensor`, :func:`camera_sensor`;
* :mod:`.robustness`: the robustness study and the accuracy by level;
* :mod:`.examples`: :func:`render_example_images`;
* :mod:`.absorption` and :mod:`.concentration`: the Beer-Lambert dye and backlight, the
  concentration meter, its sensor and its accuracy table.

See ``docs/perception.md`` for the model, the defaults and the measured accuracy.
"""

from __future__ import annotations

from uamcts.pouring.camera.absorption import BeerLambertDye
from uamcts.pouring.camera.concentration import (
    CameraConcentrationSensor,
    ConcentrationAccuracyRow,
    ConcentrationMeter,
    concentration_accuracy,
    nominal_concentration_meter,
)
from uamcts.pouring.camera.config import CameraConfig, CameraGeometry
from uamcts.pouring.camera.examples import render_example_images
from uamcts.pouring.camera.render import CameraSimulator, FrameInfo
from uamcts.pouring.camera.robustness import (
    RobustnessRow,
    accuracy_by_level,
    format_robustness_table,
    robustness_conditions,
    robustness_study,
)
from uamcts.pouring.camera.sensor import CameraLevelSensor, camera_sensor, nominal_meter
from uamcts.pouring.camera.sensor import Formula as Formula  # the meter formulas (a type)

__all__ = [
    "BeerLambertDye",
    "CameraConcentrationSensor",
    "CameraConfig",
    "CameraGeometry",
    "CameraLevelSensor",
    "CameraSimulator",
    "ConcentrationAccuracyRow",
    "ConcentrationMeter",
    "FrameInfo",
    "RobustnessRow",
    "accuracy_by_level",
    "camera_sensor",
    "concentration_accuracy",
    "format_robustness_table",
    "nominal_concentration_meter",
    "nominal_meter",
    "render_example_images",
    "robustness_conditions",
    "robustness_study",
]
