"""The camera measurement of the dye concentration by Beer-Lambert.

:class:`ConcentrationMeter` reads the mean colour of a fixed liquid region of an image
rendered with a concentration (:meth:`CameraSimulator.render`), corrects the lighting with
the backlight panel seen beside the glass, converts it to absorbance against a blank and
inverts a two-reference calibration; :func:`nominal_concentration_meter` calibrates one on
the simulator; :class:`CameraConcentrationSensor` renders and measures in one call;
:func:`concentration_accuracy` is the accuracy table. See ``docs/perception.md``
("Concentration (Beer-Lambert)").
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from uamcts._validation import check_int, check_real
from uamcts.pouring.camera.absorption import BeerLambertDye
from uamcts.pouring.camera.config import CameraConfig
from uamcts.pouring.camera.render import CameraSimulator
from uamcts.pouring.plant import SeedLike

__all__ = [
    "CameraConcentrationSensor",
    "ConcentrationAccuracyRow",
    "ConcentrationMeter",
    "concentration_accuracy",
    "nominal_concentration_meter",
]

_MARGIN = 4  # px kept clear of the surface ellipse, the base's arcs and the region's edges
_MIN_ROWS = 6  # fewest image rows of the liquid region


def _stray_corrected(a_app: np.ndarray | float, s: float) -> np.ndarray:
    """Absorbance with a stray-light fraction ``s`` of the blank removed."""
    t = (1.0 + s) * np.power(10.0, -np.asarray(a_app, dtype=np.float64)) - s
    return np.asarray(-np.log10(np.maximum(t, 1e-6)))


def _solve_stray(a1: float, a2: float, c1: float, c2: float) -> float:
    """The stray fraction ``s >= 0`` that makes both references' absorbance proportional to
    their concentration (0 if the apparent absorbance already is, or more than)."""

    def h(s: float) -> float:
        return float(_stray_corrected(a2, s) * c1 - _stray_corrected(a1, s) * c2)

    if a2 <= 0.0 or h(0.0) >= 0.0:
        return 0.0
    t2 = 10.0**-a2
    hi = 0.999 * t2 / (1.0 - t2) if t2 < 1.0 else 1.0
    if h(hi) < 0.0:
        return hi
    lo = 0.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if h(mid) < 0.0 else (lo, mid)
    return 0.5 * (lo + hi)


class ConcentrationMeter:
    """Concentration (g/l) from the liquid's colour, calibrated with a blank and two
    reference solutions.

    Region (known geometry at the given level): the central quarter of the liquid's width
    (clear of the specular stripes); the rows from the front of the surface ellipse to the
    front arc of the inner bottom, minus the back arcs of the inner bottom and of the outer
    base (rim lines seen through the liquid); 4 px margins. It needs at least 6 rows, i.e.
    ``level_pct >= min_level_pct``.

    Lighting: per channel, the panel's bright part and dark frame beside the glass (same
    rows) give the image's gain and offset, which are undone. Absorbance
    ``A = -log10(I / I0)`` against the blank's ``I0``.

    Calibration (:meth:`calibrate`): the stray-light fraction ``s`` of the blank (the
    glass's own light in front of the liquid) that makes the two references' absorbance
    proportional to concentration on the most absorbing channel; then, per channel,
    ``A = a + b c`` through the two stray-corrected references. A reading is the weighted
    least-squares ``c`` over the channels with ``b * concentrate >= 0.05``, weights
    ``(b T)^2``.
    """

    def __init__(self, sim: CameraSimulator, concentrate: float) -> None:
        if not isinstance(sim, CameraSimulator):
            raise TypeError(f"sim must be a CameraSimulator, got {type(sim).__name__}")
        self.concentrate = check_real(
            "concentrate", concentrate, low=0.0, high=1000.0, low_open=True
        )
        cfg, geo = sim.config, sim.geometry
        self._cfg = cfg
        self._geo = geo
        self._panel = sim.panel
        self._dye = sim.absorption
        r = cfg.radius_mm
        liq = geo.circle(r, 0.0)
        uc, half = (
            0.5 * (liq[:, 0].min() + liq[:, 0].max()),
            0.5 * (liq[:, 0].max() - liq[:, 0].min()),
        )
        self._cols = (math.ceil(uc - 0.25 * half), math.floor(uc + 0.25 * half))
        # the glass base's rim lines across the strip (x up to 0.3 r, a margin on its half
        # width): the inner bottom's front arc ends the region, its back arc and the outer
        # base's back arc are seen through the liquid and left out
        x = np.array([0.0, 0.3 * r])
        y = np.sqrt(r * r - x * x)
        front = geo.project(x, -y, np.zeros(2))[:, 1]
        self._v_front = float(front.min())
        self._v_back: list[tuple[float, float]] = []
        for rad, z in ((r, 0.0), (r + cfg.wall_mm, -cfg.base_mm)):
            yb = np.sqrt(rad * rad - x * x)
            back = geo.project(x, yb, np.full(2, z))[:, 1]
            self._v_back.append((float(back.min()), float(back.max())))
        self.i0: np.ndarray | None = None
        self.a = np.zeros(3)
        self.b = np.zeros(3)
        self.stray = np.zeros(3)
        self.min_level_pct = self._min_level()

    # -- geometry -----------------------------------------------------------------------------
    def _rows(self, level_pct: float) -> np.ndarray:
        z = level_pct / 100.0 * self._cfg.max_fill_height_mm
        v_surf = float(
            self._geo.project(np.array([0.0]), np.array([-self._cfg.radius_mm]), np.array([z]))[
                0, 1
            ]
        )
        rows = np.arange(math.ceil(v_surf) + _MARGIN, math.floor(self._v_front) - _MARGIN + 1)
        keep = np.ones(rows.size, dtype=bool)
        for lo, hi in self._v_back:
            keep &= (rows < lo - _MARGIN) | (rows > hi + _MARGIN)
        return rows[keep]

    def _min_level(self) -> float:
        for lv in np.arange(0.1, self._cfg.brim_level_pct, 0.1):
            if self._rows(float(lv)).size >= _MIN_ROWS:
                return round(float(lv), 1)
        raise ValueError("the liquid region is too small at every level for this camera")

    def region(self, level_pct: float) -> tuple[np.ndarray, tuple[int, int]]:
        """The liquid region at ``level_pct``: its image rows and its column range."""
        lv = check_real(
            "level_pct", level_pct, low=self.min_level_pct, high=self._cfg.brim_level_pct
        )
        return self._rows(lv), self._cols

    # -- measurement ----------------------------------------------------------------------------
    def intensity(self, image: np.ndarray, level_pct: float) -> np.ndarray:
        """Mean B, G, R of the liquid region with the image's lighting undone (panel scale)."""
        img = np.asarray(image)
        if img.ndim != 3 or img.shape[:2] != (self._cfg.height_px, self._cfg.width_px):
            raise ValueError(
                f"image must be a {self._cfg.height_px}x{self._cfg.width_px} BGR image"
            )
        rows, (c0, c1) = self.region(level_pct)
        band = img[rows].astype(np.float64)
        liquid = band[:, c0 : c1 + 1].reshape(-1, 3).mean(axis=0)
        p = self._panel
        bright = np.concatenate([band[:, a:b] for a, b in p.bright], axis=1).reshape(-1, 3)
        dark = np.concatenate([band[:, a:b] for a, b in p.dark], axis=1).reshape(-1, 3)
        p0, d0 = np.asarray(self._dye.backlight_bgr, float), np.asarray(self._dye.frame_bgr, float)
        gain = (bright.mean(axis=0) - dark.mean(axis=0)) / (p0 - d0)
        gain = np.maximum(gain, 1e-3)
        offset = dark.mean(axis=0) - gain * d0
        return np.asarray(np.maximum((liquid - offset) / gain, 1e-3))

    def absorbance(self, image: np.ndarray, level_pct: float) -> np.ndarray:
        """Apparent absorbance ``-log10(I / I0)`` per channel (B, G, R) against the blank."""
        if self.i0 is None:
            raise ValueError("the meter has no blank reference: call calibrate first")
        return np.asarray(-np.log10(self.intensity(image, level_pct) / self.i0))

    @property
    def is_calibrated(self) -> bool:
        return self.i0 is not None and bool(np.any(self.b > 0.0))

    def calibrate(
        self,
        blank: Sequence[np.ndarray],
        ref1: Sequence[np.ndarray],
        c1: float,
        ref2: Sequence[np.ndarray],
        c2: float,
        level_pct: float,
    ) -> None:
        """Blank (``c = 0``) images give ``I0``; images of the two references of known
        ``c1 < c2`` (g/l, in ``(0, concentrate]``) give ``s``, ``a`` and ``b`` per channel.
        All images at ``level_pct``."""
        cmax = self.concentrate
        c1 = check_real("c1", c1, low=0.0, high=cmax, low_open=True)
        c2 = check_real("c2", c2, low=c1, high=cmax, low_open=True)
        if not (blank and ref1 and ref2):
            raise ValueError("blank, ref1 and ref2 must each hold at least one image")
        self.i0 = np.mean([self.intensity(im, level_pct) for im in blank], axis=0)
        a1 = np.mean([self.absorbance(im, level_pct) for im in ref1], axis=0)
        a2 = np.mean([self.absorbance(im, level_pct) for im in ref2], axis=0)
        best = int(np.argmax(a2))  # the stray light is the glass's, alike in every channel
        s = _solve_stray(float(a1[best]), float(a2[best]), c1, c2)
        self.stray[:] = s
        for ch in range(3):
            y1, y2 = float(_stray_corrected(a1[ch], s)), float(_stray_corrected(a2[ch], s))
            self.b[ch] = (y2 - y1) / (c2 - c1)
            self.a[ch] = y1 - self.b[ch] * c1
        if not np.any(self.b * cmax >= 0.05):
            raise ValueError("the references do not change the colour: no usable channel")

    def measure(self, image: np.ndarray, level_pct: float, *, clip: bool = True) -> float:
        """The concentration (g/l) of ``image`` at ``level_pct`` (>= ``min_level_pct``),
        clipped to ``[0, concentrate]`` unless ``clip=False``."""
        if not self.is_calibrated:
            raise ValueError("the meter is not calibrated: call calibrate first")
        a_app = self.absorbance(image, level_pct)
        use = self.b * self.concentrate >= 0.05
        est, w = np.zeros(3), np.zeros(3)
        for ch in np.flatnonzero(use):
            y = float(_stray_corrected(a_app[ch], float(self.stray[ch])))
            est[ch] = (y - self.a[ch]) / self.b[ch]
            w[ch] = (self.b[ch] * 10.0 ** -min(max(y, 0.0), 3.0)) ** 2
        c = float(np.sum(w * est) / np.sum(w))
        return min(max(c, 0.0), self.concentrate) if clip else c


def nominal_concentration_meter(
    sim: CameraSimulator | CameraConfig | None = None,
    concentrate: float = 10.0,
    *,
    absorption: BeerLambertDye | None = None,
    references: tuple[float, float] = (0.2, 0.8),
    level_pct: float = 50.0,
    n_calib: int = 10,
    seed: SeedLike = 54321,
) -> ConcentrationMeter:
    """A :class:`ConcentrationMeter` calibrated on the simulated camera: ``n_calib``
    unoccluded renders each of the blank and of the references ``references * concentrate``
    g/l, at ``level_pct``, from a separate simulator seeded with ``seed`` (``sim``'s
    generator is not touched; a ``sim`` brings its own ``absorption``)."""
    dye: BeerLambertDye | None
    if isinstance(sim, CameraSimulator):
        cfg, dye = sim.config, sim.absorption
    elif sim is None or isinstance(sim, CameraConfig):
        cfg, dye = (CameraConfig() if sim is None else sim), absorption
    else:
        raise TypeError(f"sim must be a CameraSimulator, a CameraConfig or None, got {sim!r}")
    n_calib = check_int("n_calib", n_calib, low=1, high=100)
    f1 = check_real("references[0]", references[0], low=0.0, high=1.0, low_open=True)
    f2 = check_real("references[1]", references[1], low=f1, high=1.0, low_open=True)
    calib = CameraSimulator(cfg, seed, absorption=dye)
    meter = ConcentrationMeter(calib, concentrate)
    c1, c2 = f1 * meter.concentrate, f2 * meter.concentrate

    def shots(c: float) -> list[np.ndarray]:
        return [calib.render(level_pct, occlusion=False, concentration=c) for _ in range(n_calib)]

    meter.calibrate(shots(0.0), shots(c1), c1, shots(c2), c2, level_pct)
    return meter


class CameraConcentrationSensor:
    """Render-then-measure concentration sensor, ``sensor(true_level_pct, true_c) -> g/l``.

    Rules: level 0 (an empty receiver) reads 0.0 (nothing to see, no random draw); a level
    below the meter's ``min_level_pct`` (too thin a layer for the region) falls back to a
    direct reading, ``true_c + N(0, fallback_std^2)``; otherwise the image of ``sim`` is
    measured. Readings are clipped to ``[0, concentrate]`` unless ``clip=False``. Every
    random draw comes from ``sim``'s generator.
    """

    def __init__(
        self,
        sim: CameraSimulator,
        meter: ConcentrationMeter,
        *,
        fallback_std: float = 0.1,
        clip: bool = True,
    ) -> None:
        if not isinstance(sim, CameraSimulator):
            raise TypeError(f"sim must be a CameraSimulator, got {type(sim).__name__}")
        if not isinstance(meter, ConcentrationMeter) or not meter.is_calibrated:
            raise ValueError("meter must be a calibrated ConcentrationMeter")
        self.sim, self.meter, self.clip = sim, meter, bool(clip)
        self.fallback_std = check_real(
            "fallback_std", fallback_std, low=0.0, high=meter.concentrate
        )

    def __call__(self, true_level_pct: float, true_concentration: float) -> float:
        cmax = self.meter.concentrate
        lv = check_real(
            "true_level_pct", true_level_pct, low=0.0, high=self.sim.config.brim_level_pct
        )
        c = check_real("true_concentration", true_concentration, low=0.0, high=cmax)
        if lv == 0.0:
            return 0.0
        if lv < self.meter.min_level_pct:
            out = c + self.fallback_std * float(self.sim.rng.standard_normal())
        else:
            img = self.sim.render(lv, concentration=c)
            out = self.meter.measure(img, lv, clip=False)
        return float(min(max(out, 0.0), cmax)) if self.clip else float(out)


@dataclass(frozen=True)
class ConcentrationAccuracyRow:
    """Error statistics (g/l) of the raw readings at one true concentration (``None``:
    over all)."""

    concentration: float | None
    n: int
    mean: float
    std: float
    max_abs: float


def concentration_accuracy(
    n_per_point: int = 10,
    seed: int = 0,
    concentrate: float = 10.0,
    concentrations: Sequence[float] | None = None,
    levels: Sequence[float] = (6.0, 25.0, 50.0, 100.0),
) -> list[ConcentrationAccuracyRow]:
    """Render ``n_per_point`` images per true concentration (default 0, 0.5, 1, 2, ...,
    10 g/l scaled to ``concentrate``) and level and report the error of the raw
    (unclipped) :func:`nominal_concentration_meter` reading, per concentration and over
    all (the last row)."""
    n_per_point = check_int("n_per_point", n_per_point, low=1, high=10_000)
    sim = CameraSimulator(None, check_int("seed", seed, low=0))
    meter = nominal_concentration_meter(sim, concentrate)
    sensor = CameraConcentrationSensor(sim, meter, clip=False)
    grid = (
        np.array([0.0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]) * meter.concentrate
        if concentrations is None
        else np.asarray(concentrations, dtype=np.float64)
    )
    lvs = [check_real("level", lv, low=meter.min_level_pct, high=100.0) for lv in levels]
    rows: list[ConcentrationAccuracyRow] = []
    every: list[float] = []
    for c in grid:
        err = np.array([sensor(lv, float(c)) - c for lv in lvs for _ in range(n_per_point)])
        every.extend(err.tolist())
        rows.append(
            ConcentrationAccuracyRow(
                float(c), err.size, float(err.mean()), float(err.std()), float(np.abs(err).max())
            )
        )
    e = np.asarray(every)
    rows.append(
        ConcentrationAccuracyRow(
            None, e.size, float(e.mean()), float(e.std()), float(np.abs(e).max())
        )
    )
    return rows
