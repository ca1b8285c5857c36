"""Argument checks of the level meter: the image, the ROI, the HSV bounds, the blur size.

Each check returns the value in canonical form or raises :class:`TypeError` /
:class:`ValueError` naming the argument and what is allowed (never a
:class:`~uamcts.pouring.perception.PerceptionError`). See ``docs/perception.md`` ("Errors").
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from uamcts._validation import check_int

__all__ = ["HUE_MAX", "SV_MAX", "check_blur", "check_image", "check_roi", "check_triple"]

HUE_MAX = 179  # OpenCV's hue runs over 0-179 (degrees / 2)
SV_MAX = 255


def check_image(image: Any, name: str = "image") -> np.ndarray:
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


def check_triple(name: str, value: Any, highs: tuple[int, int, int]) -> tuple[int, int, int]:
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


def check_roi(value: Any) -> tuple[int, int, int, int]:
    if isinstance(value, str | bytes) or not isinstance(value, Sequence | np.ndarray):
        raise TypeError(f"roi must be a sequence of 4 integers (x, y, w, h), got {value!r}")
    if len(value) != 4:
        raise ValueError(f"roi must have 4 entries (x, y, w, h), got {len(value)}")
    x = check_int("roi[0] (x)", value[0], low=0)
    y = check_int("roi[1] (y)", value[1], low=0)
    w = check_int("roi[2] (w)", value[2], low=1)
    h = check_int("roi[3] (h)", value[3], low=1)
    return (x, y, w, h)


def check_blur(value: Any) -> int:
    k = check_int("blur_ksize", value, low=1)
    if k % 2 != 1:
        raise ValueError(
            f"blur_ksize must be a positive odd integer (1, 3, 5, ...; 1 = no blur), got {k}"
        )
    return k
