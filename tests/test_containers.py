"""Geometry of the containers (docs/plant.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from uamcts.pouring.containers import (
    GRAVITY_MM_S2,
    Container,
    ReceivingContainer,
    RetentionTable,
    bordeaux_bottle,
    default_receiver,
    open_cylinder,
    receiving_cylinder,
    retention_table,
    tumbler,
)

BOTTLE = bordeaux_bottle()


def _monte_carlo_below_plane(
    c: Container, alpha: float, s: float, n: int = 400_000, seed: int = 0
) -> float:
    """Volume below the plane by rejection sampling in the bounding cylinder: independent of
    the slice integral used by the code."""
    rng = np.random.default_rng(seed)
    r_max = max(c.r_mm)
    h = c.height_mm
    x = rng.uniform(-r_max, r_max, n)
    y = rng.uniform(-r_max, r_max, n)
    z = rng.uniform(0.0, h, n)
    inside = x * x + y * y <= c.radius(z) ** 2
    height = -x * math.sin(alpha) + z * math.cos(alpha) - c.lip_height_mm(alpha)
    below = inside & (height <= s)
    box = (2 * r_max) ** 2 * h * 1e-3
    return float(box * below.mean())


# -- upright volumes ----------------------------------------------------------------------------
def test_cylinder_volume_is_pi_r2_h() -> None:
    c = open_cylinder(30.0, 100.0)
    for h in (0.0, 10.0, 55.5, 100.0):
        assert float(c.volume_below(h)) == pytest.approx(math.pi * 900.0 * h * 1e-3, rel=1e-12)
    assert c.brim_volume_ml == pytest.approx(math.pi * 900.0 * 100.0 * 1e-3)


def test_tumbler_volume_is_frustum() -> None:
    c = tumbler(30.0, 40.0, 90.0)
    h = 45.0
    r_h = 35.0
    expected = math.pi * h / 3.0 * (30.0**2 + 30.0 * r_h + r_h**2) * 1e-3
    assert float(c.volume_below(h)) == pytest.approx(expected, rel=1e-12)


@settings(max_examples=40, deadline=None)
@given(frac=st.floats(0.0, 1.0))
def test_height_for_volume_inverts_volume_below(frac: float) -> None:
    for c in (BOTTLE, tumbler(30.0, 45.0, 100.0), tumbler(40.0, 25.0, 80.0)):
        v = frac * c.brim_volume_ml
        h = float(c.height_for_volume(v))
        assert 0.0 <= h <= c.height_mm
        assert float(c.volume_below(h)) == pytest.approx(v, abs=1e-9)


def test_bordeaux_bottle_matches_the_spec_facts() -> None:
    # brimful 760-780 ml, 750 ml reaches about the base of the neck, 18.5 mm bore at the
    # mouth widening to about 21 mm, inner body radius about 34 mm, about 300 mm tall.
    assert 760.0 <= BOTTLE.brim_volume_ml <= 780.0
    h750 = float(BOTTLE.height_for_volume(750.0))
    assert 205.0 <= h750 <= 235.0
    assert BOTTLE.mouth_radius_mm * 2 == pytest.approx(18.5)
    assert max(r for z, r in zip(BOTTLE.z_mm, BOTTLE.r_mm, strict=True) if z > 240) * 2 == (
        pytest.approx(21.0)
    )
    assert max(BOTTLE.r_mm) == pytest.approx(34.0)
    assert 280.0 <= BOTTLE.height_mm <= 300.0


# -- tilted volumes -----------------------------------------------------------------------------
def test_retained_volume_ends() -> None:
    assert float(BOTTLE.retained_volume(0.0)) == pytest.approx(BOTTLE.brim_volume_ml, rel=1e-12)
    assert float(BOTTLE.retained_volume(math.pi)) == pytest.approx(0.0, abs=1e-9)
    cyl = open_cylinder(30.0, 100.0)
    assert float(cyl.retained_volume(math.pi / 2)) == pytest.approx(0.0, abs=1e-9)


def test_retained_volume_decreases_with_tilt() -> None:
    alphas = np.linspace(0.0, math.pi, 721)
    for c in (BOTTLE, open_cylinder(30.0, 100.0), tumbler(30.0, 45.0, 100.0)):
        v = c.retained_volume(alphas)
        assert np.all(np.diff(v) <= 1e-9)
        assert v[0] > v[-1]


@pytest.mark.parametrize("alpha", [0.2, 0.9, 1.3, 1.45, 1.6, 2.2])
def test_bottle_volume_below_plane_matches_monte_carlo(alpha: float) -> None:
    for s in (0.0, 6.0):
        exact = float(BOTTLE.volume_below_plane(alpha, s))
        mc = _monte_carlo_below_plane(BOTTLE, alpha, s)
        assert exact == pytest.approx(mc, rel=0.01, abs=2.0)


def test_cylinder_retained_volume_in_the_hoof_regime_matches_monte_carlo() -> None:
    cyl = open_cylinder(30.0, 100.0)
    alpha = 1.2  # tan(alpha) > H / (2 R): the lip plane cuts the bottom
    assert math.tan(alpha) > 100.0 / 60.0
    assert float(cyl.retained_volume(alpha)) == pytest.approx(
        _monte_carlo_below_plane(cyl, alpha, 0.0), rel=0.01
    )


@settings(max_examples=40, deadline=None)
@given(
    radius=st.floats(10.0, 60.0),
    height=st.floats(40.0, 200.0),
    frac=st.floats(0.5, 0.999),
)
def test_open_cylinder_critical_angle_closed_form(
    radius: float, height: float, frac: float
) -> None:
    """Spec: for fill height h0 >= H/2 the critical angle is atan((H - h0) / R)."""
    cyl = open_cylinder(radius, height)
    h0 = frac * height
    v0 = float(cyl.volume_below(h0))
    expected = math.atan((height - h0) / radius)
    assert cyl.critical_angle(v0) == pytest.approx(expected, abs=1e-9)
    # and V_ret at that angle is the fill, by the closed form pi R^2 (H - R tan alpha)
    closed = math.pi * radius**2 * (height - radius * math.tan(expected)) * 1e-3
    assert float(cyl.retained_volume(expected)) == pytest.approx(closed, rel=1e-10)


def test_critical_angle_grows_as_the_fill_drops() -> None:
    vols = np.linspace(760.0, 20.0, 40)
    angles = [BOTTLE.critical_angle(float(v)) for v in vols]
    assert np.all(np.diff(angles) > 0.0)
    assert BOTTLE.critical_angle(BOTTLE.brim_volume_ml) == 0.0
    assert BOTTLE.critical_angle(0.0) == math.pi


def test_retention_table_agrees_with_exact_curve() -> None:
    table = retention_table(BOTTLE)
    assert isinstance(table, RetentionTable)
    for v in (750.0, 600.0, 432.0, 250.0, 50.0):
        assert table.critical_angle(v) == pytest.approx(BOTTLE.critical_angle(v), abs=2e-3)
    for a in (0.5, 1.3, 1.5, 1.7):
        assert table.retained(a) == pytest.approx(float(BOTTLE.retained_volume(a)), abs=0.5)


# -- lip width and weir flow ----------------------------------------------------------------------
def test_lip_width_is_the_mouth_chord() -> None:
    rm = BOTTLE.mouth_radius_mm
    alpha = 1.1
    top = 2 * rm * math.sin(alpha)
    assert float(BOTTLE.lip_width_mm(alpha, 0.0)) == pytest.approx(0.0)
    assert float(BOTTLE.lip_width_mm(alpha, top / 2)) == pytest.approx(2 * rm)
    assert float(BOTTLE.lip_width_mm(alpha, top * 1.01)) == 0.0
    assert float(BOTTLE.lip_width_mm(alpha, -1.0)) == 0.0
    area, _ = quad(lambda z: float(BOTTLE.lip_width_mm(alpha, z)), 0.0, top)
    assert area == pytest.approx(math.pi * rm**2 * math.sin(alpha), rel=1e-6)


@pytest.mark.parametrize("alpha", [0.8, 1.2, math.pi / 2])
@pytest.mark.parametrize("head", [2.0, 9.0, 30.0])
def test_weir_flow_is_the_weir_integral(alpha: float, head: float) -> None:
    top = 2 * BOTTLE.mouth_radius_mm * math.sin(alpha)
    integral, _ = quad(
        lambda z: float(BOTTLE.lip_width_mm(alpha, z)) * math.sqrt(2 * GRAVITY_MM_S2 * (head - z)),
        0.0,
        min(head, top),
        limit=200,
    )
    expected = 0.6 * integral * 1e-3
    assert float(BOTTLE.weir_flow_ml_s(alpha, head, 0.6)) == pytest.approx(expected, rel=2e-3)


def test_weir_flow_upside_down_is_torricelli() -> None:
    area = math.pi * BOTTLE.mouth_radius_mm**2
    for head in (1.0, 50.0):
        expected = 0.6 * area * math.sqrt(2 * GRAVITY_MM_S2 * head) * 1e-3
        assert float(BOTTLE.weir_flow_ml_s(math.pi, head, 0.6)) == pytest.approx(expected, rel=1e-3)


def test_weir_flow_grows_with_head_and_vanishes_without() -> None:
    heads = np.linspace(0.0, 60.0, 61)
    for alpha in (0.9, 1.5, 2.2):
        q = BOTTLE.weir_flow_ml_s(alpha, heads)
        assert q[0] == 0.0
        assert np.all(np.diff(q) > 0.0)


# -- receiving container ------------------------------------------------------------------------
def test_receiving_cylinder_level_is_volume_fraction() -> None:
    rc = default_receiver()
    assert rc.max_fill_volume_ml == pytest.approx(math.pi * 40.0**2 * 100.0 * 1e-3)
    half = rc.max_fill_volume_ml / 2
    assert float(rc.level_pct(half)) == pytest.approx(50.0)
    assert rc.brim_level_pct == pytest.approx(115.0)
    assert float(rc.level_pct(10 * rc.capacity_ml)) == pytest.approx(115.0)


def test_tumbler_level_is_by_height_not_volume() -> None:
    rc = ReceivingContainer(tumbler(30.0, 45.0, 110.0), max_fill_height_mm=100.0)
    half_volume = rc.max_fill_volume_ml / 2
    level = float(rc.level_pct(half_volume))
    assert level > 55.0  # a tumbler widening upwards is half full by volume above mid height
    h = float(rc.container.height_for_volume(half_volume))
    assert level == pytest.approx(100.0 * h / 100.0)
    assert float(rc.volume_for_level(level)) == pytest.approx(half_volume)


# -- validation ---------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"z_mm": (0.0, 50.0, 40.0), "r_mm": (10.0, 10.0, 10.0)}, "z_mm"),
        ({"z_mm": (1.0, 50.0), "r_mm": (10.0, 10.0)}, "z_mm[0]"),
        ({"z_mm": (0.0, 50.0), "r_mm": (10.0, -1.0)}, "r_mm[1]"),
        ({"z_mm": (0.0, 50.0), "r_mm": (10.0,)}, "r_mm"),
        ({"z_mm": (0.0,), "r_mm": (10.0,)}, "z_mm"),
        ({"z_mm": (0.0, float("nan")), "r_mm": (10.0, 10.0)}, "z_mm[1]"),
    ],
)
def test_container_validation_names_the_parameter(kwargs: dict[str, object], name: str) -> None:
    with pytest.raises(ValueError, match=name.replace("[", r"\[").replace("]", r"\]")):
        Container(**kwargs)  # type: ignore[arg-type]


def test_factory_and_receiver_validation_names_the_parameter() -> None:
    with pytest.raises(ValueError, match="radius_mm"):
        open_cylinder(0.0, 10.0)
    with pytest.raises(ValueError, match="height_mm"):
        open_cylinder(10.0, -1.0)
    with pytest.raises(ValueError, match="top_radius_mm"):
        tumbler(10.0, 0.0, 10.0)
    with pytest.raises(ValueError, match="max_fill_height_mm"):
        receiving_cylinder(40.0, 120.0, 115.0)
    with pytest.raises(TypeError, match="z_mm"):
        Container(("a", 1.0), (1.0, 1.0))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="volume_ml"):
        BOTTLE.critical_angle(-1.0)


def test_retention_table_validation_names_the_parameter() -> None:
    with pytest.raises(ValueError, match="n"):
        RetentionTable(BOTTLE, n=4)
