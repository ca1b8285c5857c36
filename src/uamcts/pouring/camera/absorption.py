"""Beer-Lambert colour of the dyed liquid and the backlight panel of the simulated camera.

:class:`BeerLambertDye` holds the dye's molar-style absorptivities per colour channel, the
path length through the liquid and the backlight panel that stands behind the container
when a concentration is rendered; :func:`panel_layout` gives the panel's pixel geometry,
shared by the renderer and :class:`~uamcts.pouring.camera.concentration.ConcentrationMeter`.
See ``docs/perception.md`` ("Concentration (Beer-Lambert)").
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from uamcts._validation import check_int, check_real
from uamcts.pouring.camera.config import CameraConfig, CameraGeometry

__all__ = ["MAX_CONCENTRATION", "BeerLambertDye", "PanelLayout", "panel_layout"]

#: Largest concentration (g/l) the renderer accepts.
MAX_CONCENTRATION = 1000.0


@dataclass(frozen=True)
class BeerLambertDye:
    """The dye's absorption and the backlight (frozen, validated).

    Per channel (B, G, R) the light through the liquid is ``I = I0 * 10**(-eps c l)``:
    ``epsilon_bgr`` in l/(g cm), ``c`` in g/l, ``l`` = ``path_mm`` / 10 cm (``None``: the
    container's inner diameter, the path along the line of sight through the axis; the
    same for every pixel of the liquid). Defaults: absorbance 0.05 / 0.40 / 0.90 (B/G/R)
    at 10 g/l through 80 mm, a blue like the pouring dye. ``backlight_bgr`` is ``I0``,
    the diffuse panel right behind the container; ``frame_bgr`` its dark frame, both seen
    directly beside the glass, where the meter reads its per-image lighting reference.
    """

    epsilon_bgr: tuple[float, float, float] = (0.000625, 0.005, 0.01125)
    path_mm: float | None = None
    backlight_bgr: tuple[int, int, int] = (200, 200, 200)
    frame_bgr: tuple[int, int, int] = (40, 40, 40)

    def __post_init__(self) -> None:
        eps = self.epsilon_bgr
        if not isinstance(eps, Sequence) or len(eps) != 3:
            raise ValueError(f"epsilon_bgr must be 3 absorptivities (B, G, R), got {eps!r}")
        e = tuple(check_real(f"epsilon_bgr[{i}]", v, low=0.0, high=1.0) for i, v in enumerate(eps))
        object.__setattr__(self, "epsilon_bgr", e)
        if self.path_mm is not None:
            p = check_real("path_mm", self.path_mm, low=0.0, high=2000.0, low_open=True)
            object.__setattr__(self, "path_mm", p)
        for name in ("backlight_bgr", "frame_bgr"):
            v = getattr(self, name)
            if not isinstance(v, Sequence) or len(v) != 3:
                raise ValueError(f"{name} must be 3 integers (B, G, R), got {v!r}")
            c = tuple(check_int(f"{name}[{i}]", x, low=0, high=255) for i, x in enumerate(v))
            object.__setattr__(self, name, c)
        if min(self.backlight_bgr) <= max(self.frame_bgr):
            raise ValueError("backlight_bgr must be brighter than frame_bgr in every channel")

    def path_cm(self, cfg: CameraConfig) -> float:
        """The path length ``l`` (cm) through the liquid of ``cfg``'s container."""
        return (2.0 * cfg.radius_mm if self.path_mm is None else self.path_mm) / 10.0

    def absorbance(self, concentration: float, cfg: CameraConfig) -> np.ndarray:
        """``eps c l`` per channel (B, G, R) at ``concentration`` g/l."""
        c = check_real("concentration", concentration, low=0.0, high=MAX_CONCENTRATION)
        return np.asarray(self.epsilon_bgr) * c * self.path_cm(cfg)


@dataclass(frozen=True)
class PanelLayout:
    """Pixel geometry of the backlight panel (image coordinates, half-open ranges).

    ``panel`` and ``inner`` are ``(x0, y0, x1, y1)`` of the frame's outside and of the
    bright part; ``bright`` and ``dark`` are the column ranges, left and right of the
    glass, where the panel and its frame are seen directly (no glass in front)."""

    panel: tuple[int, int, int, int]
    inner: tuple[int, int, int, int]
    bright: tuple[tuple[int, int], tuple[int, int]]
    dark: tuple[tuple[int, int], tuple[int, int]]


def panel_layout(cfg: CameraConfig, geo: CameraGeometry) -> PanelLayout:
    """The panel behind ``cfg``'s container: 30 px wider than the glass on each side with an
    8 px dark frame, from above the brim to below the base."""
    ro = cfg.radius_mm + cfg.wall_mm
    pts = np.concatenate([geo.circle(ro, -cfg.base_mm), geo.circle(ro, cfg.brim_height_mm)])
    u0, u1 = math.floor(pts[:, 0].min()), math.ceil(pts[:, 0].max())
    v0, v1 = math.floor(pts[:, 1].min()), math.ceil(pts[:, 1].max())
    w, h = cfg.width_px, cfg.height_px
    px0, px1 = max(0, u0 - 30), min(w, u1 + 31)
    py0, py1 = max(0, v0 - 12), min(h, v1 + 8)
    frame = 8
    inner = (px0 + frame, py0 + frame, px1 - frame, py1 - frame)
    bright = ((inner[0] + 2, u0 - 6), (u1 + 7, inner[2] - 2))
    dark = ((px0 + 2, px0 + frame - 2), (px1 - frame + 2, px1 - 2))
    if min(b - a for a, b in (*bright, *dark)) < 2:
        raise ValueError("the backlight panel does not fit beside the container in the image")
    return PanelLayout((px0, py0, px1, py1), inner, bright, dark)
