"""The errors of the camera level measurement, and the check for OpenCV.

OpenCV is optional for the package: :func:`require_cv2` returns the ``cv2`` module or raises
an :class:`ImportError` naming the ``camera`` extra. The exceptions tell a valid image that
shows no level apart from broken input. See ``docs/perception.md`` ("Errors").
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["NoLiquidFound", "NotCalibratedError", "PerceptionError", "require_cv2"]

_CAMERA_EXTRA_HINT = "pip install uamcts[camera]"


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
