"""The simulated camera's renderer: :class:`CameraSimulator`.

Composes one BGR image per call from the static scene (:mod:`.scene`), the liquid at the
requested level, random clutter, an optional occluder, lighting and sensor noise; every
random draw comes from the simulator's own generator. See ``docs/perception.md`` ("The
simulated camera").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from uamcts._validation import check_real
from uamcts.pouring.camera.absorption import (
    MAX_CONCENTRATION,
    BeerLambertDye,
    PanelLayout,
    panel_layout,
)
from uamcts.pouring.camera.config import CameraConfig, CameraGeometry, liquid_top_mm
from uamcts.pouring.camera.scene import SHIFT, build_scene, fixed_point
from uamcts.pouring.perception import require_cv2
from uamcts.pouring.plant import SeedLike, make_rng

if TYPE_CHECKING:
    from uamcts.pouring.perception import LevelMeter

__all__ = ["CameraSimulator", "FrameInfo"]


@dataclass(frozen=True)
class FrameInfo:
    """What was drawn in one rendered image (for tests and studies)."""

    level_pct: float
    gain: float
    offset: float
    color_temp: float
    n_clutter: int
    occluded: bool
    concentration: float | None = None  # g/l, when rendered by Beer-Lambert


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
    absorption:
        The dye's Beer-Lambert absorption and backlight, :class:`BeerLambertDye` (default:
        its defaults), used only by renders with a ``concentration``.
    """

    def __init__(
        self,
        config: CameraConfig | None = None,
        seed: SeedLike = None,
        *,
        absorption: BeerLambertDye | None = None,
    ) -> None:
        self._cv2 = require_cv2()
        cfg = CameraConfig() if config is None else config
        if not isinstance(cfg, CameraConfig):
            raise TypeError(f"config must be a CameraConfig, got {type(cfg).__name__}")
        self._cfg = cfg
        self._rng = make_rng(seed)
        self._geo = CameraGeometry.from_config(cfg)
        dye = BeerLambertDye() if absorption is None else absorption
        if not isinstance(dye, BeerLambertDye):
            raise TypeError(f"absorption must be a BeerLambertDye, got {type(dye).__name__}")
        self._dye = dye
        self._panel: PanelLayout | None = None  # built on first use (a render with a dye)
        self._scene = build_scene(self._cv2, cfg, self._geo)
        # sensor noise: a bank of normal samples drawn once, used at a random offset per
        # image (a full-size normal draw per image would cost ~10 ms)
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
        image; the ROI of :func:`~uamcts.pouring.camera.sensor.nominal_meter`."""
        return self._scene.roi

    @property
    def absorption(self) -> BeerLambertDye:
        """The dye's Beer-Lambert absorption (renders with a ``concentration``)."""
        return self._dye

    @property
    def panel(self) -> PanelLayout:
        """The backlight panel's pixel geometry (raises ``ValueError`` if it does not fit
        beside the container in the image)."""
        if self._panel is None:
            self._panel = panel_layout(self._cfg, self._geo)
        return self._panel

    @property
    def dye_hue(self) -> int:
        """OpenCV hue (0-179) of the dye colour."""
        return self._scene.dye_hue

    # -- rendering -----------------------------------------------------------------------------
    def _draw_clutter(self, img: np.ndarray, rng: np.random.Generator) -> int:
        cv2, cfg = self._cv2, self._cfg
        n = cfg.clutter_count if cfg.clutter else 0
        if n == 0:
            return 0
        h_img, w_img = cfg.height_px, cfg.width_px
        kind = rng.integers(0, 4, n)
        cu = rng.uniform(0.0, w_img, n)
        cv = rng.uniform(0.0, min(h_img, self._scene.v_table + 0.25 * h_img), n)
        size = rng.uniform(0.04, 0.18, (n, 2)) * h_img
        angle = rng.uniform(0.0, 180.0, n)
        near = rng.random(n) < cfg.clutter_near_fraction
        offset = np.where(
            near,
            cfg.clutter_hue_gap + rng.uniform(0.0, 8.0, n),
            rng.uniform(cfg.clutter_hue_gap, 90.0, n),
        )
        sign = np.where(rng.random(n) < 0.5, -1.0, 1.0)
        hue = np.mod(np.round(self._scene.dye_hue + sign * offset), 180.0)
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

    def _draw_panel(self, img: np.ndarray) -> None:
        """The backlight panel with its dark frame, in front of the wall and the clutter."""
        (px0, py0, px1, py1), (ix0, iy0, ix1, iy1) = self.panel.panel, self.panel.inner
        img[py0:py1, px0:px1] = self._dye.frame_bgr
        img[iy0:iy1, ix0:ix1] = self._dye.backlight_bgr

    def _draw_liquid(
        self, sub: np.ndarray, level_pct: float, transmit: np.ndarray | None = None
    ) -> None:
        """Composite the liquid into the uint8 sub-image ``sub`` (in place); ``transmit``
        (B, G, R transmittances) replaces the dye's opaque colour by Beer-Lambert."""
        cv2, cfg, geo = self._cv2, self._cfg, self._geo
        z = level_pct / 100.0 * cfg.max_fill_height_mm
        if z <= 0.0:
            return
        x0, y0 = self._scene.sub[0], self._scene.sub[1]
        r = cfg.radius_mm
        body_pts = np.concatenate(
            [geo.circle(r, 0.0), geo.circle(r, liquid_top_mm(cfg, level_pct))], axis=0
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
        cv2.fillConvexPoly(
            body, cv2.convexHull(fixed_point(body_pts, x0, oy)), 255, cv2.LINE_AA, SHIFT
        )
        # whitening: the surface reflects the room (20 %), the meniscus line glints (35 %)
        white = np.zeros(shape, dtype=np.uint8)
        cv2.fillConvexPoly(
            white, fixed_point(geo.circle(r * 0.985, z), x0, oy), 51, cv2.LINE_AA, SHIFT
        )
        z_men = min(z + 0.5 * min(cfg.meniscus_mm, z), cfg.brim_height_mm)
        cv2.polylines(
            white, [fixed_point(geo.circle(r, z_men), x0, oy)], True, 89, 1, cv2.LINE_AA, SHIFT
        )
        if transmit is None:
            # dye colour (shaded towards the sides) + the background filtered by the dye
            col = cv2.multiply(rows, self._scene.liq_filter)
            cv2.add(col, self._scene.liq_base[r0:r1], dst=col)
        else:  # Beer-Lambert: the backlight behind, times the transmittance
            col = cv2.multiply(rows, (*(float(t) for t in transmit), 0.0))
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
        u_left, u_right = self._scene.outer_span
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
            return fixed_point(p, 0, 0)

        neck = (40, 72, 28)  # dark green bottle glass
        cv2.fillConvexPoly(img, strip(0.0, length, 0.5 * w_neck), neck, cv2.LINE_AA, SHIFT)
        cv2.fillConvexPoly(
            img, strip(0.0, 0.12 * w_neck, 0.58 * w_neck), (30, 55, 22), cv2.LINE_AA, SHIFT
        )
        cv2.fillConvexPoly(
            img, strip(0.0, length, 0.08 * w_neck), (110, 150, 105), cv2.LINE_AA, SHIFT
        )
        g0 = rng.uniform(0.8, 1.4) * width
        cv2.fillConvexPoly(
            img, strip(g0, g0 + 0.5 * width, 1.1 * w_neck), (92, 92, 98), cv2.LINE_AA, SHIFT
        )

    def render_with_info(
        self,
        level_pct: float,
        *,
        occlusion: bool | None = None,
        concentration: float | None = None,
    ) -> tuple[np.ndarray, FrameInfo]:
        """Render one image at the true level ``level_pct`` in [0, brim level] %.

        ``occlusion``: ``None`` draws it with ``occlusion_prob`` (one random number, only if
        ``occlusion_prob > 0``); ``True``/``False`` force it. Level 0 draws no liquid at all
        (an empty container). ``concentration`` (g/l, in [0, 1000]): the backlight panel
        stands behind the container and the liquid's colour follows Beer-Lambert
        (:class:`BeerLambertDye`); ``None`` (default) renders the pouring scene unchanged.
        Invalid arguments raise before any random draw.
        """
        cv2, cfg, rng = self._cv2, self._cfg, self._rng
        lv = check_real("level_pct", level_pct, low=0.0, high=cfg.brim_level_pct)
        transmit = None
        if concentration is not None:
            conc = check_real("concentration", concentration, low=0.0, high=MAX_CONCENTRATION)
            transmit = 10.0 ** (-self._dye.absorbance(conc, cfg))
            self.panel  # noqa: B018  (raises before any random draw if it does not fit)
        if occlusion is not None and not isinstance(occlusion, bool):
            raise TypeError(f"occlusion must be None or a bool, got {occlusion!r}")
        scene = self._scene
        img = scene.background.copy()
        n_clutter = self._draw_clutter(img, rng)
        if transmit is not None:
            self._draw_panel(img)
        x0, y0, x1, y1 = scene.sub
        sub = np.ascontiguousarray(img[y0:y1, x0:x1])
        self._draw_liquid(sub, lv, transmit)
        # the front glass wall: tint, dark wall bands, rim, specular stripes (uint8 arithmetic
        # of OpenCV: rounded and saturated)
        sub = cv2.multiply(sub, scene.glass_mult, scale=1.0 / 255.0)
        cv2.add(sub, scene.glass_add, dst=sub)
        if cfg.highlight_strength > 0.0:
            k = cfg.highlight_strength * float(rng.uniform(0.8, 1.2)) / 255.0
            sub = cv2.addWeighted(sub, 1.0, scene.highlight, k, 0.0)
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
        conc_info = None if transmit is None else conc
        info = FrameInfo(lv, gain, offset, temp, n_clutter, occluded, conc_info)
        return img, info

    def render(
        self,
        level_pct: float,
        *,
        occlusion: bool | None = None,
        concentration: float | None = None,
    ) -> np.ndarray:
        """Render one BGR ``uint8`` image at the true level ``level_pct`` (see
        :meth:`render_with_info`)."""
        return self.render_with_info(level_pct, occlusion=occlusion, concentration=concentration)[0]

    def level_meter(self, **kwargs: Any) -> LevelMeter:
        """:func:`~uamcts.pouring.camera.sensor.nominal_meter` for this simulator's camera."""
        from uamcts.pouring.camera.sensor import nominal_meter  # the sensor builds on this

        return nominal_meter(self, **kwargs)
