"""The camera measurement of the concentration by Beer-Lambert (docs/perception.md,
"Concentration (Beer-Lambert)") and its use in the mixing plant."""

from __future__ import annotations

import hashlib
import math
import re

import numpy as np
import pytest

pytest.importorskip("cv2")

from uamcts.cli import main
from uamcts.mixing import MixingPlant, MixingPlantConfig
from uamcts.mixing.camera import camera_concentration_sensor
from uamcts.pouring.camera import (
    BeerLambertDye,
    CameraConcentrationSensor,
    CameraConfig,
    CameraSimulator,
    concentration_accuracy,
    nominal_concentration_meter,
    nominal_meter,
)
from uamcts.pouring.perception import NoLiquidFound

#: Tolerance of one reading (g/l). `uamcts camera --concentration --seed 0
#: --n-per-level 10` gives a max abs error of 0.19 g/l and a std of 0.043 g/l over 480
#: images (docs/perception.md); 0.3 is that maximum plus about 2.5 std.
TOL = 0.3

QUIET = CameraConfig(noise_std=0.0, gain_std=0.0, offset_std=0.0, color_temp_std=0.0, clutter=False)


@pytest.fixture(scope="module")
def meter():
    return nominal_concentration_meter()


def test_calibration_recovers_the_reference_concentrations(meter) -> None:
    assert meter.is_calibrated and meter.concentrate == 10.0
    assert meter.b[2] > meter.b[1] > meter.b[0] > 0.0  # red absorbs most, blue least
    assert 0.0 < meter.stray[2] < 0.3  # the glass's light, about 20 / 180 of the blank
    sim = CameraSimulator(seed=99)
    for c in (2.0, 8.0):  # the references (0.2 and 0.8 of the concentrate)
        readings = [meter.measure(sim.render(50.0, concentration=c), 50.0) for _ in range(5)]
        assert abs(np.mean(readings) - c) < 0.1
    quiet = nominal_concentration_meter(QUIET, n_calib=1)
    qsim = CameraSimulator(QUIET, seed=0)
    for c in (2.0, 8.0):
        assert quiet.measure(qsim.render(50.0, concentration=c), 50.0) == pytest.approx(c, abs=0.02)


def test_readings_over_the_range_are_within_the_tolerance(meter) -> None:
    sensor = CameraConcentrationSensor(CameraSimulator(seed=2024), meter, clip=False)
    errors = [
        sensor(lv, c) - c
        for lv in (meter.min_level_pct, 12.0, 40.0, 80.0, 115.0)
        for c in np.linspace(0.0, 10.0, 11)
        for _ in range(2)
    ]
    assert np.max(np.abs(errors)) < TOL
    assert np.mean(np.abs(errors)) < 0.1


def test_a_wrong_dye_fails_the_tolerance(meter) -> None:
    # the tolerance can fail: a camera whose dye absorbs 20 % more reads ~20 % high
    strong = BeerLambertDye(epsilon_bgr=(0.00075, 0.006, 0.0135))
    sensor = CameraConcentrationSensor(CameraSimulator(seed=1, absorption=strong), meter)
    assert sensor(50.0, 6.0) - 6.0 > TOL


def test_readings_are_clipped_to_the_concentrate(meter) -> None:
    sim = CameraSimulator(seed=3)
    assert meter.measure(sim.render(50.0, concentration=0.0), 50.0) >= 0.0
    assert meter.measure(sim.render(50.0, concentration=14.0), 50.0) == 10.0
    assert meter.measure(sim.render(50.0, concentration=14.0), 50.0, clip=False) > 12.0


def test_deterministic_for_a_seed() -> None:
    def readings(seed: int) -> list[float]:
        s = camera_concentration_sensor(seed)
        return [s(lv, c) for lv, c in ((30.0, 1.0), (60.0, 5.0), (90.0, 9.0))]

    assert readings(5) == readings(5)
    assert readings(5) != readings(6)


def test_plant_with_a_sensor_reports_its_readings() -> None:
    calls: list[tuple[float, float]] = []

    def fake(level: float, conc: float) -> float:
        calls.append((level, conc))
        return 3.25

    plant = MixingPlant(seed=0, concentration_sensor=fake)
    plant.reset()
    r = plant.pour(1, 2.0, 1.0)
    assert r.measured_concentration == 3.25
    assert calls[-1] == pytest.approx((r.true_level_pct, r.true_concentration))
    assert abs(r.measured_level_pct - r.true_level_pct) < 5.0  # the level stays direct

    cam = MixingPlant(seed=0, concentration_sensor=camera_concentration_sensor(1))
    cam.reset()
    for bottle, alpha, d in ((1, 1.8, 0.5), (0, 1.9, 0.8), (1, 1.8, 0.5), (0, 2.0, 1.0)):
        r = cam.pour(bottle, alpha, d)
        assert abs(r.measured_concentration - r.true_concentration) < TOL
    with pytest.raises(TypeError, match="concentration_sensor"):
        MixingPlant(concentration_sensor=5)  # type: ignore[arg-type]


def test_empty_receiver_and_thin_layer_rules(meter) -> None:
    cfg = MixingPlantConfig(concentration_noise_std=0.0)
    sensor = camera_concentration_sensor(0, cfg)
    assert sensor(0.0, 0.0) == 0.0  # an empty receiver: no liquid, no draw
    assert MixingPlant(cfg, seed=0, concentration_sensor=sensor).reset()[1] == 0.0
    assert 3.0 < meter.min_level_pct < 7.0
    thin = 0.5 * meter.min_level_pct
    assert sensor(thin, 4.0) == 4.0  # below the region's minimum: the direct reading
    noisy = camera_concentration_sensor(0)
    values = [noisy(thin, 4.0) for _ in range(50)]
    assert all(math.isfinite(v) for v in values) and 3.5 < np.mean(values) < 4.5
    allowed = re.escape(f"level_pct must be in [{meter.min_level_pct:g}, 115]")
    with pytest.raises(ValueError, match=allowed):
        meter.measure(CameraSimulator(seed=0).render(thin, concentration=4.0), thin)


def test_the_level_meter_cannot_see_a_weak_dye() -> None:
    # why the mixing plant keeps the direct level: clear water and weak dye show no blob
    sim, lm = CameraSimulator(seed=4), nominal_meter()
    for c in (0.0, 1.0, 2.0):
        with pytest.raises(NoLiquidFound):
            lm.measure(sim.render(50.0, concentration=c))
    assert abs(lm.measure(sim.render(50.0, concentration=10.0)) - 50.0) < 1.0


def test_default_pouring_render_is_unchanged() -> None:
    import cv2

    a, b = CameraSimulator(seed=8), CameraSimulator(seed=8)
    assert np.array_equal(a.render(40.0), b.render(40.0, concentration=None))
    from uamcts.environment import arithmetic_fingerprint

    # Bit-exact digests hold within one build only: the same OpenCV and NumPy and the
    # same arithmetic (BLAS kernels and SIMD level, uamcts.environment).
    build = (cv2.__version__, np.__version__, arithmetic_fingerprint())
    if build != ("5.1.0", "2.4.6", "d513fc24e0b5"):
        pytest.skip(f"the digests were taken with another build than {build}")
    # sha256 of the same renders by the commit before the concentration rendering
    expected = [
        "b84128eb7d463acf4ff18e16966d8108a5ba7fc47559139dad777c284984f4db",
        "590284852451c4b017b56705efebbb75aec7c06173a99d38568fb6a9121dae20",
    ]
    configs = ((CameraConfig(), 0), (CameraConfig(occlusion_prob=0.5, noise_std=8.0), 7))
    for (cfg, seed), digest in zip(configs, expected, strict=True):
        sim, h = CameraSimulator(cfg, seed), hashlib.sha256()
        for lv in (0.0, 3.0, 42.0, 100.0, 115.0):
            h.update(sim.render(lv).tobytes())
        assert h.hexdigest() == digest


def test_render_follows_beer_lambert() -> None:
    sim = CameraSimulator(QUIET, seed=0)
    m = nominal_concentration_meter(QUIET, n_calib=1)
    a = m.absorbance(sim.render(50.0, concentration=5.0), 50.0)
    expected = np.asarray(sim.absorption.epsilon_bgr) * 5.0 * 8.0  # 80 mm path
    corrected = -np.log10((1 + m.stray) * 10.0**-a - m.stray)
    assert corrected == pytest.approx(expected, abs=0.02)
    info = sim.render_with_info(20.0, concentration=2.5)[1]
    assert info.concentration == 2.5 and sim.render_with_info(20.0)[1].concentration is None


@pytest.mark.parametrize(
    ("call", "text"),
    [
        (
            lambda: CameraSimulator(seed=0).render(50.0, concentration=-1.0),
            r"concentration.*\[0, 1000\]",
        ),
        (
            lambda: CameraSimulator(seed=0).render(50.0, concentration=math.nan),
            "concentration.*finite",
        ),
        (lambda: camera_concentration_sensor(0)(50.0, 10.5), r"true_concentration.*\[0, 10\]"),
        (lambda: camera_concentration_sensor(0)(-1.0, 1.0), r"true_level_pct.*\[0, 115\]"),
        (lambda: camera_concentration_sensor(0)(math.inf, 1.0), "true_level_pct.*finite"),
        (lambda: BeerLambertDye(epsilon_bgr=(-0.1, 0.0, 0.0)), r"epsilon_bgr\[0\].*\[0, 1\]"),
        (lambda: BeerLambertDye(path_mm=0.0), r"path_mm.*\(0, 2000\]"),
        (lambda: nominal_concentration_meter(concentrate=-2.0), r"concentrate.*\(0, 1000\]"),
    ],
)
def test_bad_arguments_raise_value_error(call, text) -> None:
    with pytest.raises(ValueError, match=text):
        call()


def test_accuracy_table_and_cli(capsys) -> None:
    rows = concentration_accuracy(1, 0, levels=(50.0,))
    assert [r.concentration for r in rows][-1] is None and rows[-1].n == 12
    assert rows[-1].max_abs < TOL
    assert main(["camera", "--concentration", "--n-per-level", "1"]) == 0
    out = capsys.readouterr().out
    assert "| true c (g/l) |" in out and "| all | 48 |" in out
