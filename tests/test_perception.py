"""The paper's level measurement (Sec. V-B, steps (i)-(v)) on hand-made images."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

from uamcts.pouring.perception import (  # noqa: E402
    LevelMeter,
    NoLiquidFound,
    NotCalibratedError,
    PerceptionError,
    PipelineDebug,
    imwrite,
    perceive_image,
    stage_panel,
    write_stage_panel,
)

BLUE = (255, 0, 0)  # BGR, OpenCV hue 120
RED = (0, 0, 255)  # hue 0
MAGENTA_RED = (40, 0, 255)  # hue 175
ROI = (10, 10, 180, 180)
BLUE_LOW, BLUE_HIGH = (110, 100, 128), (130, 255, 255)


def canvas(h: int = 200, w: int = 200) -> np.ndarray:
    return np.zeros((h, w, 3), dtype=np.uint8)


def rect(
    img: np.ndarray, x: int, y_bottom: int, w: int, h: int, colour: tuple[int, int, int] = BLUE
) -> np.ndarray:
    """Fill ``w`` x ``h`` pixels whose bottom row is ``y_bottom - 1``."""
    img[y_bottom - h : y_bottom, x : x + w] = colour
    return img


def liquid(height: int, width: int = 50, colour: tuple[int, int, int] = BLUE) -> np.ndarray:
    """A column of liquid standing on row 180 (the container's bottom)."""
    return rect(canvas(), 60, 180, width, height, colour)


def meter(**kw: Any) -> LevelMeter:
    args: dict[str, Any] = {"roi": ROI, "hsv_low": BLUE_LOW, "hsv_high": BLUE_HIGH}
    args.update(kw)
    return LevelMeter(**args)


# -- known levels --------------------------------------------------------------------------------
@pytest.mark.parametrize("blur", [1, 5])
@pytest.mark.parametrize("height", [8, 37, 80, 100, 115])
def test_rectangle_gives_exact_level(blur: int, height: int) -> None:
    # value threshold 128 = half of the step: a symmetric blur leaves the box unchanged
    m = meter(blur_ksize=blur)
    assert m.calibrate(liquid(100)) == pytest.approx(2.0)
    assert m.measure(liquid(height)) == pytest.approx(float(height), abs=1e-9)


def test_ar_full_given_directly_and_level_from_ratio() -> None:
    m = meter(ar_full=2.0)
    assert m.is_calibrated
    assert m.measure(liquid(60)) == pytest.approx(60.0)
    assert m.level_from_aspect_ratio(1.0) == pytest.approx(50.0)
    assert m.aspect_ratio(liquid(60)) == pytest.approx(60 / 50)


def test_aspect_ratio_is_height_over_width() -> None:
    m = meter(ar_full=2.0)
    # same height, twice the width: half the aspect ratio, half the level
    assert m.aspect_ratio(liquid(60, width=100)) == pytest.approx(0.6)
    assert m.measure(liquid(60, width=100)) == pytest.approx(30.0)


def test_calibration_over_several_images_is_the_mean() -> None:
    m = meter()
    ar = m.calibrate([liquid(100), liquid(110)])
    assert ar == pytest.approx((2.0 + 2.2) / 2)


def test_two_point_correction_removes_an_offset() -> None:
    # box height = 20 px offset + 1 px per % level (the ellipse of a camera above the liquid)
    def img(level: int) -> np.ndarray:
        return liquid(20 + level)

    m = meter()
    m.calibrate(img(100))
    paper = m.measure(img(30))
    assert paper == pytest.approx(100 * 50 / 120)  # the paper's formula reads too high
    ar_empty = m.calibrate_offset(img(50), 50.0)
    assert ar_empty == pytest.approx(20 / 50)
    for level in (5, 30, 70, 100, 110):
        assert m.measure(img(level)) == pytest.approx(float(level))
    # the same meter built from the numbers
    m2 = meter(ar_full=m.ar_full, ar_empty=ar_empty)
    assert m2.measure(img(30)) == pytest.approx(30.0)


def test_largest_blob_wins_and_min_area_drops_specks() -> None:
    img = liquid(60)
    rect(img, 150, 60, 20, 40)  # a smaller blob of the same colour
    assert meter(ar_full=2.0).measure(img) == pytest.approx(60.0)
    speck = rect(canvas(), 100, 100, 3, 3)
    assert meter(ar_full=2.0).aspect_ratio(speck) == pytest.approx(1.0)
    with pytest.raises(NoLiquidFound):
        meter(ar_full=2.0, min_area=10.0).measure(speck)


def test_roi_crops_away_what_is_outside() -> None:
    img = liquid(60)
    rect(img, 0, 200, 200, 9)  # a big blue band below the ROI (rows 191-199)
    assert meter(ar_full=2.0, roi=(10, 10, 180, 180)).measure(img) == pytest.approx(60.0)


# -- red dye: the hue range wraps around 0 --------------------------------------------------------
def test_wrap_around_red_hue() -> None:
    assert cv2.cvtColor(np.array([[MAGENTA_RED]], np.uint8), cv2.COLOR_BGR2HSV)[0, 0, 0] == 175
    img = canvas()
    rect(img, 60, 180, 50, 30, RED)  # hue 0, lower part
    rect(img, 60, 150, 50, 30, MAGENTA_RED)  # hue 175, upper part: one blob of 60 rows
    wrap = meter(hsv_low=(170, 100, 128), hsv_high=(10, 255, 255), ar_full=2.0)
    assert wrap.hue_wraps
    assert wrap.measure(img) == pytest.approx(60.0)
    # without the wrap each range sees only its half of the column (no blur: a blurred
    # boundary row has an in-between hue)
    high_only = meter(hsv_low=(170, 100, 128), hsv_high=(179, 255, 255), ar_full=2.0, blur_ksize=1)
    low_only = meter(hsv_low=(0, 100, 128), hsv_high=(10, 255, 255), ar_full=2.0, blur_ksize=1)
    assert not high_only.hue_wraps
    assert high_only.measure(img) == pytest.approx(30.0)
    assert low_only.measure(img) == pytest.approx(30.0)
    # a blue column is not red
    with pytest.raises(NoLiquidFound):
        wrap.measure(liquid(60))


# -- errors ---------------------------------------------------------------------------------------
def test_no_liquid_found_is_its_own_error() -> None:
    m = meter(ar_full=2.0)
    with pytest.raises(NoLiquidFound, match="no blob") as info:
        m.measure(canvas())
    assert isinstance(info.value, PerceptionError)
    assert not isinstance(info.value, ValueError | TypeError)
    # a green column: nothing of the dye's hue either
    with pytest.raises(NoLiquidFound):
        m.measure(liquid(60, colour=(0, 255, 0)))


def test_broken_images_are_not_perception_errors() -> None:
    m = meter(ar_full=2.0)
    cases: list[tuple[Any, type[Exception], str]] = [
        (canvas().astype(np.float32), TypeError, "uint8"),
        (canvas().astype(np.uint16), TypeError, "uint8"),
        ([[0, 0, 0]], TypeError, "numpy array"),
        (np.zeros((200, 200), np.uint8), ValueError, "shape"),
        (np.zeros((200, 200, 4), np.uint8), ValueError, "3 channels"),
        (np.zeros((200, 200, 1), np.uint8), ValueError, "3 channels"),
        (np.zeros((100, 100, 3), np.uint8), ValueError, "roi"),
    ]
    for image, exc, text in cases:
        with pytest.raises(exc, match=text) as info:
            m.measure(image)
        assert "image" in str(info.value) or "roi" in str(info.value)
        assert not isinstance(info.value, PerceptionError)


def test_roi_outside_the_image_names_the_limits() -> None:
    with pytest.raises(ValueError, match=r"roi .*inside the image of width 150") as info:
        meter(ar_full=2.0, roi=(100, 0, 60, 50)).measure(canvas(200, 150))
    assert "x + w" in str(info.value)


def test_measure_before_calibration() -> None:
    m = meter()
    assert not m.is_calibrated and m.ar_full is None
    with pytest.raises(NotCalibratedError, match="calibrate") as info:
        m.measure(liquid(50))
    assert isinstance(info.value, RuntimeError)
    with pytest.raises(NotCalibratedError):
        m.measure_debug(liquid(50))
    with pytest.raises(NotCalibratedError):
        m.calibrate_offset(liquid(50), 50.0)
    # steps (i)-(iv) need no calibration
    assert m.aspect_ratio(liquid(50)) == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("kwargs", "exc", "text"),
    [
        ({"roi": (10, 10, 0, 10)}, ValueError, r"roi\[2\] \(w\) must be an integer >= 1"),
        ({"roi": (10, 10, 10, -1)}, ValueError, r"roi\[3\] \(h\)"),
        ({"roi": (-1, 10, 10, 10)}, ValueError, r"roi\[0\] \(x\) must be an integer >= 0"),
        ({"roi": (1.5, 10, 10, 10)}, TypeError, r"roi\[0\]"),
        ({"roi": (10, 10, 10)}, ValueError, "roi must have 4 entries"),
        ({"roi": "10,10,10,10"}, TypeError, "roi must be a sequence"),
        (
            {"hsv_low": (180, 0, 0)},
            ValueError,
            r"hsv_low\[0\] \(hue\) must be an integer in \[0, 179\]",
        ),
        ({"hsv_high": (10, 256, 255)}, ValueError, r"hsv_high\[1\] \(saturation\).*\[0, 255\]"),
        ({"hsv_high": (10, 255, -1)}, ValueError, r"hsv_high\[2\] \(value\)"),
        ({"hsv_low": (0, 0)}, ValueError, "hsv_low must have 3 entries"),
        (
            {"hsv_low": (110, 200, 0), "hsv_high": (130, 100, 255)},
            ValueError,
            r"hsv_low\[1\] \(saturation\) must be <=",
        ),
        ({"hsv_low": (110, 0, 200), "hsv_high": (130, 255, 100)}, ValueError, r"hsv_low\[2\]"),
        ({"blur_ksize": 4}, ValueError, "blur_ksize must be a positive odd integer"),
        ({"blur_ksize": 0}, ValueError, "blur_ksize must be an integer >= 1"),
        ({"blur_ksize": 5.0}, TypeError, "blur_ksize"),
        ({"ar_full": 0.0}, ValueError, r"ar_full must be > 0"),
        ({"ar_full": -1.0}, ValueError, "ar_full"),
        ({"ar_full": float("nan")}, ValueError, "ar_full must be a finite"),
        ({"ar_full": "2"}, TypeError, "ar_full"),
        ({"ar_full": 0.5, "ar_empty": 0.5}, ValueError, r"ar_full must be > ar_empty"),
        ({"min_area": -1.0}, ValueError, "min_area must be >= 0"),
    ],
)
def test_constructor_validation(kwargs: dict[str, Any], exc: type[Exception], text: str) -> None:
    with pytest.raises(exc, match=text):
        meter(**kwargs)


def test_calibration_errors() -> None:
    m = meter()
    with pytest.raises(NoLiquidFound):
        m.calibrate(canvas())
    with pytest.raises(ValueError, match="full_image must be an image or a non-empty"):
        m.calibrate([])
    with pytest.raises(TypeError, match=r"full_image\[1\] must have dtype uint8"):
        m.calibrate([liquid(100), liquid(100).astype(np.float64)])
    m.calibrate(liquid(100))
    with pytest.raises(ValueError, match=r"level_pct must be in \[1, 90\]"):
        m.calibrate_offset(liquid(50), 95.0)
    with pytest.raises(PerceptionError, match="not below ar_full"):
        m.calibrate_offset(liquid(120), 50.0)


# -- debug stages and the panel -------------------------------------------------------------------
def test_debug_stages_have_the_expected_shapes() -> None:
    m = meter(ar_full=2.0)
    img = liquid(70)
    d = m.measure_debug(img)
    assert isinstance(d, PipelineDebug)
    assert d.level_pct == pytest.approx(m.measure(img)) == pytest.approx(70.0)
    h, w = ROI[3], ROI[2]
    assert d.crop.shape == d.blurred.shape == d.hsv.shape == d.overlay.shape == (h, w, 3)
    assert d.mask.shape == (h, w)
    for stage in (d.crop, d.blurred, d.hsv, d.mask, d.overlay):
        assert stage.dtype == np.uint8
    assert set(np.unique(d.mask)) <= {0, 255}
    assert d.bbox == (50, 100, 50, 70)
    assert d.bbox_in_image == (60, 110, 50, 70)
    assert d.aspect_ratio == pytest.approx(1.4)
    assert d.blob_area_px > 0 and d.contour.ndim == 3
    assert np.array_equal(d.crop, img[10:190, 10:190])
    assert int(d.hsv[150, 70, 0]) == 120  # blue
    # the overlay shows the contour (green) and the box (red)
    assert (d.overlay == (0, 0, 255)).all(axis=-1).any()
    assert (d.overlay == (0, 200, 0)).all(axis=-1).any()


def test_stage_panel_and_files(tmp_path: Path) -> None:
    d = meter(ar_full=2.0).measure_debug(liquid(70))
    panel = stage_panel(d, height=120)
    assert panel.dtype == np.uint8 and panel.ndim == 3 and panel.shape[0] == 120 + 24
    out = write_stage_panel(d, tmp_path / "panel.png", height=120)
    back = cv2.imread(out)
    assert back is not None and back.shape == panel.shape
    with pytest.raises(OSError, match="could not write"):
        write_stage_panel(d, tmp_path / "missing-dir" / "panel.png")
    with pytest.raises(OSError, match="could not write"):
        imwrite(tmp_path / "panel.unknown-extension", panel)
    with pytest.raises(TypeError, match="debug must be a PipelineDebug"):
        write_stage_panel("not a debug", tmp_path / "x.png")  # type: ignore[arg-type]


def test_perceive_image_from_files(tmp_path: Path) -> None:
    imwrite(tmp_path / "full.png", liquid(100))
    imwrite(tmp_path / "half.png", liquid(50))
    args = (ROI, BLUE_LOW, BLUE_HIGH)
    level, debug = perceive_image(tmp_path / "half.png", *args, full_path=tmp_path / "full.png")
    assert level == pytest.approx(50.0) and debug.level_pct == level
    level2, _ = perceive_image(str(tmp_path / "half.png"), *args, ar_full=2.0, blur_ksize=3)
    assert level2 == pytest.approx(50.0)
    level3, _ = perceive_image(tmp_path / "half.png", *args, ar_full=2.0, ar_empty=1.0)
    assert level3 == pytest.approx(0.0)
    with pytest.raises(ValueError, match="exactly one of full_path"):
        perceive_image(tmp_path / "half.png", *args)
    with pytest.raises(ValueError, match="exactly one of full_path"):
        perceive_image(tmp_path / "half.png", *args, full_path=tmp_path / "full.png", ar_full=2.0)
    with pytest.raises(FileNotFoundError, match="no such image file"):
        perceive_image(tmp_path / "nope.png", *args, ar_full=2.0)
    (tmp_path / "junk.png").write_bytes(b"not an image")
    with pytest.raises(ValueError, match="cannot read"):
        perceive_image(tmp_path / "junk.png", *args, ar_full=2.0)


# -- OpenCV is optional ---------------------------------------------------------------------------
def test_package_works_without_opencv() -> None:
    code = (
        "import sys\n"
        "sys.modules['cv2'] = None  # makes 'import cv2' fail\n"
        "import uamcts, uamcts.pouring\n"
        "import uamcts.pouring.perception as p, uamcts.pouring.camera as c\n"
        "assert callable(uamcts.make_planner)\n"
        "for f in (lambda: p.LevelMeter((0, 0, 1, 1), (0, 0, 0), (1, 1, 1)),\n"
        "          lambda: c.CameraSimulator(), lambda: p.require_cv2()):\n"
        "    try:\n"
        "        f()\n"
        "    except ImportError as e:\n"
        "        assert 'pip install uamcts[camera]' in str(e), e\n"
        "    else:\n"
        "        raise AssertionError('no ImportError')\n"
        "print('ok')\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "ok"
