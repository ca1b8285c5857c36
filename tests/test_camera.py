"""The camera simulator and the camera level sensor (paper Sec. V-B: about 1 % accuracy)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

from uamcts.pouring.camera import (  # noqa: E402
    CameraConfig,
    CameraLevelSensor,
    CameraSimulator,
    RobustnessRow,
    accuracy_by_level,
    camera_sensor,
    format_robustness_table,
    nominal_meter,
    render_example_images,
    robustness_conditions,
    robustness_study,
)
from uamcts.pouring.containers import receiving_cylinder, tumbler  # noqa: E402
from uamcts.pouring.perception import NoLiquidFound, perceive_image  # noqa: E402

LEVELS = np.linspace(5.0, 95.0, 19)


@pytest.fixture(scope="module")
def meter() -> Any:
    return nominal_meter()


# -- configuration --------------------------------------------------------------------------------
def test_default_config_is_the_plants_receiving_cylinder() -> None:
    cfg = CameraConfig()
    assert cfg == CameraConfig.for_receiver()
    assert (cfg.radius_mm, cfg.max_fill_height_mm, cfg.brim_height_mm) == (40.0, 100.0, 115.0)
    assert cfg.brim_level_pct == pytest.approx(115.0)
    other = CameraConfig.for_receiver(receiving_cylinder(30.0, 80.0, 100.0), noise_std=1.0)
    assert (other.radius_mm, other.max_fill_height_mm, other.brim_height_mm) == (30, 80, 100)
    assert other.noise_std == 1.0
    with pytest.raises(ValueError, match="receiver must be a cylinder"):
        from uamcts.pouring.containers import ReceivingContainer

        CameraConfig.for_receiver(ReceivingContainer(tumbler(30.0, 40.0, 100.0), 80.0))


@pytest.mark.parametrize(
    ("changes", "exc", "text"),
    [
        ({"width_px": 32}, ValueError, r"width_px must be an integer in \[64, 4096\]"),
        ({"height_px": 480.0}, TypeError, "height_px"),
        ({"noise_std": -1.0}, ValueError, "noise_std"),
        ({"light_level": 0.0}, ValueError, r"light_level must be in \[0.05, 2\]"),
        ({"occlusion_prob": 1.5}, ValueError, "occlusion_prob"),
        ({"occlusion_size": 0.0}, ValueError, "occlusion_size"),
        ({"clutter": 1}, TypeError, "clutter must be a bool"),
        ({"clutter_count": -1}, ValueError, "clutter_count"),
        ({"clutter_hue_gap": 5}, ValueError, r"clutter_hue_gap must be an integer in \[11, 90\]"),
        ({"dye_bgr": (120, 120, 120)}, ValueError, "dye_bgr must be a saturated colour"),
        ({"dye_bgr": (300, 0, 0)}, ValueError, r"dye_bgr\[0\]"),
        ({"dye_bgr": (255, 0)}, ValueError, "dye_bgr must have 3 entries"),
        ({"dye_bgr": "blue"}, TypeError, "dye_bgr must be a sequence"),
        ({"distance_mm": 50.0}, ValueError, "distance_mm must be in"),
        ({"brim_height_mm": 90.0}, ValueError, "brim_height_mm"),
        ({"pitch_deg": 90.0}, ValueError, "pitch_deg"),
        ({"focal_px": 0.0}, ValueError, "focal_px"),
        ({"highlight_strength": 300.0}, ValueError, "highlight_strength"),
    ],
)
def test_config_validation(changes: dict[str, Any], exc: type[Exception], text: str) -> None:
    with pytest.raises(exc, match=text):
        CameraConfig(**changes)


def test_config_is_frozen() -> None:
    with pytest.raises(AttributeError):
        CameraConfig().noise_std = 3.0  # type: ignore[misc]


# -- rendering ------------------------------------------------------------------------------------
def test_images_are_bgr_uint8_of_the_configured_size() -> None:
    sim = CameraSimulator(CameraConfig(width_px=320, height_px=400), seed=0)
    img = sim.render(40.0)
    assert img.shape == (400, 320, 3) and img.dtype == np.uint8
    x, y, w, h = sim.container_roi
    assert min(x, y) >= 0 and x + w <= 320 and y + h <= 400
    with pytest.raises(ValueError, match=r"level_pct must be in \[0, 115\]"):
        sim.render(116.0)
    with pytest.raises(TypeError, match="occlusion must be None or a bool"):
        sim.render(50.0, occlusion=1)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="config must be a CameraConfig"):
        CameraSimulator({"noise_std": 1.0})  # type: ignore[arg-type]


def test_seeded_simulator_is_deterministic_and_leaves_the_global_rng_alone() -> None:
    np.random.seed(123)  # noqa: NPY002 - the legacy global RNG must stay untouched
    a, b, c = CameraSimulator(seed=5), CameraSimulator(seed=5), CameraSimulator(seed=6)
    cfg = replace(CameraConfig(), occlusion_prob=0.5)
    d, e = CameraSimulator(cfg, seed=np.random.default_rng(9)), CameraSimulator(cfg, seed=9)
    for level in (0.0, 20.0, 70.0, 115.0):
        img_a = a.render(level)
        assert np.array_equal(img_a, b.render(level))
        assert not np.array_equal(img_a, c.render(level))
        assert np.array_equal(d.render(level), e.render(level))
    first = np.random.random()  # noqa: NPY002
    np.random.seed(123)  # noqa: NPY002
    assert first == np.random.random()  # noqa: NPY002


def test_frames_vary_in_lighting_and_clutter() -> None:
    sim = CameraSimulator(seed=1)
    (img1, info1), (img2, info2) = sim.render_with_info(50.0), sim.render_with_info(50.0)
    assert not np.array_equal(img1, img2)
    assert info1.gain != info2.gain and info1.n_clutter == CameraConfig().clutter_count
    assert not info1.occluded  # occlusion_prob = 0 by default
    quiet = CameraConfig(
        clutter=False, noise_std=0.0, gain_std=0.0, offset_std=0.0, color_temp_std=0.0
    )
    q = CameraSimulator(replace(quiet, highlight_strength=0.0), seed=1)
    assert np.array_equal(q.render(50.0), q.render(50.0))  # nothing random left


def test_occlusion_draws_a_bottle_neck() -> None:
    sim = CameraSimulator(replace(CameraConfig(), occlusion_prob=1.0), seed=2)
    img, info = sim.render_with_info(60.0)
    assert info.occluded
    assert not sim.render_with_info(60.0, occlusion=False)[1].occluded
    # the dark green neck: hue about 68 (OpenCV), far from the dye's 109
    hsv = cv2.cvtColor(img, cv2.COLOR_BGR2HSV)
    green = (np.abs(hsv[..., 0].astype(int) - 68) < 8) & (hsv[..., 1] > 100) & (hsv[..., 2] < 90)
    assert green.sum() > 500


def test_rendered_box_matches_the_projection(meter: Any) -> None:
    sim = CameraSimulator(replace(CameraConfig(), clutter=False, noise_std=0.0), seed=3)
    for level in (10.0, 50.0, 90.0):
        ideal = sim.geometry.aspect_ratio(sim.config, level)
        # within 1 % of the full container's ratio (about 1.5 px of box height)
        assert meter.aspect_ratio(sim.render(level)) == pytest.approx(ideal, abs=0.015)
    # the surface is seen from above: the box height has an offset (the ellipses)
    assert sim.geometry.aspect_ratio(sim.config, 0.0) > 0.25


# -- the meter and the sensor ---------------------------------------------------------------------
def test_nominal_meter_setup(meter: Any) -> None:
    sim = CameraSimulator(seed=0)
    assert meter.roi == sim.container_roi
    assert meter.hsv_low[0] == sim.dye_hue - 8 and meter.hsv_high[0] == sim.dye_hue + 8
    assert meter.is_calibrated and 0.0 < meter.ar_empty < meter.ar_full
    assert nominal_meter(formula="paper").ar_empty == 0.0
    with pytest.raises(ValueError, match="formula must be 'affine' or 'paper'"):
        nominal_meter(formula="exact")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="sim must be a CameraSimulator"):
        nominal_meter("camera")  # type: ignore[arg-type]


def test_accuracy_within_one_percent_at_nominal(meter: Any) -> None:
    """The paper's accuracy (about 1 %) over 5-95 %, 19 levels x 3 seeds."""
    errors = []
    for seed in range(3):
        sim = CameraSimulator(seed=100 + seed)
        errors += [meter.measure(sim.render(level)) - level for level in LEVELS]
    err = np.abs(errors)
    assert err.max() < 1.0, err.max()
    assert err.mean() < 0.4


def test_paper_formula_is_biased_upwards_as_predicted() -> None:
    paper = nominal_meter(formula="paper")
    sim = CameraSimulator(seed=7)
    cfg, geo = sim.config, sim.geometry
    a = 100.0 * geo.aspect_ratio(cfg, 0.0) / geo.aspect_ratio(cfg, 100.0)
    assert 15.0 < a < 25.0  # about 20 % at an empty container
    for level in (10.0, 50.0, 90.0):
        reading = paper.measure(sim.render(level))
        assert reading - level > 0.5 * a * (1.0 - level / 100.0)
        assert reading == pytest.approx(a + (1.0 - a / 100.0) * level, abs=2.5)


def test_red_dye_uses_a_wrapping_hue_range() -> None:
    cfg = CameraConfig(dye_bgr=(40, 30, 200))
    sim = CameraSimulator(cfg, seed=4)
    m = nominal_meter(sim)
    assert m.hue_wraps
    for level in (10.0, 45.0, 80.0):
        assert m.measure(sim.render(level)) == pytest.approx(level, abs=1.0)


def test_empty_container_and_sensor(meter: Any) -> None:
    sim = CameraSimulator(seed=8)
    with pytest.raises(NoLiquidFound):
        meter.measure(sim.render(0.0))
    sensor = CameraLevelSensor(sim, meter)
    with pytest.raises(NoLiquidFound):
        sensor.read(0.0)
    assert CameraLevelSensor(sim, meter, empty_reads_zero=True).read(0.0) == 0.0
    assert sensor(40.0) == pytest.approx(40.0, abs=1.0)
    assert 0.0 <= sensor.read(115.0) <= 115.0
    with pytest.raises(TypeError, match="meter must be a LevelMeter"):
        CameraLevelSensor(sim, "meter")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="meter must be calibrated"):
        from uamcts.pouring.perception import LevelMeter

        CameraLevelSensor(sim, LevelMeter((0, 0, 5, 5), (0, 0, 0), (10, 255, 255)))


def test_camera_sensor_for_the_experiments() -> None:
    s1 = camera_sensor(np.random.default_rng(3))
    s2 = camera_sensor(np.random.default_rng(3))
    assert s1(0.0) == s2(0.0) == 0.0  # the empty container after a reset
    readings = [s1(v) for v in (12.0, 48.0, 83.0)]
    assert readings == [s2(v) for v in (12.0, 48.0, 83.0)]
    assert np.allclose(readings, [12.0, 48.0, 83.0], atol=1.0)
    with pytest.raises(NoLiquidFound):
        camera_sensor(0, empty_reads_zero=False)(0.0)
    assert CameraLevelSensor.nominal(seed=1).read(30.0) == pytest.approx(30.0, abs=1.0)


# -- examples and studies -------------------------------------------------------------------------
def test_example_images_can_be_perceived(tmp_path: Path) -> None:
    paths = render_example_images(tmp_path / "ex", levels=(20.0, 70.0), seed=0)
    assert set(paths) == {"full.png", "level_020.0.png", "level_070.0.png", "params.txt"}
    params = dict(
        line.split(" = ", 1)
        for line in Path(paths["params.txt"]).read_text().splitlines()
        if " = " in line and not line.startswith("#")
    )
    assert float(params["level_020.0.png"]) == 20.0

    def ints(key: str) -> tuple[int, ...]:
        return tuple(int(v) for v in params[key].split(","))

    for name, truth in (("level_020.0.png", 20.0), ("level_070.0.png", 70.0)):
        level, debug = perceive_image(
            paths[name],
            ints("roi"),
            ints("hsv_low"),
            ints("hsv_high"),
            full_path=paths["full.png"],
            ar_empty=float(params["ar_empty"]),
        )
        assert level == pytest.approx(truth, abs=1.0)
        assert debug.roi == ints("roi")


def test_robustness_study_rows() -> None:
    conds = robustness_conditions()
    assert "nominal" in conds and len(conds) >= 6
    subset = {k: conds[k] for k in ("nominal", "strong highlights (160 DN)")}
    rows = robustness_study(1, seed=0, levels=[20.0, 60.0], conditions=subset)
    assert [r.formula for r in rows] == ["paper", "affine", "affine"]
    assert all(isinstance(r, RobustnessRow) and r.n == 2 for r in rows)
    nominal = rows[1]
    assert nominal.failure_rate == 0.0 and nominal.max_abs < 1.0
    assert rows[0].bias > 5.0  # the paper's formula reads high
    table = format_robustness_table(rows)
    assert table.count("\n") == len(rows) + 1 and "| nominal | affine |" in table


def test_accuracy_by_level() -> None:
    rows = accuracy_by_level(levels=(0.0, 30.0), n_per_level=2, seed=0)
    assert rows[0][3] == 2  # level 0: no blob in both images
    assert rows[1][0] == 30.0 and abs(rows[1][1]) < 1.0 and rows[1][3] == 0
