"""Conversion between ``sensor_msgs/Image`` fields and BGR arrays (no ROS needed).

A broken image is refused with :class:`~uamcts.ros.protocol.InputRefused` naming what is
wrong; see ``docs/ros.md`` ("Safety and faults").
"""

from __future__ import annotations

from typing import Any

import numpy as np

from uamcts.ros.protocol import InputRefused

__all__ = ["bgr_to_image_fields", "image_to_bgr"]


def image_to_bgr(height: Any, width: Any, encoding: Any, step: Any, data: Any) -> np.ndarray:
    """The BGR ``uint8`` array of a ``sensor_msgs/Image`` (``bgr8`` or ``rgb8``), or
    :class:`InputRefused` naming what is broken."""
    try:
        h, w, st = int(height), int(width), int(step)
    except (TypeError, ValueError):
        raise InputRefused("broken image: height, width and step must be integers") from None
    if h < 1 or w < 1:
        raise InputRefused(f"broken image: empty ({w} x {h} pixels)")
    enc = str(encoding).lower()
    if enc not in ("bgr8", "rgb8"):
        raise InputRefused(f"broken image: encoding {encoding!r} (expected bgr8 or rgb8)")
    if st < 3 * w:
        raise InputRefused(f"broken image: step {st} is less than 3 x width ({3 * w})")
    buf = data if isinstance(data, bytes | bytearray | memoryview) else bytes(data)
    if len(buf) != st * h:
        raise InputRefused(
            f"broken image: {len(buf)} bytes of data, expected step x height = {st * h}"
        )
    rows = np.frombuffer(buf, dtype=np.uint8).reshape(h, st)
    img = np.ascontiguousarray(rows[:, : 3 * w].reshape(h, w, 3))
    if enc == "rgb8":
        img = np.ascontiguousarray(img[:, :, ::-1])
    return img


def bgr_to_image_fields(img: np.ndarray) -> tuple[int, int, str, int, bytes]:
    """``(height, width, "bgr8", step, data)`` of a BGR ``uint8`` image."""
    arr = np.ascontiguousarray(img, dtype=np.uint8)
    if arr.ndim != 3 or arr.shape[2] != 3:
        raise ValueError(f"image must have shape (height, width, 3), got {arr.shape}")
    h, w = arr.shape[:2]
    return h, w, "bgr8", 3 * w, arr.tobytes()
