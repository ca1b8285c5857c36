"""The static scene of the simulated camera, computed once per simulator.

Everything of an image that does not change from image to image: the region around the
container, the glass layers (tint, wall bands, edges, rim, specular stripes), the liquid's
shaded dye colour and filter, and the wall-and-table background. :mod:`.render` composes
images from these layers. See ``docs/perception.md`` ("Appearance").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from uamcts.pouring.camera.config import CameraConfig, CameraGeometry

__all__ = ["SHIFT", "SceneLayers", "build_scene", "fixed_point", "to_uint8"]

SHIFT = 4  # sub-pixel bits of the cv2 polygon drawing
_SCALE = float(1 << SHIFT)


def fixed_point(points: np.ndarray, x0: int, y0: int) -> np.ndarray:
    """Points in a sub-image with origin ``(x0, y0)``, fixed-point for cv2's ``shift``."""
    p = np.round((points - np.array([x0, y0], dtype=np.float64)) * _SCALE).astype(np.int32)
    return p.reshape(-1, 1, 2)


def to_uint8(values: np.ndarray) -> np.ndarray:
    """Round and clip to a contiguous uint8 array."""
    return np.ascontiguousarray(np.clip(np.round(values), 0.0, 255.0).astype(np.uint8))


@dataclass(frozen=True, eq=False)
class SceneLayers:
    """The static layers of one camera. Arrays cover the sub-image ``sub`` around the
    container (``x0, y0, x1, y1``), except ``background``, which is the whole image."""

    roi: tuple[int, int, int, int]  # (x, y, w, h): the container plus a 6 px margin
    sub: tuple[int, int, int, int]  # the same region as (x0, y0, x1, y1)
    glass_mult: np.ndarray  # uint8 BGR, a factor x / 255: darkening by glass, walls, edges
    glass_add: np.ndarray  # uint8 BGR: the glass's own light (tint, walls, rim)
    highlight: np.ndarray  # uint8 BGR: the specular stripes at full strength
    liq_base: np.ndarray  # uint8 BGR: the dye's colour times its opacity, shaded
    liq_filter: tuple[float, float, float, float]  # factor of the background behind the dye
    dye_hue: int  # OpenCV hue (0-179) of the dye
    v_table: float  # image row of the table's far edge
    background: np.ndarray  # uint8 BGR: the wall and the table, full image
    outer_span: tuple[float, float]  # left and right image column of the glass


def build_scene(cv2: Any, cfg: CameraConfig, geo: CameraGeometry) -> SceneLayers:
    """The static layers of ``cfg`` seen through ``geo`` (``cv2`` is the OpenCV module)."""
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
    sh, sw = y1 - y0, x1 - x0

    def fill(points: np.ndarray) -> np.ndarray:
        m = np.zeros((sh, sw), dtype=np.uint8)
        hull = cv2.convexHull(fixed_point(points, x0, y0))
        cv2.fillConvexPoly(m, hull, 255, cv2.LINE_AA, SHIFT)
        return m.astype(np.float32) / 255.0

    def line(points: np.ndarray, thickness: int) -> np.ndarray:
        m = np.zeros((sh, sw), dtype=np.uint8)
        cv2.polylines(m, [fixed_point(points, x0, y0)], True, 255, thickness, cv2.LINE_AA, SHIFT)
        return m.astype(np.float32) / 255.0

    glass = fill(outer)
    cavity = fill(np.concatenate([geo.circle(r, 0.0), geo.circle(r, cfg.brim_height_mm)], axis=0))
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
    glass_mult = to_uint8(np.repeat(mult[..., None], 3, axis=2) * 255.0)
    glass_add = to_uint8(add)
    # specular stripes (intensity drawn per image)
    half = 0.5 * (u_right - u_left)
    uc = 0.5 * (u_right + u_left)
    stripes = 1.0 * np.exp(-0.5 * ((cols - (uc - 0.58 * half)) / 2.5) ** 2) + 0.6 * np.exp(
        -0.5 * ((cols - (uc + 0.38 * half)) / 5.0) ** 2
    )
    hl = (glass * stripes[None, :].astype(np.float32))[..., None]
    highlight = to_uint8(np.repeat(hl, 3, axis=2) * 255.0)
    # liquid: shading across the cylinder (darker at the sides)
    liq = geo.circle(r, 0.0)
    lu0, lu1 = float(liq[:, 0].min()), float(liq[:, 0].max())
    rel = (cols - 0.5 * (lu0 + lu1)) / (0.5 * (lu1 - lu0))
    shade = 0.78 + 0.27 * np.sqrt(np.clip(1.0 - rel * rel, 0.0, 1.0))
    dye = np.array(cfg.dye_bgr, dtype=np.float64)
    op = cfg.dye_opacity
    base = (dye * op)[None, None, :] * shade[None, :, None]
    liq_base = to_uint8(np.broadcast_to(base, (sh, sw, 3)))
    filt = (1.0 - op) / 255.0 * dye
    liq_filter = (float(filt[0]), float(filt[1]), float(filt[2]), 0.0)
    hsv = cv2.cvtColor(np.array([[cfg.dye_bgr]], dtype=np.uint8), cv2.COLOR_BGR2HSV)
    dye_hue = int(hsv[0, 0, 0])
    # background: a wall above the far edge of the table, the table below
    v_table = float(geo.project(np.array([0.0]), np.array([350.0]), np.array([-cfg.base_mm]))[0, 1])
    rows = np.arange(h_img, dtype=np.float32)[:, None]
    t = np.clip(rows / max(v_table, 1.0), 0.0, 1.0)
    wall_col = (
        np.array([205.0, 208.0, 212.0]) * (1 - t[..., None])
        + np.array([172.0, 176.0, 182.0]) * t[..., None]
    )
    table = np.array([118.0, 122.0, 126.0]) + 10.0 * (rows[..., None] - v_table) / h_img
    bg = np.where((rows >= v_table)[..., None], table, wall_col)
    background = np.broadcast_to(np.clip(bg, 0, 255).astype(np.uint8), (h_img, w_img, 3)).copy()
    return SceneLayers(
        roi=(x0, y0, x1 - x0, y1 - y0),
        sub=(x0, y0, x1, y1),
        glass_mult=glass_mult,
        glass_add=glass_add,
        highlight=highlight,
        liq_base=liq_base,
        liq_filter=liq_filter,
        dye_hue=dye_hue,
        v_table=v_table,
        background=background,
        outer_span=(u_left, u_right),
    )
