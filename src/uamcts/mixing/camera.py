"""The camera concentration sensor of the mixing plant (Beer-Lambert, ``docs/mixing.md``).

:func:`camera_concentration_sensor` builds a
:class:`~uamcts.pouring.camera.concentration.CameraConcentrationSensor` for a
:class:`~uamcts.mixing.plant.MixingPlantConfig`: the receiver's camera, a meter calibrated
for the plant's ``concentrate`` (once per process and configuration) and its own generator.
Pass it to ``MixingPlant(..., concentration_sensor=...)``.
"""

from __future__ import annotations

import copy

from uamcts.mixing.plant import MixingPlantConfig
from uamcts.pouring.camera import CameraConfig, CameraSimulator
from uamcts.pouring.camera.concentration import (
    CameraConcentrationSensor,
    ConcentrationMeter,
    nominal_concentration_meter,
)
from uamcts.pouring.plant import SeedLike

__all__ = ["camera_concentration_sensor"]

_METERS: dict[tuple[CameraConfig, float], ConcentrationMeter] = {}


def camera_concentration_sensor(
    rng: SeedLike = None, plant_config: MixingPlantConfig | None = None
) -> CameraConcentrationSensor:
    """The camera concentration sensor for ``plant_config`` (default: the default plant).

    The camera looks at the plant's receiver (:meth:`CameraConfig.for_receiver`, nominal
    otherwise); ``rng`` (an int, a SeedSequence, a Generator, or ``None``) seeds the
    sensor's own simulator, so the same seed gives the same readings. Below the meter's
    minimum level the sensor reads ``true + N(0, concentration_noise_std^2)`` (the plant's
    direct measurement), and an empty receiver reads 0.
    """
    pc = MixingPlantConfig() if plant_config is None else plant_config
    if not isinstance(pc, MixingPlantConfig):
        raise TypeError(f"plant_config must be a MixingPlantConfig, got {pc!r}")
    cfg = CameraConfig.for_receiver(pc.water.receiver)
    key = (cfg, pc.concentrate)
    if key not in _METERS:
        _METERS[key] = nominal_concentration_meter(cfg, pc.concentrate)
    meter = copy.deepcopy(_METERS[key])
    sim = CameraSimulator(cfg, rng)
    return CameraConcentrationSensor(sim, meter, fallback_std=pc.concentration_noise_std)
