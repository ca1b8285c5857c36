"""The camera level sensor: the level meter for the simulated camera and render-then-measure.

:func:`nominal_meter` sets up a :class:`~uamcts.pouring.perception.LevelMeter` for a
simulated camera (ROI, HSV range) and calibrates it on rendered images;
:class:`CameraLevelSensor` renders and measures in one call, and :func:`camera_sensor` is
the ``--measure camera`` sensor of the experiments. See ``docs/perception.md``.
"""

from __future__ import annotations

from typing import Any, Literal

from uamcts._validation import check_int
from uamcts.pouring.camera.config import CameraConfig
from uamcts.pouring.camera.render import CameraSimulator
from uamcts.pouring.perception import LevelMeter, NoLiquidFound
from uamcts.pouring.plant import SeedLike

__all__ = ["CameraLevelSensor", "Formula", "camera_sensor", "nominal_meter"]

Formula = Literal["affine", "paper"]


def nominal_meter(
    sim: CameraSimulator | CameraConfig | None = None,
    *,
    formula: Formula = "affine",
    n_calib: int = 3,
    reference_level_pct: float = 50.0,
    hue_half_width: int = 8,
    s_min: int = 100,
    v_min: int = 40,
    blur_ksize: int = 5,
    seed: SeedLike = 12345,
) -> LevelMeter:
    """A :class:`LevelMeter` set up for the simulated camera and calibrated on it.

    ROI: :attr:`CameraSimulator.container_roi`. HSV range: the dye's hue
    ``+- hue_half_width`` (wrapping around 0 for a red dye), saturation ``>= s_min``, value
    ``>= v_min``. ``min_area`` is 0.2 % of the ROI, so that specks of background never count
    as liquid. Calibration renders ``n_calib`` unoccluded images at 100 % (``ar_full``, the
    mean) and, for ``formula="affine"`` (default), ``n_calib`` at ``reference_level_pct``
    (``ar_empty``, :meth:`LevelMeter.calibrate_offset`). ``formula="paper"`` keeps the paper's
    ``l = 100 ar / ar_full``, which is biased upwards for this camera (see
    ``docs/perception.md``). The calibration images come from a separate simulator seeded
    with ``seed``; ``sim``'s own generator is not touched.
    """
    if sim is None or isinstance(sim, CameraConfig):
        cfg = CameraConfig() if sim is None else sim
    elif isinstance(sim, CameraSimulator):
        cfg = sim.config
    else:
        raise TypeError(f"sim must be a CameraSimulator, a CameraConfig or None, got {sim!r}")
    if formula not in ("affine", "paper"):
        raise ValueError(f"formula must be 'affine' or 'paper', got {formula!r}")
    n_calib = check_int("n_calib", n_calib, low=1, high=100)
    hw = check_int("hue_half_width", hue_half_width, low=1, high=89)
    calib = CameraSimulator(cfg, seed)
    hue = calib.dye_hue
    roi = calib.container_roi
    meter = LevelMeter(
        roi,
        ((hue - hw) % 180, s_min, v_min),
        ((hue + hw) % 180, 255, 255),
        blur_ksize,
        min_area=0.002 * roi[2] * roi[3],
    )
    meter.calibrate([calib.render(100.0, occlusion=False) for _ in range(n_calib)])
    if formula == "affine":
        ref = [calib.render(reference_level_pct, occlusion=False) for _ in range(n_calib)]
        meter.calibrate_offset(ref, reference_level_pct)
    return meter


class CameraLevelSensor:
    """Render-then-measure: the camera level sensor of the experiments (``--measure camera``).

    ``read(true_level_pct)`` renders an image with ``sim`` at the true level and returns
    ``meter``'s level, clipped to ``[0, brim level]`` % like the plant's own measurement
    (``clip=False`` returns it raw). An empty container (level 0) shows no liquid: ``read``
    raises :class:`~uamcts.pouring.perception.NoLiquidFound`, unless ``empty_reads_zero`` is
    set, in which case it returns 0.0 (what the plant's noisy sensor reads for an empty
    container, up to noise).
    """

    def __init__(
        self,
        sim: CameraSimulator,
        meter: LevelMeter,
        *,
        clip: bool = True,
        empty_reads_zero: bool = False,
    ) -> None:
        if not isinstance(sim, CameraSimulator):
            raise TypeError(f"sim must be a CameraSimulator, got {type(sim).__name__}")
        if not isinstance(meter, LevelMeter):
            raise TypeError(f"meter must be a LevelMeter, got {type(meter).__name__}")
        if not meter.is_calibrated:
            raise ValueError("meter must be calibrated (ar_full set) before use in a sensor")
        self.sim = sim
        self.meter = meter
        self.clip = bool(clip)
        self.empty_reads_zero = bool(empty_reads_zero)

    @classmethod
    def nominal(
        cls, config: CameraConfig | None = None, seed: SeedLike = None, **kwargs: Any
    ) -> CameraLevelSensor:
        """A sensor with a simulator of ``config`` (seeded by ``seed``) and its
        :func:`nominal_meter` (``kwargs`` go to the sensor: ``clip``, ``empty_reads_zero``)."""
        sim = CameraSimulator(config, seed)
        return cls(sim, nominal_meter(sim), **kwargs)

    def __call__(self, true_level_pct: float) -> float:
        """Same as :meth:`read` (a sensor is a ``Callable[[float], float]``)."""
        return self.read(true_level_pct)

    def read(self, true_level_pct: float) -> float:
        """Render at ``true_level_pct`` and measure the level (%)."""
        img = self.sim.render(true_level_pct)
        try:
            level = self.meter.measure(img)
        except NoLiquidFound:
            if self.empty_reads_zero:
                return 0.0
            raise
        if self.clip:
            level = min(max(level, 0.0), self.sim.config.brim_level_pct)
        return float(level)


_METER_CACHE: dict[tuple[CameraConfig, str], LevelMeter] = {}


def _cached_meter(cfg: CameraConfig, formula: Formula) -> LevelMeter:
    """A fresh copy of :func:`nominal_meter` (default arguments) for ``cfg``; the calibration
    is deterministic, so it is done once per process and configuration."""
    key = (cfg, formula)
    if key not in _METER_CACHE:
        _METER_CACHE[key] = nominal_meter(cfg, formula=formula)
    m = _METER_CACHE[key]
    return LevelMeter(
        m.roi,
        m.hsv_low,
        m.hsv_high,
        m.blur_ksize,
        m.ar_full,
        ar_empty=m.ar_empty,
        min_area=m.min_area,
    )


def camera_sensor(
    rng: SeedLike = None,
    config: CameraConfig | None = None,
    *,
    formula: Formula = "affine",
    empty_reads_zero: bool = True,
    clip: bool = True,
) -> CameraLevelSensor:
    """The camera-in-the-loop sensor of the experiments (``--measure camera``).

    A :class:`CameraSimulator` of ``config`` (default: the nominal camera) driven by ``rng``
    and its :func:`nominal_meter` (calibrated once per process and configuration, with its
    own fixed seed). Unlike a bare :class:`CameraLevelSensor`, it reads an empty container
    (level 0, nothing visible) as 0.0 by default, because the episode runner measures the
    empty container after every reset; ``empty_reads_zero=False`` raises
    :class:`~uamcts.pouring.perception.NoLiquidFound` instead. Readings are clipped to
    ``[0, brim level]`` unless ``clip=False``.
    """
    cfg = CameraConfig() if config is None else config
    if formula not in ("affine", "paper"):
        raise ValueError(f"formula must be 'affine' or 'paper', got {formula!r}")
    return CameraLevelSensor(
        CameraSimulator(cfg, rng),
        _cached_meter(cfg, formula),
        clip=clip,
        empty_reads_zero=empty_reads_zero,
    )
