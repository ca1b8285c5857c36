"""A simulated camera that looks at the receiving container, and the camera level sensor.

Paper Sec. V-B: the level of the transparent receiving container is read from an RGB image
of the dyed liquid (:mod:`uamcts.pouring.perception`). :class:`CameraSimulator` renders such
images (BGR ``uint8``) at a given true level so that the pipeline can be run, tested and
stressed without a robot:

* Geometry: a pinhole camera at ``distance_mm`` from the container's axis and ``height_mm``
  above its inner bottom (by default 20 mm above the brim, so the liquid surface is always
  seen from above, as an ellipse), optical axis horizontal unless ``pitch_deg`` is set. The
  container is the receiving cylinder of :mod:`uamcts.pouring.containers` (radius 40 mm,
  100 % at 100 mm, brim at 115 mm) with a glass wall and base. Its pixel geometry follows
  from projecting its circles; the liquid is the convex hull of its bottom circle and its
  top circle (the meniscus line at the wall), which is exact for a cylinder. Refraction by
  the wall is not modelled.
* Appearance: dyed liquid (partly transparent, shaded towards the sides), a lighter surface
  ellipse, a bright meniscus line, glass tint, dark wall bands, a bright rim and vertical
  specular highlights.
* Per image: lighting gain, offset and colour temperature; a cluttered background of random
  shapes (some with hues near, never inside, the dye's); optionally a bottle neck and
  gripper occluding part of the container; Gaussian sensor noise.

Every random draw comes from the simulator's own :class:`numpy.random.Generator`. The
sensor noise is taken from a bank of normal samples drawn once (from that generator) at
construction, at a random offset per image: a full-size normal draw per image would cost
~10 ms, the bank costs nothing per image. Pixels of one image get independent samples;
different images get shifted parts of the same bank.

:func:`nominal_meter` returns a :class:`~uamcts.pouring.perception.LevelMeter` set up for the
camera (ROI, HSV range) and calibrated on rendered images; :class:`CameraLevelSensor` renders
and measures in one call (``read(true_level_pct)``), the ``--measure camera`` sensor of the
experiments. See ``docs/perception.md``.
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np

from uamcts._validation import check_int, check_real
from uamcts.pouring.containers import ReceivingContainer, default_receiver
from uamcts.pouring.perception import LevelMeter, NoLiquidFound, imwrite, require_cv2
from uamcts.pouring.plant import SeedLike, make_rng

__all__ = [
    "CameraConfig",
    "CameraGeometry",
    "CameraLevelSensor",
    "CameraSimulator",
    "FrameInfo",
    "RobustnessRow",
    "accuracy_by_level",
    "camera_sensor",
    "format_robustness_table",
    "nominal_meter",
    "render_example_images",
    "robustness_conditions",
    "robustness_study",
]

Formula = Literal["affine", "paper"]

_SHIFT = 4  # sub-pixel bits of the cv2 polygon drawing
_SCALE = float(1 << _SHIFT)


# -- configuration -----------------------------------------------------------------------------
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

    width_px: int = 480
    height_px: int = 640
    radius_mm: float = 40.0
    max_fill_height_mm: float = 100.0
    brim_height_mm: float = 115.0
    wall_mm: float = 3.0
    base_mm: float = 8.0
    meniscus_mm: float = 1.5
    distance_mm: float = 450.0
    height_mm: float = 135.0
    pitch_deg: float = 0.0
    focal_px: float | None = None
    fill_fraction: float = 0.85
    dye_bgr: tuple[int, int, int] = (200, 90, 30)
    dye_opacity: float = 0.85
    light_level: float = 1.0
    gain_std: float = 0.05
    offset_std: float = 3.0
    color_temp_std: float = 0.03
    highlight_strength: float = 60.0
    noise_std: float = 2.5
    clutter: bool = True
    clutter_count: int = 14
    clutter_near_fraction: float = 0.3
    clutter_hue_gap: int = 25
    occlusion_prob: float = 0.0
    occlusion_size: float = 0.3

    def __post_init__(self) -> None:
        def put(name: str, value: Any) -> None:
            object.__setattr__(self, name, value)

        put("width_px", check_int("width_px", self.width_px, low=64, high=4096))
        put("height_px", check_int("height_px", self.height_px, low=64, high=4096))
        put("radius_mm", check_real("radius_mm", self.radius_mm, low=1.0, high=1000.0))
        put(
            "max_fill_height_mm",
            check_real("max_fill_height_mm", self.max_fill_height_mm, low=1.0, high=2000.0),
        )
        put(
            "brim_height_mm",
            check_real(
                "brim_height_mm", self.brim_height_mm, low=self.max_fill_height_mm, high=2000.0
            ),
        )
        put("wall_mm", check_real("wall_mm", self.wall_mm, low=0.5, high=50.0))
        put("base_mm", check_real("base_mm", self.base_mm, low=0.5, high=100.0))
        put("meniscus_mm", check_real("meniscus_mm", self.meniscus_mm, low=0.0, high=5.0))
        min_d = 2.0 * (self.radius_mm + self.wall_mm)
        put(
            "distance_mm",
            check_real("distance_mm", self.distance_mm, low=min_d, high=1e5, low_open=True),
        )
        put("height_mm", check_real("height_mm", self.height_mm, low=-1e4, high=1e4))
        put("pitch_deg", check_real("pitch_deg", self.pitch_deg, low=-30.0, high=60.0))
        if self.focal_px is not None:
            put("focal_px", check_real("focal_px", self.focal_px, low=10.0, high=1e5))
        put(
            "fill_fraction",
            check_real("fill_fraction", self.fill_fraction, low=0.2, high=0.98),
        )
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
        put("dye_bgr", (bgr[0], bgr[1], bgr[2]))
        put("dye_opacity", check_real("dye_opacity", self.dye_opacity, low=0.3, high=1.0))
        put("light_level", check_real("light_level", self.light_level, low=0.05, high=2.0))
        put("gain_std", check_real("gain_std", self.gain_std, low=0.0, high=0.5))
        put("offset_std", check_real("offset_std", self.offset_std, low=0.0, high=50.0))
        put(
            "color_temp_std",
            check_real("color_temp_std", self.color_temp_std, low=0.0, high=0.3),
        )
        put(
            "highlight_strength",
            check_real("highlight_strength", self.highlight_strength, low=0.0, high=255.0),
        )
        put("noise_std", check_real("noise_std", self.noise_std, low=0.0, high=60.0))
        put("clutter_count", check_int("clutter_count", self.clutter_count, low=0, high=500))
        put(
            "clutter_near_fraction",
            check_real("clutter_near_fraction", self.clutter_near_fraction, low=0.0, high=1.0),
        )
        put(
            "clutter_hue_gap",
            check_int("clutter_hue_gap", self.clutter_hue_gap, low=11, high=90),
        )
        put(
            "occlusion_prob",
            check_real("occlusion_prob", self.occlusion_prob, low=0.0, high=1.0),
        )
        put(
            "occlusion_size",
            check_real("occlusion_size", self.occlusion_size, low=0.05, high=1.0),
        )
        for name in ("clutter",):
            if not isinstance(getattr(self, name), bool):
                raise TypeError(f"{name} must be a bool, got {getattr(self, name)!r}")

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
        z_top = _liquid_top_mm(cfg, level_pct)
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


def _liquid_top_mm(cfg: CameraConfig, level_pct: float) -> float:
    """Height of the liquid's top edge at the wall: surface + meniscus (which cannot be
    higher than the liquid is deep, nor above the brim)."""
    z = level_pct / 100.0 * cfg.max_fill_height_mm
    return min(z + min(cfg.meniscus_mm, z), cfg.brim_height_mm)


@dataclass(frozen=True)
class FrameInfo:
    """What was drawn in one rendered image (for tests and studies)."""

    level_pct: float
    gain: float
    offset: float
    color_temp: float
    n_clutter: int
    occluded: bool


# -- the simulator -----------------------------------------------------------------------------
def _pts(points: np.ndarray, x0: int, y0: int) -> np.ndarray:
    """Points in a sub-image with origin ``(x0, y0)``, fixed-point for cv2's ``shift``."""
    p = np.round((points - np.array([x0, y0], dtype=np.float64)) * _SCALE).astype(np.int32)
    return p.reshape(-1, 1, 2)


def _u8(values: np.ndarray) -> np.ndarray:
    """Round and clip to a contiguous uint8 array."""
    return np.ascontiguousarray(np.clip(np.round(values), 0.0, 255.0).astype(np.uint8))


class CameraSimulator:
    """Renders BGR ``uint8`` images of the receiving container at a given level.

    Parameters
    ----------
    config:
        The camera and scene, :class:`CameraConfig` (default: nominal camera, plant's
        receiving cylinder).
    seed:
        Seed of the simulator's own generator (an int, a SeedSequence, a Generator used as
        is, or ``None`` for OS entropy). Two simulators with the same config and int seed
        render identical image sequences.
    """

    def __init__(self, config: CameraConfig | None = None, seed: SeedLike = None) -> None:
        self._cv2 = require_cv2()
        cfg = CameraConfig() if config is None else config
        if not isinstance(cfg, CameraConfig):
            raise TypeError(f"config must be a CameraConfig, got {type(cfg).__name__}")
        self._cfg = cfg
        self._rng = make_rng(seed)
        self._geo = CameraGeometry.from_config(cfg)
        self._build_static()
        n = cfg.height_px * cfg.width_px * 3
        self._noise_len = n
        self._noise_pos: np.ndarray | None = None
        self._noise_neg: np.ndarray | None = None
        if cfg.noise_std > 0.0:
            bank = self._rng.standard_normal(n + (1 << 18), dtype=np.float32) * cfg.noise_std
            bank = np.clip(np.round(bank), -255.0, 255.0)
            self._noise_pos = np.maximum(bank, 0.0).astype(np.uint8)
            self._noise_neg = np.maximum(-bank, 0.0).astype(np.uint8)

    # -- properties ----------------------------------------------------------------------------
    @property
    def config(self) -> CameraConfig:
        """The camera and scene parameters."""
        return self._cfg

    @property
    def geometry(self) -> CameraGeometry:
        """The projection."""
        return self._geo

    @property
    def rng(self) -> np.random.Generator:
        """The simulator's generator (every random draw comes from it)."""
        return self._rng

    @property
    def container_roi(self) -> tuple[int, int, int, int]:
        """``(x, y, w, h)``: the container's outer silhouette plus a 6 px margin, inside the
        image; the ROI of :func:`nominal_meter`."""
        return self._roi

    @property
    def dye_hue(self) -> int:
        """OpenCV hue (0-179) of the dye colour."""
        return self._dye_hue

    # -- static layers -------------------------------------------------------------------------
    def _build_static(self) -> None:
        cv2, cfg, geo = self._cv2, self._cfg, self._geo
        h_img, w_img = cfg.height_px, cfg.width_px
        ro, r = cfg.radius_mm + cfg.wall_mm, cfg.radius_mm
        outer = np.concatenate(
            [geo.circle(ro, -cfg.base_mm), geo.circle(ro, cfg.brim_height_mm)], axis=0
        )
        margin = 6
        x0 = max(0, math.floor(outer[:, 0].min()) - margin)
        y0 = max(0, math.floor(outer[:, 1].min()) - margin)
        x1 = min(w_img, math.ceil(outer[:, 0].max()) + margin + 1)
        y1 = min(h_img, math.ceil(outer[:, 1].max()) + margin + 1)
        if x1 - x0 < 8 or y1 - y0 < 8:
            raise ValueError(
                "the container is (almost) outside the image; check distance_mm, height_mm, "
                "pitch_deg and focal_px"
            )
        self._roi = (x0, y0, x1 - x0, y1 - y0)
        self._sub = (x0, y0, x1, y1)
        sh, sw = y1 - y0, x1 - x0

        def fill(points: np.ndarray) -> np.ndarray:
            m = np.zeros((sh, sw), dtype=np.uint8)
            hull = cv2.convexHull(_pts(points, x0, y0))
            cv2.fillConvexPoly(m, hull, 255, cv2.LINE_AA, _SHIFT)
            return m.astype(np.float32) / 255.0

        def line(points: np.ndarray, thickness: int) -> np.ndarray:
            m = np.zeros((sh, sw), dtype=np.uint8)
            cv2.polylines(m, [_pts(points, x0, y0)], True, 255, thickness, cv2.LINE_AA, _SHIFT)
            return m.astype(np.float32) / 255.0

        glass = fill(outer)
        cavity = fill(
            np.concatenate([geo.circle(r, 0.0), geo.circle(r, cfg.brim_height_mm)], axis=0)
        )
        wall = np.clip(glass - cavity, 0.0, 1.0)
        rim = np.clip(
            line(geo.circle(ro, cfg.brim_height_mm), 2)
            + line(geo.circle(r, cfg.brim_height_mm), 1)
            + 0.5 * line(geo.circle(ro, -cfg.base_mm), 1)
            + 0.4 * line(geo.circle(r, 0.0), 1),
            0.0,
            1.0,
        )
        # silhouette edges: dark lines at the outer tangents
        u_left, u_right = float(outer[:, 0].min()), float(outer[:, 0].max())
        cols = np.arange(sw, dtype=np.float32) + x0 + 0.5
        edge_prof = np.exp(-0.5 * ((cols - u_left - 1.5) / 1.5) ** 2) + np.exp(
            -0.5 * ((cols - u_right + 1.5) / 1.5) ** 2
        )
        edge = glass * edge_prof[None, :].astype(np.float32)
        mult = 1.0 - 0.10 * glass - 0.30 * wall - 0.45 * edge
        tint = np.array([200.0, 212.0, 196.0], dtype=np.float32)
        add = (0.10 * glass + 0.30 * wall)[..., None] * tint + 90.0 * rim[..., None]
        self._glass_mult = _u8(np.repeat(mult[..., None], 3, axis=2) * 255.0)
        self._glass_add = _u8(add)
        # specular stripes (intensity drawn per image)
        half = 0.5 * (u_right - u_left)
        uc = 0.5 * (u_right + u_left)
        stripes = 1.0 * np.exp(-0.5 * ((cols - (uc - 0.58 * half)) / 2.5) ** 2) + 0.6 * np.exp(
            -0.5 * ((cols - (uc + 0.38 * half)) / 5.0) ** 2
        )
        hl = (glass * stripes[None, :].astype(np.float32))[..., None]
        self._highlight = _u8(np.repeat(hl, 3, axis=2) * 255.0)
        # liquid: shading across the cylinder (darker at the sides)
        liq = geo.circle(r, 0.0)
        lu0, lu1 = float(liq[:, 0].min()), float(liq[:, 0].max())
        rel = (cols - 0.5 * (lu0 + lu1)) / (0.5 * (lu1 - lu0))
        shade = 0.78 + 0.27 * np.sqrt(np.clip(1.0 - rel * rel, 0.0, 1.0))
        dye = np.array(cfg.dye_bgr, dtype=np.float64)
        op = cfg.dye_opacity
        base = (dye * op)[None, None, :] * shade[None, :, None]
        self._liq_base = _u8(np.broadcast_to(base, (sh, sw, 3)))
        filt = (1.0 - op) / 255.0 * dye
        self._liq_filter = (float(filt[0]), float(filt[1]), float(filt[2]), 0.0)
        hsv = cv2.cvtColor(np.array([[cfg.dye_bgr]], dtype=np.uint8), cv2.COLOR_BGR2HSV)
        self._dye_hue = int(hsv[0, 0, 0])
        # background: a wall above the far edge of the table, the table below
        v_table = float(
            geo.project(np.array([0.0]), np.array([350.0]), np.array([-cfg.base_mm]))[0, 1]
        )
        rows = np.arange(h_img, dtype=np.float32)[:, None]
        t = np.clip(rows / max(v_table, 1.0), 0.0, 1.0)
        wall_col = (
            np.array([205.0, 208.0, 212.0]) * (1 - t[..., None])
            + np.array([172.0, 176.0, 182.0]) * t[..., None]
        )
        table = np.array([118.0, 122.0, 126.0]) + 10.0 * (rows[..., None] - v_table) / h_img
        bg = np.where((rows >= v_table)[..., None], table, wall_col)
        self._v_table = v_table
        self._background = np.broadcast_to(
            np.clip(bg, 0, 255).astype(np.uint8), (h_img, w_img, 3)
        ).copy()
        self._outer_span = (u_left, u_right)

    # -- rendering -----------------------------------------------------------------------------
    def _draw_clutter(self, img: np.ndarray, rng: np.random.Generator) -> int:
        cv2, cfg = self._cv2, self._cfg
        n = cfg.clutter_count if cfg.clutter else 0
        if n == 0:
            return 0
        h_img, w_img = cfg.height_px, cfg.width_px
        kind = rng.integers(0, 4, n)
        cu = rng.uniform(0.0, w_img, n)
        cv = rng.uniform(0.0, min(h_img, self._v_table + 0.25 * h_img), n)
        size = rng.uniform(0.04, 0.18, (n, 2)) * h_img
        angle = rng.uniform(0.0, 180.0, n)
        near = rng.random(n) < cfg.clutter_near_fraction
        offset = np.where(
            near,
            cfg.clutter_hue_gap + rng.uniform(0.0, 8.0, n),
            rng.uniform(cfg.clutter_hue_gap, 90.0, n),
        )
        sign = np.where(rng.random(n) < 0.5, -1.0, 1.0)
        hue = np.mod(np.round(self._dye_hue + sign * offset), 180.0)
        grey = rng.random(n) < 0.2
        sat = np.where(grey, rng.uniform(0.0, 30.0, n), rng.uniform(90.0, 255.0, n))
        val = rng.uniform(70.0, 250.0, n)
        tri = rng.uniform(-1.0, 1.0, (n, 3, 2))
        hsv = np.stack([hue, sat, val], axis=-1).round().astype(np.uint8).reshape(n, 1, 3)
        colours = cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR).reshape(n, 3)
        for i in range(n):
            col = tuple(int(c) for c in colours[i])
            c = (int(cu[i]), int(cv[i]))
            a, b = int(size[i, 0] / 2), int(size[i, 1] / 2)
            if kind[i] == 0:
                cv2.rectangle(img, (c[0] - a, c[1] - b), (c[0] + a, c[1] + b), col, -1)
            elif kind[i] == 1:
                cv2.circle(img, c, a, col, -1, cv2.LINE_AA)
            elif kind[i] == 2:
                cv2.ellipse(img, c, (a, max(b // 2, 2)), float(angle[i]), 0, 360, col, -1)
            else:
                p = (np.array(c) + tri[i] * np.array([a, b]) * 1.5).astype(np.int32)
                cv2.fillConvexPoly(img, p.reshape(-1, 1, 2), col, cv2.LINE_AA)
        return n

    def _draw_liquid(self, sub: np.ndarray, level_pct: float) -> None:
        """Composite the liquid into the uint8 sub-image ``sub`` (in place)."""
        cv2, cfg, geo = self._cv2, self._cfg, self._geo
        z = level_pct / 100.0 * cfg.max_fill_height_mm
        if z <= 0.0:
            return
        x0, y0 = self._sub[0], self._sub[1]
        r = cfg.radius_mm
        body_pts = np.concatenate(
            [geo.circle(r, 0.0), geo.circle(r, _liquid_top_mm(cfg, level_pct))], axis=0
        )
        # only the rows the liquid covers (full rows keep the arrays contiguous)
        r0 = max(0, math.floor(body_pts[:, 1].min()) - y0 - 2)
        r1 = min(sub.shape[0], math.ceil(body_pts[:, 1].max()) - y0 + 3)
        if r1 <= r0:
            return
        oy = y0 + r0
        rows = sub[r0:r1]
        shape = rows.shape[:2]
        body = np.zeros(shape, dtype=np.uint8)
        cv2.fillConvexPoly(body, cv2.convexHull(_pts(body_pts, x0, oy)), 255, cv2.LINE_AA, _SHIFT)
        # whitening: the surface reflects the room (20 %), the meniscus line glints (35 %)
        white = np.zeros(shape, dtype=np.uint8)
        cv2.fillConvexPoly(white, _pts(geo.circle(r * 0.985, z), x0, oy), 51, cv2.LINE_AA, _SHIFT)
        z_men = min(z + 0.5 * min(cfg.meniscus_mm, z), cfg.brim_height_mm)
        cv2.polylines(white, [_pts(geo.circle(r, z_men), x0, oy)], True, 89, 1, cv2.LINE_AA, _SHIFT)
        # dye colour (shaded towards the sides) + the background filtered by the dye
        col = cv2.multiply(rows, self._liq_filter)
        cv2.add(col, self._liq_base[r0:r1], dst=col)
        w3 = cv2.cvtColor(white, cv2.COLOR_GRAY2BGR)
        cv2.add(col, cv2.multiply(cv2.bitwise_not(col), w3, scale=1.0 / 255.0), dst=col)
        b3 = cv2.cvtColor(body, cv2.COLOR_GRAY2BGR)
        out = cv2.add(
            cv2.multiply(rows, cv2.bitwise_not(b3), scale=1.0 / 255.0),
            cv2.multiply(col, b3, scale=1.0 / 255.0),
        )
        rows[...] = out

    def _draw_occluder(self, img: np.ndarray, rng: np.random.Generator) -> None:
        cv2, cfg, geo = self._cv2, self._cfg, self._geo
        u_left, u_right = self._outer_span
        width = u_right - u_left
        w_neck = cfg.occlusion_size * width
        side = -1.0 if rng.random() < 0.5 else 1.0
        theta = math.radians(rng.uniform(15.0, 50.0))
        top = float(geo.circle(cfg.radius_mm, cfg.brim_height_mm)[:, 1].min())
        mid = float(geo.circle(cfg.radius_mm, 0.5 * cfg.max_fill_height_mm)[:, 1].max())
        tip = np.array(
            [
                0.5 * (u_left + u_right) + rng.uniform(-0.6, 0.6) * 0.5 * width,
                rng.uniform(top - 0.05 * cfg.height_px, mid),
            ]
        )
        d = np.array([side * math.sin(theta), -math.cos(theta)])  # from the tip outwards
        nrm = np.array([d[1], -d[0]])
        length = 3.0 * (cfg.width_px + cfg.height_px)

        def strip(start: float, stop: float, half_w: float) -> np.ndarray:
            a, b = tip + d * start, tip + d * stop
            p = np.array([a + nrm * half_w, b + nrm * half_w, b - nrm * half_w, a - nrm * half_w])
            return _pts(p, 0, 0)

        neck = (40, 72, 28)  # dark green bottle glass
        cv2.fillConvexPoly(img, strip(0.0, length, 0.5 * w_neck), neck, cv2.LINE_AA, _SHIFT)
        cv2.fillConvexPoly(
            img, strip(0.0, 0.12 * w_neck, 0.58 * w_neck), (30, 55, 22), cv2.LINE_AA, _SHIFT
        )
        cv2.fillConvexPoly(
            img, strip(0.0, length, 0.08 * w_neck), (110, 150, 105), cv2.LINE_AA, _SHIFT
        )
        g0 = rng.uniform(0.8, 1.4) * width
        cv2.fillConvexPoly(
            img, strip(g0, g0 + 0.5 * width, 1.1 * w_neck), (92, 92, 98), cv2.LINE_AA, _SHIFT
        )

    def render_with_info(
        self, level_pct: float, *, occlusion: bool | None = None
    ) -> tuple[np.ndarray, FrameInfo]:
        """Render one image at the true level ``level_pct`` in [0, brim level] %.

        ``occlusion``: ``None`` draws it with ``occlusion_prob`` (one random number, only if
        ``occlusion_prob > 0``); ``True``/``False`` force it. Level 0 draws no liquid at all
        (an empty container). Invalid arguments raise before any random draw.
        """
        cv2, cfg, rng = self._cv2, self._cfg, self._rng
        lv = check_real("level_pct", level_pct, low=0.0, high=cfg.brim_level_pct)
        if occlusion is not None and not isinstance(occlusion, bool):
            raise TypeError(f"occlusion must be None or a bool, got {occlusion!r}")
        img = self._background.copy()
        n_clutter = self._draw_clutter(img, rng)
        x0, y0, x1, y1 = self._sub
        sub = np.ascontiguousarray(img[y0:y1, x0:x1])
        self._draw_liquid(sub, lv)
        # the front glass wall: tint, dark wall bands, rim, specular stripes (uint8 arithmetic
        # of OpenCV: rounded and saturated)
        sub = cv2.multiply(sub, self._glass_mult, scale=1.0 / 255.0)
        cv2.add(sub, self._glass_add, dst=sub)
        if cfg.highlight_strength > 0.0:
            k = cfg.highlight_strength * float(rng.uniform(0.8, 1.2)) / 255.0
            sub = cv2.addWeighted(sub, 1.0, self._highlight, k, 0.0)
        img[y0:y1, x0:x1] = sub
        if occlusion is None:
            occluded = bool(cfg.occlusion_prob > 0.0 and rng.random() < cfg.occlusion_prob)
        else:
            occluded = occlusion
        if occluded:
            self._draw_occluder(img, rng)
        # lighting: gain, offset and colour temperature as one per-channel lookup table
        gain = cfg.light_level * math.exp(cfg.gain_std * float(rng.standard_normal()))
        offset = cfg.offset_std * float(rng.standard_normal())
        temp = cfg.color_temp_std * float(rng.standard_normal())
        chan = np.array([1.0 - temp, 1.0, 1.0 + temp])
        lut = np.arange(256.0)[:, None] * (gain * chan)[None, :] + offset
        lut8 = np.clip(np.round(lut), 0, 255).astype(np.uint8).reshape(256, 1, 3)
        img = np.asarray(cv2.LUT(img, lut8))
        if self._noise_pos is not None and self._noise_neg is not None:
            # img + noise, clipped to [0, 255]: exactly one of pos/neg is non-zero per element
            start = int(rng.integers(0, self._noise_pos.size - self._noise_len + 1))
            pos = self._noise_pos[start : start + self._noise_len].reshape(img.shape)
            neg = self._noise_neg[start : start + self._noise_len].reshape(img.shape)
            cv2.add(img, pos, dst=img)
            cv2.subtract(img, neg, dst=img)
        info = FrameInfo(lv, gain, offset, temp, n_clutter, occluded)
        return img, info

    def render(self, level_pct: float, *, occlusion: bool | None = None) -> np.ndarray:
        """Render one BGR ``uint8`` image at the true level ``level_pct`` (see
        :meth:`render_with_info`)."""
        return self.render_with_info(level_pct, occlusion=occlusion)[0]

    def level_meter(self, **kwargs: Any) -> LevelMeter:
        """:func:`nominal_meter` for this simulator's camera."""
        return nominal_meter(self, **kwargs)


# -- the meter for the simulated camera --------------------------------------------------------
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


# -- examples ----------------------------------------------------------------------------------
def render_example_images(
    out_dir: str | os.PathLike[str],
    levels: Sequence[float] = (15.0, 40.0, 65.0, 90.0),
    seed: SeedLike = 0,
    config: CameraConfig | None = None,
) -> dict[str, str]:
    """Write rendered images to ``out_dir`` (created if missing) so that ``uamcts perceive``
    can be tried on them: ``full.png`` (100 %), ``level_<L>.png`` per level and
    ``params.txt`` with the ROI, HSV range, ``ar_full``, ``ar_empty`` and ``min_area`` of
    :func:`nominal_meter` (whose calibration images are not written). Returns
    ``{name: path}``."""
    sim = CameraSimulator(config, seed)
    top = sim.config.brim_level_pct
    lv = [check_real(f"levels[{i}]", v, low=0.0, high=top) for i, v in enumerate(levels)]
    out = os.fspath(out_dir)
    os.makedirs(out, exist_ok=True)
    meter = nominal_meter(sim)
    paths: dict[str, str] = {}

    def write(name: str, img: np.ndarray) -> None:
        paths[name] = imwrite(os.path.join(out, name), img)

    write("full.png", sim.render(100.0, occlusion=False))
    for v in lv:
        write(f"level_{v:05.1f}.png", sim.render(v))
    x, y, w, h = meter.roi
    lines = [
        "# rendered by uamcts.pouring.camera.render_example_images",
        f"roi = {x},{y},{w},{h}",
        "hsv_low = {},{},{}".format(*meter.hsv_low),
        "hsv_high = {},{},{}".format(*meter.hsv_high),
        f"blur_ksize = {meter.blur_ksize}",
        f"ar_full = {meter.ar_full:.6f}",
        "# ar_empty: the two-point correction; 0 gives the paper's l = 100 ar / ar_full",
        f"ar_empty = {meter.ar_empty:.6f}",
        f"min_area = {meter.min_area:.1f}",
        "# true levels (%) of the images",
        *(f"level_{v:05.1f}.png = {v:g}" for v in lv),
    ]
    p = os.path.join(out, "params.txt")
    with open(p, "w", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n")
    paths["params.txt"] = p
    return paths


# -- robustness study --------------------------------------------------------------------------
def robustness_conditions() -> dict[str, CameraConfig]:
    """The conditions of :func:`robustness_study`, each a change of the nominal camera."""
    nominal = CameraConfig()
    dim: dict[str, Any] = {"light_level": 0.35}
    noisy: dict[str, Any] = {"noise_std": 12.0}
    clutter: dict[str, Any] = {
        "clutter_count": 45,
        "clutter_near_fraction": 0.7,
        "clutter_hue_gap": 12,
    }
    occl: dict[str, Any] = {"occlusion_prob": 1.0, "occlusion_size": 0.3}
    return {
        "nominal": nominal,
        "dim light (gain 0.35)": replace(nominal, **dim),
        "very dim light (gain 0.2)": replace(nominal, light_level=0.2),
        "strong noise (std 12 DN)": replace(nominal, **noisy),
        "very strong noise (std 30 DN)": replace(nominal, noise_std=30.0),
        "heavy clutter (45 shapes, 70 % near hue, gap 12)": replace(nominal, **clutter),
        "occlusion (neck 0.3 wide, every image)": replace(nominal, **occl),
        "large occlusion (neck 0.8 wide, every image)": replace(
            nominal, occlusion_prob=1.0, occlusion_size=0.8
        ),
        "strong highlights (160 DN)": replace(nominal, highlight_strength=160.0),
        "combined (dim 0.35, noise 12, heavy clutter, occlusion 0.3)": replace(
            nominal, **dim, **noisy, **clutter, **occl
        ),
    }


@dataclass(frozen=True)
class RobustnessRow:
    """Error statistics of one condition (levels in %; errors in % level). ``mean_abs``,
    ``p95_abs``, ``max_abs`` and ``bias`` are over the images where a blob was found;
    ``failure_rate`` counts :class:`NoLiquidFound` or an absolute error > 5 %."""

    condition: str
    formula: str
    n: int
    mean_abs: float
    p95_abs: float
    max_abs: float
    bias: float
    n_no_liquid: int
    failure_rate: float


def robustness_study(
    n_per_level: int = 5,
    seed: int = 0,
    levels: Sequence[float] | None = None,
    conditions: dict[str, CameraConfig] | None = None,
    include_paper_formula: bool = True,
) -> list[RobustnessRow]:
    """Measure the error distribution of the camera level under each condition.

    The meter is :func:`nominal_meter` of the *nominal* camera (calibrated once, as in a lab),
    then applied unchanged to every condition. For each condition a simulator seeded from
    ``(seed, condition index)`` renders ``n_per_level`` images per level (default levels
    5, 10, ..., 95 %), read through :class:`CameraLevelSensor` (so clipped to
    ``[0, brim level]``, as the experiments see it). With ``include_paper_formula`` a first
    row gives the nominal camera measured with the paper's uncorrected
    ``l = 100 ar / ar_full``.
    """
    n_per_level = check_int("n_per_level", n_per_level, low=1, high=10_000)
    seed = check_int("seed", seed, low=0)
    lv = np.arange(5.0, 96.0, 5.0) if levels is None else np.asarray(levels, dtype=np.float64)
    conds = robustness_conditions() if conditions is None else dict(conditions)
    meters: dict[str, LevelMeter] = {"affine": nominal_meter(formula="affine")}
    jobs: list[tuple[str, str, CameraConfig, int]] = []
    if include_paper_formula:
        meters["paper"] = nominal_meter(formula="paper")
        jobs.append(("nominal", "paper", CameraConfig(), 0))
    for i, (name, cfg) in enumerate(conds.items()):
        jobs.append((name, "affine", cfg, i))
    rows: list[RobustnessRow] = []
    for name, formula, cfg, idx in jobs:
        sensor = CameraLevelSensor(
            CameraSimulator(cfg, np.random.SeedSequence([seed, idx])), meters[formula]
        )
        errors: list[float] = []
        n_none = 0
        for level in lv:
            for _ in range(n_per_level):
                try:
                    errors.append(sensor.read(float(level)) - float(level))
                except NoLiquidFound:
                    n_none += 1
        err = np.asarray(errors)
        ab = np.abs(err)
        n = len(lv) * n_per_level
        nan = float("nan")
        rows.append(
            RobustnessRow(
                condition=name,
                formula=formula,
                n=n,
                mean_abs=float(ab.mean()) if ab.size else nan,
                p95_abs=float(np.percentile(ab, 95)) if ab.size else nan,
                max_abs=float(ab.max()) if ab.size else nan,
                bias=float(err.mean()) if err.size else nan,
                n_no_liquid=n_none,
                failure_rate=(n_none + int(np.sum(ab > 5.0))) / n,
            )
        )
    return rows


def accuracy_by_level(
    levels: Sequence[float] = (
        0.5,
        1.0,
        2.0,
        5.0,
        25.0,
        50.0,
        75.0,
        95.0,
        100.0,
        105.0,
        110.0,
        115.0,
    ),
    n_per_level: int = 10,
    seed: int = 0,
    formula: Formula = "affine",
    config: CameraConfig | None = None,
) -> list[tuple[float, float, float, int]]:
    """Per true level: ``(level, mean error, max abs error, images without a blob)`` of the
    raw (unclipped) :func:`nominal_meter` reading, ``n_per_level`` images each."""
    n_per_level = check_int("n_per_level", n_per_level, low=1, high=10_000)
    sim = CameraSimulator(config, check_int("seed", seed, low=0))
    meter = nominal_meter(sim, formula=formula)
    out: list[tuple[float, float, float, int]] = []
    for level in levels:
        lv = check_real("level", level, low=0.0, high=sim.config.brim_level_pct)
        errs: list[float] = []
        n_none = 0
        for _ in range(n_per_level):
            try:
                errs.append(meter.measure(sim.render(lv)) - lv)
            except NoLiquidFound:
                n_none += 1
        e = np.asarray(errs)
        nan = float("nan")
        out.append(
            (
                lv,
                float(e.mean()) if e.size else nan,
                float(np.abs(e).max()) if e.size else nan,
                n_none,
            )
        )
    return out


def format_robustness_table(rows: Sequence[RobustnessRow]) -> str:
    """The rows as a Markdown table."""
    head = [
        "| condition | formula | n | mean abs err | 95th pct | max | bias | no blob | failures |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    body = [
        f"| {r.condition} | {r.formula} | {r.n} | {r.mean_abs:.2f} | {r.p95_abs:.2f} | "
        f"{r.max_abs:.2f} | {r.bias:+.2f} | {r.n_no_liquid} | {100 * r.failure_rate:.1f} % |"
        for r in rows
    ]
    return "\n".join(head + body)


def _main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m uamcts.pouring.camera")
    parser.add_argument("--robustness", action="store_true", help="print the robustness table")
    parser.add_argument("--n-per-level", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--by-level", action="store_true", help="print accuracy by level")
    parser.add_argument("--examples", metavar="DIR", help="write example images to DIR")
    args = parser.parse_args(argv)
    if args.by_level:
        print("| true level | mean error | max abs error | no blob |\n|---|---|---|---|")
        for lv, mean, mx, none in accuracy_by_level(n_per_level=args.n_per_level, seed=args.seed):
            print(f"| {lv:g} | {mean:+.2f} | {mx:.2f} | {none} |")
    if args.examples:
        for p in render_example_images(args.examples, seed=args.seed).values():
            print(p)
    if args.robustness:
        print(format_robustness_table(robustness_study(args.n_per_level, args.seed)))
    if not (args.examples or args.robustness or args.by_level):
        parser.print_help()
    return 0


if __name__ == "__main__":
    raise SystemExit(_main())
