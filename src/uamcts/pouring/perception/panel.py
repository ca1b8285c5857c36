"""The stage panel: the images of every step of one measurement side by side (Fig. 2).

See ``docs/perception.md`` ("Command support").
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from uamcts._validation import check_int
from uamcts.pouring.perception.errors import require_cv2
from uamcts.pouring.perception.image_io import imwrite
from uamcts.pouring.perception.meter import PipelineDebug

__all__ = ["stage_panel", "write_stage_panel"]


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


def write_stage_panel(debug: PipelineDebug, path: str | os.PathLike[str], height: int = 240) -> str:
    """Write :func:`stage_panel` of ``debug`` as an image file (PNG by the file name) with
    ``cv2.imwrite``; return the path. Raises :class:`OSError` if the file cannot be written."""
    if not isinstance(debug, PipelineDebug):
        raise TypeError(f"debug must be a PipelineDebug, got {type(debug).__name__}")
    return imwrite(path, stage_panel(debug, height))
