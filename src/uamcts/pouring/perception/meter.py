"""The paper's level measurement (Sec. V-B, Fig. 2): :class:`LevelMeter`.

Crop to a region of interest, blur, threshold the dye's hue in HSV, take the largest blob's
bounding box and turn its aspect ratio into a level, optionally with the two-point
correction of the paper's formula. See ``docs/perception.md`` for the steps, the API and
the bias the correction removes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from uamcts._validation import check_real, plain
from uamcts.pouring.perception.checks import (
    HUE_MAX,
    SV_MAX,
    check_blur,
    check_image,
    check_roi,
    check_triple,
)
from uamcts.pouring.perception.errors import (
    NoLiquidFound,
    NotCalibratedError,
    PerceptionError,
    require_cv2,
)

__all__ = ["LevelMeter", "PipelineDebug"]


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
        ``l = 100 (ar - ar_empty) / (ar_full - ar_empty)``, the two-point correction of the
        paper's formula, which reads too high for a camera above the liquid (see
        ``docs/perception.md``; set it with :meth:`calibrate_offset`).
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
        self._roi = check_roi(roi)
        highs = (HUE_MAX, SV_MAX, SV_MAX)
        self._low = check_triple("hsv_low", hsv_low, highs)
        self._high = check_triple("hsv_high", hsv_high, highs)
        for i, label in ((1, "saturation"), (2, "value")):
            if self._low[i] > self._high[i]:
                raise ValueError(
                    f"hsv_low[{i}] ({label}) must be <= hsv_high[{i}] ({label}) "
                    f"(only the hue may wrap around), got {self._low[i]} > {self._high[i]}"
                )
        self._ksize = check_blur(blur_ksize)
        self._min_area = check_real("min_area", min_area, low=0.0)
        self._ar_empty = check_real("ar_empty", ar_empty)
        self._ar_full: float | None = None
        if ar_full is not None:
            self._ar_full = self._check_ar_full(ar_full)

    def _check_ar_full(self, value: Any) -> float:
        v = check_real("ar_full", value, low=0.0, low_open=True)
        if v <= self._ar_empty:
            raise ValueError(
                f"ar_full must be > ar_empty ({self._ar_empty:g}), got {plain(v)}: the full "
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
        upper = cv2.inRange(hsv, lo, np.array((HUE_MAX, hi[1], hi[2]), dtype=np.uint8))
        lower = cv2.inRange(hsv, np.array((0, lo[1], lo[2]), dtype=np.uint8), hi)
        return np.asarray(cv2.bitwise_or(upper, lower))

    def _blob(self, image: Any) -> _Blob:
        cv2 = self._cv2
        img = check_image(image)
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
            check_image(im, name if len(batch) == 1 else f"{name}[{k}]")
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
