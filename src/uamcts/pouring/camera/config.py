"""Configuration and geometry of the simulated camera.

:class:`CameraConfig` holds the camera, container and scene parameters (validated);
:class:`CameraGeometry` is its pinhole projection, from which the container's pixel
geometry follows. See ``docs/perception.md`` ("The simulated camera") for the scene.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from uamcts._params import check_fields, setting
from uamcts._validation import check_int
from uamcts.pouring.containers import ReceivingContainer, default_receiver

__all__ = ["CameraConfig", "CameraGeometry", "liquid_top_mm"]


@dataclass(frozen=True)
class CameraConfig:
    """Parameters of the simulated camera and scene (frozen, validated).

    Image: ``width_px`` x ``height_px`` in [64, 4096].

    Container (mm), by default the plant's receiving cylinder (:meth:`for_receiver`):
    ``radius_mm`` inner radius, ``max_fill_height_mm`` the 100 % mark, ``brim_height_mm``
    the brim (>= the mark), ``wall_mm`` glass wall, ``base_mm`` glass base, ``meniscus_mm``
    rise of the liquid at the wall in [0, 5].

    Camera: ``distance_mm`` from the container axis (> 2 radius + wall), ``height_mm`` of the
    camera above the inner bottom, ``pitch_deg`` downward tilt of the optical axis in
    [-30, 60] (0 = horizontal), ``focal_px`` (``None``: chosen so that the container spans
    ``fill_fraction`` of the image height). The principal point is placed so that the
    container is centred.

    Dye: ``dye_bgr`` colour of the liquid (BGR 0-255, saturated enough that its hue is
    defined: HSV saturation >= 80), ``dye_opacity`` in [0.3, 1] (the rest is background
    seen through the liquid, filtered by the dye).

    Lighting, per image: ``light_level`` mean gain in [0.05, 2]; ``gain_std`` (log-normal
    spread of the gain), ``offset_std`` (DN), ``color_temp_std`` (relative red/blue shift);
    ``highlight_strength`` peak brightness (DN, [0, 255], 0 = none) of the vertical specular
    stripes on the glass, times a factor in [0.8, 1.2] per image.

    Sensor: ``noise_std`` Gaussian noise std in DN, [0, 60].

    Clutter: ``clutter`` on/off, ``clutter_count`` shapes per image, ``clutter_near_fraction``
    of them with a hue just outside the dye's (``clutter_hue_gap`` to ``+8`` hue units away),
    the others anywhere at least ``clutter_hue_gap`` away. ``clutter_hue_gap`` in [11, 90].

    Occlusion: with probability ``occlusion_prob`` an image has a bottle neck and gripper
    crossing the container; ``occlusion_size`` is the neck's width as a fraction of the
    container's outer width, in [0.05, 1].
    """

    width_px: int = setting(480, integer=True, low=64, high=4096)
    height_px: int = setting(640, integer=True, low=64, high=4096)
    radius_mm: float = setting(40.0, low=1.0, high=1000.0)
    max_fill_height_mm: float = setting(100.0, low=1.0, high=2000.0)
    brim_height_mm: float = setting(115.0, low=lambda c: c.max_fill_height_mm, high=2000.0)
    wall_mm: float = setting(3.0, low=0.5, high=50.0)
    base_mm: float = setting(8.0, low=0.5, high=100.0)
    meniscus_mm: float = setting(1.5, low=0.0, high=5.0)
    distance_mm: float = setting(
        450.0, low=lambda c: 2.0 * (c.radius_mm + c.wall_mm), high=1e5, low_open=True
    )
    height_mm: float = setting(135.0, low=-1e4, high=1e4)
    pitch_deg: float = setting(0.0, low=-30.0, high=60.0)
    focal_px: float | None = setting(None, low=10.0, high=1e5)
    fill_fraction: float = setting(0.85, low=0.2, high=0.98)
    dye_bgr: tuple[int, int, int] = (200, 90, 30)
    dye_opacity: float = setting(0.85, low=0.3, high=1.0)
    light_level: float = setting(1.0, low=0.05, high=2.0)
    gain_std: float = setting(0.05, low=0.0, high=0.5)
    offset_std: float = setting(3.0, low=0.0, high=50.0)
    color_temp_std: float = setting(0.03, low=0.0, high=0.3)
    highlight_strength: float = setting(60.0, low=0.0, high=255.0)
    noise_std: float = setting(2.5, low=0.0, high=60.0)
    clutter: bool = True
    clutter_count: int = setting(14, integer=True, low=0, high=500)
    clutter_near_fraction: float = setting(0.3, low=0.0, high=1.0)
    clutter_hue_gap: int = setting(25, integer=True, low=11, high=90)
    occlusion_prob: float = setting(0.0, low=0.0, high=1.0)
    occlusion_size: float = setting(0.3, low=0.05, high=1.0)

    def __post_init__(self) -> None:
        check_fields(self, store=True)
        dye = self.dye_bgr
        if isinstance(dye, str | bytes) or not isinstance(dye, Sequence | np.ndarray):
            raise TypeError(f"dye_bgr must be a sequence of 3 integers (B, G, R), got {dye!r}")
        if len(dye) != 3:
            raise ValueError(f"dye_bgr must have 3 entries (B, G, R), got {len(dye)}")
        bgr = tuple(check_int(f"dye_bgr[{i}]", v, low=0, high=255) for i, v in enumerate(dye))
        hi, lo = max(bgr), min(bgr)
        if hi == 0 or 255 * (hi - lo) / hi < 80:
            raise ValueError(
                f"dye_bgr must be a saturated colour (HSV saturation >= 80 of 255) so that its "
                f"hue can be thresholded, got {bgr!r}"
            )
        object.__setattr__(self, "dye_bgr", (bgr[0], bgr[1], bgr[2]))
        if not isinstance(self.clutter, bool):
            raise TypeError(f"clutter must be a bool, got {self.clutter!r}")

    @property
    def brim_level_pct(self) -> float:
        """Level (%) of a brimful container (115 % by default)."""
        return 100.0 * self.brim_height_mm / self.max_fill_height_mm

    @classmethod
    def for_receiver(
        cls, receiver: ReceivingContainer | None = None, **changes: Any
    ) -> CameraConfig:
        """A config whose container is ``receiver`` (default: the plant's
        :func:`~uamcts.pouring.containers.default_receiver`); it must be a cylinder.
        ``changes`` set any other field."""
        rec = default_receiver() if receiver is None else receiver
        radii = np.asarray(rec.container.r_mm)
        if not np.allclose(radii, radii[0], rtol=0.0, atol=1e-9):
            raise ValueError(
                "receiver must be a cylinder (constant radius) for the camera simulator, got "
                f"radii {tuple(float(r) for r in radii)}"
            )
        return cls(
            radius_mm=float(radii[0]),
            max_fill_height_mm=rec.max_fill_height_mm,
            brim_height_mm=rec.container.height_mm,
            **changes,
        )


# -- geometry ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class CameraGeometry:
    """The pinhole projection of a :class:`CameraConfig` (pixels; ``v`` grows downwards).

    World frame: ``x`` to the right, ``y`` away from the camera, ``z`` up; the container's
    axis is ``x = y = 0`` and its inner bottom ``z = 0``; the camera sits at
    ``(0, -distance, height)``.
    """

    focal_px: float
    cx: float
    cy: float
    distance_mm: float
    height_mm: float
    pitch_rad: float

    @classmethod
    def from_config(cls, cfg: CameraConfig) -> CameraGeometry:
        """Derive the focal length (if not given) and the principal point from ``cfg``."""
        unit = cls(1.0, 0.0, 0.0, cfg.distance_mm, cfg.height_mm, math.radians(cfg.pitch_deg))
        ro = cfg.radius_mm + cfg.wall_mm
        pts = np.concatenate(
            [unit.circle(ro, -cfg.base_mm), unit.circle(ro, cfg.brim_height_mm)], axis=0
        )
        v_lo, v_hi = float(pts[:, 1].min()), float(pts[:, 1].max())
        u_span = float(pts[:, 0].max() - pts[:, 0].min())
        if cfg.focal_px is None:
            f = cfg.fill_fraction * cfg.height_px / (v_hi - v_lo)
            f = min(f, 0.9 * cfg.width_px / u_span)
        else:
            f = cfg.focal_px
        cy = cfg.height_px / 2.0 - f * (v_lo + v_hi) / 2.0
        return cls(f, cfg.width_px / 2.0, cy, cfg.distance_mm, cfg.height_mm, unit.pitch_rad)

    def project(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Pixel coordinates ``(u, v)`` (shape ``(n, 2)``) of world points (mm)."""
        cp, sp = math.cos(self.pitch_rad), math.sin(self.pitch_rad)
        yy = np.asarray(y, dtype=np.float64) + self.distance_mm
        zz = np.asarray(z, dtype=np.float64) - self.height_mm
        depth = yy * cp - zz * sp
        up = yy * sp + zz * cp
        u = self.cx + self.focal_px * np.asarray(x, dtype=np.float64) / depth
        v = self.cy - self.focal_px * up / depth
        return np.column_stack([u, v])

    def circle(self, radius_mm: float, z_mm: float, n: int = 120) -> np.ndarray:
        """The projected horizontal circle of radius ``radius_mm`` at height ``z_mm``."""
        t = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
        return self.project(radius_mm * np.cos(t), radius_mm * np.sin(t), np.full(n, z_mm))

    def liquid_box(self, cfg: CameraConfig, level_pct: float) -> tuple[float, float, float, float]:
        """``(left, top, right, bottom)`` in px of the liquid's silhouette at ``level_pct``
        (ideal, before rasterisation): its bottom circle and its meniscus circle."""
        z_top = liquid_top_mm(cfg, level_pct)
        pts = np.concatenate(
            [self.circle(cfg.radius_mm, 0.0, 720), self.circle(cfg.radius_mm, z_top, 720)]
        )
        return (
            float(pts[:, 0].min()),
            float(pts[:, 1].min()),
            float(pts[:, 0].max()),
            float(pts[:, 1].max()),
        )

    def aspect_ratio(self, cfg: CameraConfig, level_pct: float) -> float:
        """Ideal bounding-box aspect ratio (height / width) of the liquid at ``level_pct``."""
        left, top, right, bottom = self.liquid_box(cfg, level_pct)
        return (bottom - top) / (right - left)


def liquid_top_mm(cfg: CameraConfig, level_pct: float) -> float:
    """Height of the liquid's top edge at the wall: surface + meniscus (which cannot be
    higher than the liquid is deep, nor above the brim)."""
    z = level_pct / 100.0 * cfg.max_fill_height_mm
    return min(z + min(cfg.meniscus_mm, z), cfg.brim_height_mm)
