"""Image files: reading and writing them with OpenCV, and measuring the level in one.

:func:`perceive_image` is what the ``perceive`` command runs; :func:`imwrite` is
``cv2.imwrite`` with an :class:`OSError` on failure. See ``docs/perception.md`` ("Command
support").
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

from uamcts.pouring.perception.errors import require_cv2
from uamcts.pouring.perception.meter import LevelMeter, PipelineDebug

__all__ = ["imwrite", "perceive_image", "read_image"]


def read_image(path: str | os.PathLike[str], name: str) -> np.ndarray:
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
        meter.calibrate(read_image(full_path, "full_path"))
    debug = meter.measure_debug(read_image(path, "path"))
    return debug.level_pct, debug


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
