"""Camera level measurement: the paper's perception pipeline with OpenCV.

Paper Sec. V-B ("Experimental setup") and Fig. 2. From one RGB image of the transparent
receiving container holding dyed liquid the pipeline

(i)   crops the image to a region of interest (ROI) containing the container;
(ii)  applies a Gaussian blur;
(iii) converts to HSV and thresholds the hue of the dye (plus saturation/value bounds);
(iv)  takes the largest blob (external contour) of the mask and its bounding box;
(v)   computes the level ``l = 100 * ar / ar_full`` [%] from the aspect ratio ``ar`` of the
      bounding box and the aspect ratio ``ar_full`` of the container filled to its maximum.

Conventions are OpenCV's: images are BGR ``uint8`` arrays of shape ``(height, width, 3)``,
hue runs over 0-179 (degrees / 2), saturation and value over 0-255.

Aspect ratio. ``ar = box height / box width``. The width of a cylinder seen from the side does
not change with the fill, the height grows with the liquid, so this ratio grows with the level
and ``l = 100 ar / ar_full`` is linear in the box height. (The inverse ratio would make ``l``
fall as the liquid rises.)

Bias of the paper's formula. ``l = 100 ar / ar_full`` is exact only if the box height is
proportional to the liquid height. A camera above the liquid sees the bottom of the liquid
and its surface as ellipses: the box runs from the front of the bottom ellipse to the back of
the surface ellipse (plus the meniscus), so ``box height = h0 + k * liquid height`` with an
offset ``h0 > 0``. Then ``ar = ar_empty + (ar_full - ar_empty) * l / 100`` and the paper's
formula reads ``a + (1 - a/100) l`` with ``a = 100 ar_empty / ar_full``: too high, by ``a``
at an empty container and by nothing at 100 %. The optional two-point correction
``l = 100 (ar - ar_empty) / (ar_full - ar_empty)`` removes this; ``ar_empty`` (the aspect
ratio extrapolated to zero liquid) is set by :meth:`LevelMeter.calibrate_offset` from an
image at a known level. The default ``ar_empty = 0`` is exactly the paper's formula.
See ``docs/perception.md`` for the size of the bias in the simulated camera.

OpenCV is optional for the package: this module imports without it, and every function or
class that needs it raises an :class:`ImportError` naming ``pip install uamcts[camera]``.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from uamcts._validation import check_int, check_real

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

_CAMERA_EXTRA_HINT = "pip install uamcts[camera]"
_HUE_MAX = 179
_SV_MAX = 255


def require_cv2() -> Any:
    """Return the ``cv2`` module, or raise :class:`ImportError` naming the ``camera`` extra."""
    try:
        return importlib.import_module("cv2")
    except ImportError as exc:
        raise ImportError(
            "the camera level measurement needs OpenCV (the 'cv2' module), which is not "
            f"installed; install the optional extra with: {_CAMERA_EXTRA_HINT}"
        ) from exc


# -- exceptions --------------------------------------------------------------------------------
class PerceptionError(Exception):
    """Base class of the errors of a valid image that the pipeline cannot turn into a level.

    A broken input (wrong type, dtype, shape, channel count, a ROI outside the image) raises
    :class:`TypeError` or :class:`ValueError` instead, so a caller can tell the two apart.
    """


class NoLiquidFound(PerceptionError):
    """Step (iv) found no blob of the dye's colour in the region of interest (nothing seen:
    an empty container, a fully occluded view, or thresholds that do not match the dye)."""


class NotCalibratedError(PerceptionError, RuntimeError):
    """A level was asked for before ``ar_full`` was known (call :meth:`LevelMeter.calibrate`
    or pass ``ar_full=`` to the constructor)."""


# -- validation helpers ------------------------------------------------------------------------
def _check_image(image: Any, name: str = "image") -> np.ndarray:
    """Check a BGR uint8 image of shape (height, width, 3) and return it."""
    if not isinstance(image, np.ndarray):
        raise TypeError(
            f"{name} must be a numpy array (BGR, dtype uint8, shape (height, width, 3)), "
            f"got {type(image).__name__}"
        )
    if image.dtype != np.uint8:
        raise TypeError(
            f"{name} must have dtype uint8 (BGR values 0-255, as cv2.imread returns), "
            f"got dtype {image.dtype}"
        )
    if image.ndim != 3:
        raise ValueError(
            f"{name} must be a 3-d array of shape (height, width, 3) (BGR colour image), "
            f"got shape {image.shape}"
        )
    if image.shape[2] != 3:
        raise ValueError(
            f"{name} must have 3 channels (BGR) in its last axis, got {image.shape[2]} "
            f"channel(s) (shape {image.shape})"
        )
    if image.shape[0] < 1 or image.shape[1] < 1:
        raise ValueError(f"{name} must have at least one row and one column, got {image.shape}")
    return image


def _check_triple(name: str, value: Any, highs: tuple[int, int, int]) -> tuple[int, int, int]:
    labels = ("hue", "saturation", "value")
    if isinstance(value, str | bytes) or not isinstance(value, Sequence | np.ndarray):
        raise TypeError(f"{name} must be a sequence of 3 integers (H, S, V), got {value!r}")
    if len(value) != 3:
        raise ValueError(f"{name} must have 3 entries (H, S, V), got {len(value)}")
    out = tuple(
        check_int(f"{name}[{i}] ({labels[i]})", v, low=0, high=highs[i])
        for i, v in enumerate(value)
    )
    return (out[0], out[1], out[2])


def _check_roi(value: Any) -> tuple[int, int, int, int]:
    if isinstance(value, str | bytes) or not isinstance(value, Sequence | np.ndarray):
        raise TypeError(f"roi must be a sequence of 4 integers (x, y, w, h), got {value!r}")
    if len(value) != 4:
        raise ValueError(f"roi must have 4 entries (x, y, w, h), got {len(value)}")
    x = check_int("roi[0] (x)", value[0], low=0)
    y = check_int("roi[1] (y)", value[1], low=0)
    w = check_int("roi[2] (w)", value[2], low=1)
    h = check_int("roi[3] (h)", value[3], low=1)
    return (x, y, w, h)


def _check_blur(value: Any) -> int:
    k = check_int("blur_ksize", value, low=1)
    if k % 2 != 1:
        raise ValueError(
            f"blur_ksize must be a positive odd integer (1, 3, 5, ...; 1 = no blur), got {k}"
        )
    return k


# -- debug output ------------------------------------------------------------------------------
@dataclass(frozen=True)
class PipelineDebug:
    """The level and the intermediate images of every stage of one measurement (Fig. 2).

    Images are in ROI coordinates. ``bbox`` is ``(x, y, w, h)`` of the blob's bounding box
    in the crop; ``bbox_in_image`` adds the ROI offset. ``hsv`` is the raw HSV array (shown
    as if it were BGR, as ``cv2.imshow`` would); ``overlay`` is the mask in BGR with the blob's
    contour (green) and bounding box (red) drawn on it.
    """

    level_pct: float
    aspect_ratio: float
    ar_full: float
    ar_empty: float
    roi: tuple[int, int, int, int]
    bbox: tuple[int, int, int, int]
    blob_area_px: float
    contour: np.ndarray
    crop: np.ndarray
    blurred: np.ndarray
    hsv: np.ndarray
    mask: np.ndarray
    overlay: np.ndarray

    @property
    def bbox_in_image(self) -> tuple[int, int, int, int]:
        """The bounding box in full-image coordinates."""
        x, y, w, h = self.bbox
        return (x + self.roi[0], y + self.roi[1], w, h)


@dataclass(frozen=True)
class _Blob:
    crop: np.ndarray
    blurred: np.ndarray
    hsv: np.ndarray
    mask: np.ndarray
    contour: np.ndarray
    area: float
    bbox: tuple[int, int, int, int]

    @property
    def aspect_ratio(self) -> float:
        return self.bbox[3] / self.bbox[2]


# -- the meter ---------------------------------------------------------------------------------
class LevelMeter:
    """The paper's level measurement (Sec. V-B, steps (i)-(v)).

    Parameters
    ----------
    roi:
        ``(x, y, w, h)`` in pixels: left column, top row, width and height (>= 1) of the
        region of interest that contains the container (step (i)). It must lie inside every
        image measured.
    hsv_low, hsv_high:
        Inclusive HSV bounds of the dye (step (iii)), OpenCV ranges: hue 0-179, saturation
        and value 0-255. ``hsv_low`` saturation/value must not exceed ``hsv_high``'s. If
        ``hsv_low`` hue > ``hsv_high`` hue the hue range wraps around 0: ``(170, ..)`` to
        ``(10, ..)`` accepts hues 170-179 and 0-10 (a red dye).
    blur_ksize:
        Side of the Gaussian kernel of step (ii), a positive odd integer (1 = no blur); sigma
        follows from the size as in ``cv2.GaussianBlur(..., sigmaX=0)``.
    ar_full:
        Aspect ratio (height / width) of the bounding box of the container filled to its
        maximum (100 %), > 0; ``None`` until :meth:`calibrate` is called.
    ar_empty:
        Keyword-only: the aspect ratio extrapolated to zero liquid, ``< ar_full``. The default
        0 gives the paper's ``l = 100 ar / ar_full``; otherwise
        ``l = 100 (ar - ar_empty) / (ar_full - ar_empty)`` (see the module docstring; set it
        with :meth:`calibrate_offset`).
    min_area:
        Keyword-only: blobs with a contour area below this (px^2, >= 0) are ignored; if no
        blob is left, :class:`NoLiquidFound` is raised. 0 (default) keeps the paper's plain
        "largest blob".
    """

    def __init__(
        self,
        roi: Sequence[int],
        hsv_low: Sequence[int],
        hsv_high: Sequence[int],
        blur_ksize: int = 5,
        ar_full: float | None = None,
        *,
        ar_empty: float = 0.0,
        min_area: float = 0.0,
    ) -> None:
        self._cv2 = require_cv2()
        self._roi = _check_roi(roi)
        highs = (_HUE_MAX, _SV_MAX, _SV_MAX)
        self._low = _check_triple("hsv_low", hsv_low, highs)
        self._high = _check_triple("hsv_high", hsv_high, highs)
        for i, label in ((1, "saturation"), (2, "value")):
            if self._low[i] > self._high[i]:
                raise ValueError(
                    f"hsv_low[{i}] ({label}) must be <= hsv_high[{i}] ({label}) "
                    f"(only the hue may wrap around), got {self._low[i]} > {self._high[i]}"
                )
        self._ksize = _check_blur(blur_ksize)
        self._min_area = check_real("min_area", min_area, low=0.0)
        self._ar_empty = check_real("ar_empty", ar_empty)
        self._ar_full: float | None = None
        if ar_full is not None:
            self._ar_full = self._check_ar_full(ar_full)

    def _check_ar_full(self, value: Any) -> float:
        v = check_real("ar_full", value, low=0.0, low_open=True)
        if v <= self._ar_empty:
            raise ValueError(
                f"ar_full must be > ar_empty ({self._ar_empty:g}), got {v!r}: the full "
                "container's box must be taller relative to its width than an empty one's"
            )
        return v

    # -- properties ----------------------------------------------------------------------------
    @property
    def roi(self) -> tuple[int, int, int, int]:
        """``(x, y, w, h)`` of the region of interest."""
        return self._roi

    @property
    def hsv_low(self) -> tuple[int, int, int]:
        """Lower HSV bound."""
        return self._low

    @property
    def hsv_high(self) -> tuple[int, int, int]:
        """Upper HSV bound."""
        return self._high

    @property
    def hue_wraps(self) -> bool:
        """Whether the hue range wraps around 0 (``hsv_low`` hue > ``hsv_high`` hue)."""
        return self._low[0] > self._high[0]

    @property
    def blur_ksize(self) -> int:
        """Gaussian kernel size of step (ii)."""
        return self._ksize

    @property
    def min_area(self) -> float:
        """Smallest contour area (px^2) that counts as a blob."""
        return self._min_area

    @property
    def ar_full(self) -> float | None:
        """Aspect ratio of the full container's box, ``None`` before calibration."""
        return self._ar_full

    @property
    def ar_empty(self) -> float:
        """Aspect ratio extrapolated to zero liquid (0 = the paper's formula)."""
        return self._ar_empty

    @property
    def is_calibrated(self) -> bool:
        """Whether ``ar_full`` is known."""
        return self._ar_full is not None

    def __repr__(self) -> str:
        return (
            f"LevelMeter(roi={self._roi}, hsv_low={self._low}, hsv_high={self._high}, "
            f"blur_ksize={self._ksize}, ar_full={self._ar_full}, ar_empty={self._ar_empty}, "
            f"min_area={self._min_area})"
        )

    # -- steps (i)-(iv) ------------------------------------------------------------------------
    def _threshold(self, hsv: np.ndarray) -> np.ndarray:
        cv2 = self._cv2
        lo = np.array(self._low, dtype=np.uint8)
        hi = np.array(self._high, dtype=np.uint8)
        if not self.hue_wraps:
            return np.asarray(cv2.inRange(hsv, lo, hi))
        # wrap-aware hue: [low_h, 179] union [0, high_h]
        upper = cv2.inRange(hsv, lo, np.array((_HUE_MAX, hi[1], hi[2]), dtype=np.uint8))
        lower = cv2.inRange(hsv, np.array((0, lo[1], lo[2]), dtype=np.uint8), hi)
        return np.asarray(cv2.bitwise_or(upper, lower))

    def _blob(self, image: Any) -> _Blob:
        cv2 = self._cv2
        img = _check_image(image)
        x, y, w, h = self._roi
        height, width = img.shape[:2]
        if x + w > width or y + h > height:
            raise ValueError(
                f"roi (x={x}, y={y}, w={w}, h={h}) must lie inside the image of width {width} "
                f"and height {height}: need x + w <= {width} (got {x + w}) and "
                f"y + h <= {height} (got {y + h})"
            )
        crop = np.ascontiguousarray(img[y : y + h, x : x + w])  # (i)
        if self._ksize > 1:  # (ii)
            blurred = np.asarray(cv2.GaussianBlur(crop, (self._ksize, self._ksize), 0))
        else:
            blurred = crop.copy()
        hsv = np.asarray(cv2.cvtColor(blurred, cv2.COLOR_BGR2HSV))  # (iii)
        mask = self._threshold(hsv)
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)  # (iv)
        best: np.ndarray | None = None
        best_key = (-1.0, -1)
        for c in contours:
            area = float(cv2.contourArea(c))
            if area < self._min_area:
                continue
            bx, by, bw, bh = cv2.boundingRect(c)
            key = (area, int(bw) * int(bh))
            if key > best_key:
                best, best_key = c, key
        if best is None:
            raise NoLiquidFound(
                f"no blob of the dye's colour (HSV {self._low} to {self._high}"
                f"{', hue wrapping around 0' if self.hue_wraps else ''}) with area >= "
                f"{self._min_area:g} px^2 in the region of interest {self._roi}"
            )
        bx, by, bw, bh = (int(v) for v in cv2.boundingRect(best))
        return _Blob(crop, blurred, hsv, mask, best, best_key[0], (bx, by, bw, bh))

    def aspect_ratio(self, image: Any) -> float:
        """Steps (i)-(iv): the aspect ratio ``box height / box width`` of the largest blob.

        Raises :class:`NoLiquidFound` if there is no blob, :class:`TypeError` or
        :class:`ValueError` for a broken image or a ROI outside it. Needs no calibration.
        """
        return self._blob(image).aspect_ratio

    # -- step (v) ------------------------------------------------------------------------------
    def level_from_aspect_ratio(self, ar: float) -> float:
        """Step (v): ``l = 100 (ar - ar_empty) / (ar_full - ar_empty)`` in %, which is the
        paper's ``100 ar / ar_full`` for ``ar_empty = 0``. Not clipped."""
        ar_full = self._require_calibrated()
        a = check_real("ar", ar)
        return 100.0 * (a - self._ar_empty) / (ar_full - self._ar_empty)

    def measure(self, image: Any) -> float:
        """The level in % of the maximum fill (steps (i)-(v)), not clipped.

        Raises :class:`NotCalibratedError` before calibration (checked first),
        :class:`NoLiquidFound` if no blob of the dye is seen, and :class:`TypeError` /
        :class:`ValueError` for a broken image.
        """
        self._require_calibrated()
        return self.level_from_aspect_ratio(self._blob(image).aspect_ratio)

    def measure_debug(self, image: Any) -> PipelineDebug:
        """Like :meth:`measure`, and also return the images of every stage."""
        ar_full = self._require_calibrated()
        cv2 = self._cv2
        blob = self._blob(image)
        level = self.level_from_aspect_ratio(blob.aspect_ratio)
        overlay = np.asarray(cv2.cvtColor(blob.mask, cv2.COLOR_GRAY2BGR))
        cv2.drawContours(overlay, [blob.contour], -1, (0, 200, 0), 2)
        x, y, w, h = blob.bbox
        cv2.rectangle(overlay, (x, y), (x + w - 1, y + h - 1), (0, 0, 255), 1)
        return PipelineDebug(
            level_pct=level,
            aspect_ratio=blob.aspect_ratio,
            ar_full=ar_full,
            ar_empty=self._ar_empty,
            roi=self._roi,
            bbox=blob.bbox,
            blob_area_px=blob.area,
            contour=blob.contour,
            crop=blob.crop,
            blurred=blob.blurred,
            hsv=blob.hsv,
            mask=blob.mask,
            overlay=overlay,
        )

    def _require_calibrated(self) -> float:
        if self._ar_full is None:
            raise NotCalibratedError(
                "LevelMeter is not calibrated: ar_full is unknown; call "
                "calibrate(full_image) or pass ar_full= to the constructor"
            )
        return self._ar_full

    # -- calibration ---------------------------------------------------------------------------
    def _mean_ar(self, images: Any, name: str) -> float:
        batch = [images] if isinstance(images, np.ndarray) else list(images)
        if not batch:
            raise ValueError(f"{name} must be an image or a non-empty sequence of images")
        ars = []
        for k, im in enumerate(batch):
            _check_image(im, name if len(batch) == 1 else f"{name}[{k}]")
            ars.append(self._blob(im).aspect_ratio)
        return float(np.mean(ars))

    def calibrate(self, full_image: Any) -> float:
        """Set ``ar_full`` from an image of the container filled to its maximum (100 %), or
        the mean over a sequence of such images; return it. ``ar_empty`` is kept.

        Raises :class:`NoLiquidFound` if an image shows no blob.
        """
        self._ar_full = self._check_ar_full(self._mean_ar(full_image, "full_image"))
        return self._ar_full

    def calibrate_offset(self, image: Any, level_pct: float) -> float:
        """Set ``ar_empty`` (the two-point correction) from an image (or a sequence of images)
        at a known level ``level_pct`` in [1, 90] % and the current ``ar_full``; return it.

        From ``ar = ar_empty + (ar_full - ar_empty) l / 100``:
        ``ar_empty = (ar - ar_full l / 100) / (1 - l / 100)``.
        """
        ar_full = self._require_calibrated()
        lv = check_real("level_pct", level_pct, low=1.0, high=90.0)
        ar = self._mean_ar(image, "image")
        frac = lv / 100.0
        ar_empty = (ar - ar_full * frac) / (1.0 - frac)
        if ar_empty >= ar_full:
            raise PerceptionError(
                f"calibrate_offset: the image at {lv:g} % gives aspect ratio {ar:.4g}, not "
                f"below ar_full {ar_full:.4g}; is the level right?"
            )
        self._ar_empty = float(ar_empty)
        return self._ar_empty


# -- command support ---------------------------------------------------------------------------
def _read_image(path: str | os.PathLike[str], name: str) -> np.ndarray:
    cv2 = require_cv2()
    p = os.fspath(path)
    if not os.path.isfile(p):
        raise FileNotFoundError(f"{name}: no such image file: {p!r}")
    img = cv2.imread(p, cv2.IMREAD_COLOR)
    if img is None:
        raise ValueError(f"{name}: OpenCV cannot read {p!r} as an image")
    return np.asarray(img)


def perceive_image(
    path: str | os.PathLike[str],
    roi: Sequence[int],
    hsv_low: Sequence[int],
    hsv_high: Sequence[int],
    full_path: str | os.PathLike[str] | None = None,
    ar_full: float | None = None,
    blur_ksize: int = 5,
    *,
    ar_empty: float = 0.0,
    min_area: float = 0.0,
) -> tuple[float, PipelineDebug]:
    """Measure the level in the image file ``path``: returns ``(level %, debug stages)``.

    Exactly one of ``full_path`` (an image of the container at 100 %, used for
    :meth:`LevelMeter.calibrate`) and ``ar_full`` must be given. ``ar_empty`` (default 0, the
    paper's formula) and ``min_area`` are passed to :class:`LevelMeter`.
    """
    if (full_path is None) == (ar_full is None):
        raise ValueError(
            "give exactly one of full_path (an image of the container filled to 100 %) and "
            f"ar_full (its aspect ratio), got full_path={full_path!r}, ar_full={ar_full!r}"
        )
    meter = LevelMeter(
        roi, hsv_low, hsv_high, blur_ksize, ar_full, ar_empty=ar_empty, min_area=min_area
    )
    if full_path is not None:
        meter.calibrate(_read_image(full_path, "full_path"))
    debug = meter.measure_debug(_read_image(path, "path"))
    return debug.level_pct, debug


def _titled(cv2: Any, img: np.ndarray, title: str, height: int) -> np.ndarray:
    """``img`` scaled to ``height`` (nearest neighbour) with a title bar above it."""
    h, w = img.shape[:2]
    new_w = max(1, round(w * height / h))
    body = np.asarray(cv2.resize(img, (new_w, height), interpolation=cv2.INTER_NEAREST))
    bar_w = max(new_w, 8 * len(title) + 8)
    panel = np.full((height + 24, bar_w, 3), 255, dtype=np.uint8)
    panel[24:, (bar_w - new_w) // 2 : (bar_w - new_w) // 2 + new_w] = body
    cv2.putText(panel, title, (4, 17), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    return panel


def stage_panel(debug: PipelineDebug, height: int = 240) -> np.ndarray:
    """One BGR image with the stages side by side, like the paper's Fig. 2: (a) crop,
    (b) Gaussian blur, (c) HSV, (d) threshold + blob (contour green, box red), (e) the level.
    Each stage is scaled to ``height`` pixels."""
    cv2 = require_cv2()
    height = check_int("height", height, low=16, high=4096)
    result = debug.crop.copy()
    x, y, w, h = debug.bbox
    cv2.rectangle(result, (x, y), (x + w - 1, y + h - 1), (0, 0, 255), 2)
    tiles = [
        _titled(cv2, debug.crop, "(a) crop", height),
        _titled(cv2, debug.blurred, "(b) blur", height),
        _titled(cv2, debug.hsv, "(c) HSV", height),
        _titled(cv2, debug.overlay, "(d) threshold + blob", height),
        _titled(cv2, result, "(e) level", height),
    ]
    text_w = 200
    text = np.full((height + 24, text_w, 3), 255, dtype=np.uint8)
    lines = [
        f"level {debug.level_pct:.1f} %",
        f"ar = {debug.aspect_ratio:.4f}",
        f"ar_full = {debug.ar_full:.4f}",
        f"ar_empty = {debug.ar_empty:.4f}",
        f"box {w} x {h} px",
    ]
    for i, line in enumerate(lines):
        scale = 0.7 if i == 0 else 0.45
        cv2.putText(
            text, line, (6, 50 + 24 * i), cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0), 1, cv2.LINE_AA
        )
    tiles.append(text)
    gap = np.full((height + 24, 6, 3), 255, dtype=np.uint8)
    parts: list[np.ndarray] = []
    for t in tiles:
        parts.extend([t, gap])
    return np.concatenate(parts[:-1], axis=1)


def imwrite(path: str | os.PathLike[str], image: np.ndarray) -> str:
    """``cv2.imwrite`` that raises :class:`OSError` (instead of returning False or raising
    ``cv2.error``) when the file cannot be written; returns the path."""
    cv2 = require_cv2()
    p = os.fspath(path)
    try:
        ok = bool(cv2.imwrite(p, image))
    except cv2.error as exc:
        raise OSError(f"cv2.imwrite could not write {p!r}: {exc}") from exc
    if not ok:
        raise OSError(f"cv2.imwrite could not write {p!r} (does the directory exist?)")
    return p


def write_stage_panel(debug: PipelineDebug, path: str | os.PathLike[str], height: int = 240) -> str:
    """Write :func:`stage_panel` of ``debug`` as an image file (PNG by the file name) with
    ``cv2.imwrite``; return the path. Raises :class:`OSError` if the file cannot be written."""
    if not isinstance(debug, PipelineDebug):
        raise TypeError(f"debug must be a PipelineDebug, got {type(debug).__name__}")
    return imwrite(path, stage_panel(debug, height))
