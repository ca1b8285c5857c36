"""The simulated pouring plant (docs/plant.md)."""

from __future__ import annotations

import itertools
import math
from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uamcts.pouring.containers import bordeaux_bottle, open_cylinder, receiving_cylinder
from uamcts.pouring.plant import (
    DEFAULT_ALPHA_GRID,
    DEFAULT_D_GRID,
    PlantConfig,
    PouringPlant,
    default_action_grid,
    default_alpha_grid,
    default_d_grid,
    make_rng,
)

QUIET = PlantConfig(noise=False)
WIDE_QUIET = PlantConfig(noise=False, alpha_min=0.0, alpha_max=math.pi, d_min=0.0, d_max=30.0)


def quiet_plant(**changes: Any) -> PouringPlant:
    return PouringPlant(replace(QUIET, **changes))


def first_pour(cfg: PlantConfig, alpha: float, d: float) -> float:
    plant = PouringPlant(cfg)
    return plant.pour(alpha, d).poured_ml


# -- configuration ------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("initial_volume_ml", 0.0),
        ("initial_volume_ml", 900.0),
        ("angular_speed_rad_s", 0.0),
        ("angular_speed_rad_s", 5.0),
        ("alpha_min", -0.1),
        ("alpha_max", 4.0),
        ("d_min", -1.0),
        ("d_max", 31.0),
        ("discharge_coefficient", 0.0),
        ("discharge_coefficient", 1.5),
        ("glug_cap_ml_s", 0.5),
        ("discharge_rel_std", 0.5),
        ("glug_cap_rel_std", -0.1),
        ("alpha_std_rad", 0.3),
        ("onset_delay_s", 3.0),
        ("onset_delay_jitter_s", 0.2),
        ("level_noise_std_pct", -1.0),
        ("time_step_s", 0.5),
        ("angular_speed_rad_s", float("nan")),
    ],
)
def test_config_rejects_out_of_range_values_naming_them(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=field):
        PlantConfig(**{field: value})  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("noise", 1),
        ("bottle", "bottle"),
        ("receiver", open_cylinder(10.0, 10.0)),
        ("glug_cap_ml_s", "75"),
        ("time_step_s", None),
    ],
)
def test_config_rejects_wrong_types_naming_them(field: str, value: object) -> None:
    with pytest.raises(TypeError, match=field):
        PlantConfig(**{field: value})  # type: ignore[arg-type]


def test_config_cross_checks_name_the_parameter() -> None:
    with pytest.raises(ValueError, match="alpha_max"):
        PlantConfig(alpha_min=2.0, alpha_max=1.5)
    with pytest.raises(ValueError, match="d_max"):
        PlantConfig(d_min=1.0, d_max=1.0)
    with pytest.raises(ValueError, match="onset_delay_jitter_s"):
        PlantConfig(onset_delay_s=0.05, onset_delay_jitter_s=0.06)


def test_plant_rejects_a_wrong_config_and_seed() -> None:
    with pytest.raises(TypeError, match="config"):
        PouringPlant({"noise": False})  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="seed"):
        PouringPlant(seed="7")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="seed"):
        make_rng(-3)


# -- action validation ------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("alpha", "d", "exc", "name"),
    [
        (3.0, 1.0, ValueError, "alpha"),
        (1.0, 1.0, ValueError, "alpha"),
        (float("nan"), 1.0, ValueError, "alpha"),
        (float("inf"), 1.0, ValueError, "alpha"),
        ("2.0", 1.0, TypeError, "alpha"),
        (None, 1.0, TypeError, "alpha"),
        (True, 1.0, TypeError, "alpha"),
        (np.array([2.0]), 1.0, TypeError, "alpha"),
        (2.0, 0.0, ValueError, "d"),
        (2.0, 99.0, ValueError, "d"),
        (2.0, float("nan"), ValueError, "d"),
        (2.0, "1", TypeError, "d"),
    ],
)
def test_invalid_action_is_refused_before_anything_changes(
    alpha: object, d: object, exc: type[Exception], name: str
) -> None:
    plant = PouringPlant(seed=3)
    plant.pour(2.0, 0.5)
    before = plant.state
    rng_before = plant.rng.bit_generator.state
    with pytest.raises(exc, match=rf"^{name} "):
        plant.pour(alpha, d)  # type: ignore[arg-type]
    assert plant.state == before
    assert plant.rng.bit_generator.state == rng_before


def test_limits_are_exposed_and_inclusive() -> None:
    plant = PouringPlant(QUIET)
    assert plant.alpha_range == (DEFAULT_ALPHA_GRID[0], DEFAULT_ALPHA_GRID[-1])
    assert plant.d_range == (DEFAULT_D_GRID[0], DEFAULT_D_GRID[-1])
    plant.pour(*plant.alpha_range[:1], plant.d_range[1])
    plant.pour(plant.alpha_range[1], plant.d_range[0])
    assert plant.check_action(np.float32(2.0), np.int64(1)) == (2.0, 1.0)


# -- reset, state and measurement ----------------------------------------------------------------
def test_reset_gives_full_bottle_and_empty_container() -> None:
    plant = PouringPlant(QUIET)
    plant.pour(2.25, 1.0)
    assert plant.state.received_ml > 0
    level = plant.reset()
    assert level == 0.0
    st_ = plant.state
    assert st_.bottle_ml == QUIET.initial_volume_ml
    assert st_.received_ml == 0.0 and st_.spilled_ml == 0.0 and st_.n_pours == 0


def test_measurement_noise_is_about_one_percent() -> None:
    plant = PouringPlant(seed=11)
    plant.pour(2.25, 1.0)
    true = plant.state.true_level_pct
    samples = np.array([plant.measure() for _ in range(4000)])
    assert abs(samples.mean() - true) < 0.1
    assert 0.9 < samples.std() < 1.1
    empty = PouringPlant(seed=1)
    assert min(empty.measure() for _ in range(200)) >= 0.0  # the camera never reads < 0


def test_noise_switch() -> None:
    quiet = [PouringPlant(QUIET).pour(2.0, 0.7) for _ in range(3)]
    assert all(r == quiet[0] for r in quiet)
    assert quiet[0].measured_level_pct == quiet[0].true_level_pct
    noisy_plant = PouringPlant(seed=5)
    noisy = []
    for _ in range(20):
        noisy_plant.reset()
        noisy.append(noisy_plant.pour(2.0, 0.7))
    poured = np.array([r.poured_ml for r in noisy])
    assert poured.std() > 0.5  # pour-to-pour variability
    assert abs(poured.mean() - quiet[0].poured_ml) < 0.05 * quiet[0].poured_ml
    assert any(r.measured_level_pct != r.true_level_pct for r in noisy)


def test_determinism_for_a_given_seed() -> None:
    def run(seed: int) -> list[tuple[float, float]]:
        plant = PouringPlant(seed=seed)
        out = []
        for a, d in [(2.0, 0.5), (1.75, 1.2), (2.25, 0.1)]:
            r = plant.pour(a, d)
            out.append((r.measured_level_pct, r.poured_ml))
        return out

    assert run(42) == run(42)
    assert run(42) != run(43)
    plant = PouringPlant(seed=0)
    first = plant.reset(seed=9), plant.pour(2.0, 1.0)
    second = plant.reset(seed=9), plant.pour(2.0, 1.0)
    assert first == second
    gen = np.random.default_rng(4)
    assert PouringPlant(seed=gen).rng is gen


# -- physics invariants -------------------------------------------------------------------------
actions = st.tuples(
    st.floats(DEFAULT_ALPHA_GRID[0], DEFAULT_ALPHA_GRID[-1]),
    st.floats(DEFAULT_D_GRID[0], DEFAULT_D_GRID[-1]),
)


@settings(max_examples=30, deadline=None)
@given(seq=st.lists(actions, min_size=1, max_size=8), seed=st.integers(0, 2**32 - 1))
def test_mass_is_conserved_and_no_volume_is_negative(
    seq: list[tuple[float, float]], seed: int
) -> None:
    cfg = PlantConfig(receiver=receiving_cylinder(35.0, 80.0, 95.0))  # small: it overflows
    plant = PouringPlant(cfg, seed=seed)
    total_spilled = 0.0
    for alpha, d in seq:
        before = plant.state
        r = plant.pour(alpha, d)
        after = plant.state
        assert r.poured_ml >= 0.0 and r.spilled_ml >= 0.0
        assert after.bottle_ml >= 0.0 and after.received_ml >= 0.0
        assert before.bottle_ml - after.bottle_ml == pytest.approx(r.poured_ml, abs=1e-9)
        assert after.received_ml - before.received_ml + r.spilled_ml == pytest.approx(
            r.poured_ml, abs=1e-9
        )
        assert after.received_ml <= cfg.receiver.capacity_ml + 1e-9
        total_spilled += r.spilled_ml
        total = after.bottle_ml + after.received_ml + after.spilled_ml
        assert total == pytest.approx(cfg.initial_volume_ml, abs=1e-9)
    assert plant.state.spilled_ml == pytest.approx(total_spilled)


def test_overflow_counts_as_spilled() -> None:
    cfg = replace(WIDE_QUIET, receiver=receiving_cylinder(30.0, 50.0, 60.0))
    plant = PouringPlant(cfg)
    r = plant.pour(2.5, 5.0)
    cap = cfg.receiver.capacity_ml
    assert r.poured_ml > cap
    assert r.spilled_ml == pytest.approx(r.poured_ml - cap)
    assert plant.state.received_ml == pytest.approx(cap)
    assert r.true_level_pct == pytest.approx(cfg.receiver.brim_level_pct)


def test_no_flow_below_the_critical_angle() -> None:
    plant = PouringPlant(WIDE_QUIET)
    alpha_c = plant.critical_angle()
    assert alpha_c == pytest.approx(bordeaux_bottle().critical_angle(750.0), abs=2e-3)
    assert plant.pour(alpha_c - 0.01, 30.0).poured_ml == 0.0
    assert plant.pour(0.5, 30.0).poured_ml == 0.0
    assert plant.state.bottle_ml == 750.0
    assert plant.pour(alpha_c + 0.05, 5.0).poured_ml > 0.0
    # a long hold drains the fill towards V_ret(alpha) from above (the last of the excess
    # trickles over the lip ever more slowly) and never below it
    v_ret = plant.retained_volume_ml(1.5)
    left = []
    for d in (2.0, 10.0, 30.0):
        plant.reset()
        plant.pour(1.5, d)
        left.append(plant.state.bottle_ml)
    assert left[0] > left[1] > left[2] >= v_ret
    assert left[2] - v_ret < 0.1 * (750.0 - v_ret)
    # below the critical angle of the new fill nothing pours
    assert plant.critical_angle() > 1.45
    assert plant.pour(1.45, 30.0).poured_ml == 0.0


def test_no_flow_below_the_critical_angle_of_an_open_cylinder() -> None:
    r, h, h0 = 30.0, 100.0, 70.0
    cyl = open_cylinder(r, h)
    v0 = float(cyl.volume_below(h0))
    alpha_c = math.atan((h - h0) / r)
    cfg = replace(WIDE_QUIET, bottle=cyl, initial_volume_ml=v0)
    assert PouringPlant(cfg).pour(alpha_c - 0.01, 20.0).poured_ml == 0.0
    assert PouringPlant(cfg).pour(alpha_c + 0.02, 2.0).poured_ml > 0.0


@pytest.mark.parametrize("d", [0.1, 0.6, 1.5])
def test_poured_grows_with_alpha_on_the_grid(d: float) -> None:
    poured = [first_pour(QUIET, a, d) for a in DEFAULT_ALPHA_GRID]
    assert np.all(np.diff(poured) > 0.0)


@pytest.mark.parametrize("alpha", DEFAULT_ALPHA_GRID)
def test_poured_grows_with_d_on_the_grid(alpha: float) -> None:
    poured = [first_pour(QUIET, alpha, d) for d in DEFAULT_D_GRID]
    assert np.all(np.diff(poured) > 0.0)


@settings(max_examples=30, deadline=None)
@given(
    a1=st.floats(1.2, 3.0),
    a2=st.floats(1.2, 3.0),
    d1=st.floats(0.0, 4.0),
    d2=st.floats(0.0, 4.0),
    v0=st.floats(100.0, 770.0),
)
def test_poured_is_monotonic_in_alpha_and_d(
    a1: float, a2: float, d1: float, d2: float, v0: float
) -> None:
    cfg = replace(WIDE_QUIET, initial_volume_ml=v0)
    lo_a, hi_a = sorted((a1, a2))
    lo_d, hi_d = sorted((d1, d2))
    assert first_pour(cfg, hi_a, lo_d) >= first_pour(cfg, lo_a, lo_d) - 1e-9
    assert first_pour(cfg, lo_a, hi_d) >= first_pour(cfg, lo_a, lo_d) - 1e-9


@pytest.mark.parametrize(("alpha", "d"), [(1.5, 0.5), (1.75, 0.1), (2.0, 0.5), (2.25, 1.5)])
def test_the_same_action_pours_less_as_the_bottle_empties(alpha: float, d: float) -> None:
    plant = PouringPlant(replace(QUIET, receiver=receiving_cylinder(60.0, 100.0, 150.0)))
    poured = []
    for _ in range(4):
        poured.append(plant.pour(alpha, d).poured_ml)
    assert poured[0] > 0.0
    assert all(b < a or a == 0.0 for a, b in itertools.pairwise(poured))
    by_fill = [
        first_pour(replace(QUIET, initial_volume_ml=v), alpha, d) for v in (750, 600, 450, 300)
    ]
    assert all(b <= a for a, b in itertools.pairwise(by_fill))
    assert by_fill[-1] < by_fill[0]


def test_duration_is_ramp_hold_ramp() -> None:
    cfg = replace(QUIET, angular_speed_rad_s=1.25)
    r = PouringPlant(cfg).pour(2.0, 0.8)
    assert r.duration_s == pytest.approx(2 * 2.0 / 1.25 + 0.8)


def test_faster_ramps_pour_less() -> None:
    slow = first_pour(replace(QUIET, angular_speed_rad_s=0.5), 2.0, 0.5)
    fast = first_pour(replace(QUIET, angular_speed_rad_s=2.0), 2.0, 0.5)
    assert fast < slow


def test_flow_also_happens_during_the_ramps() -> None:
    # With a near-zero hold, all the liquid pours while turning.
    cfg = replace(QUIET, d_min=0.0)
    assert first_pour(cfg, 2.25, 0.0) > 50.0


def test_upside_down_bottle_empties_in_about_ten_seconds() -> None:
    cfg = replace(WIDE_QUIET, angular_speed_rad_s=3.0)
    plant = PouringPlant(cfg)
    ramps = 2 * math.pi / 3.0
    # find the hold after which the bottle is (nearly) empty
    holds = np.arange(0.0, 20.0, 0.5)
    left = []
    for d in holds:
        plant.reset()
        plant.pour(math.pi, float(d))
        left.append(plant.state.bottle_ml)
    t_empty = ramps + float(holds[np.argmax(np.array(left) < 5.0)])
    assert 8.0 <= t_empty <= 14.0


def test_glug_cap_limits_the_flow() -> None:
    low = first_pour(replace(QUIET, glug_cap_ml_s=40.0), 2.25, 1.5)
    high = first_pour(replace(QUIET, glug_cap_ml_s=120.0), 2.25, 1.5)
    assert low < high
    # capped flow: d seconds more hold pour at most cap * d more
    a = first_pour(QUIET, 2.25, 0.5)
    b = first_pour(QUIET, 2.25, 1.5)
    assert b - a == pytest.approx(QUIET.glug_cap_ml_s * 1.0, rel=0.05)


# -- the recommended grid -----------------------------------------------------------------------
def test_grid_steps_and_limits() -> None:
    a = default_alpha_grid()
    d = default_d_grid()
    assert np.allclose(np.diff(a), 0.25)
    assert np.allclose(np.diff(d), 0.1)
    plant = PouringPlant(QUIET)
    assert a.min() >= plant.alpha_range[0] and a.max() <= plant.alpha_range[1]
    assert d.min() >= plant.d_range[0] and d.max() <= plant.d_range[1]
    grid = default_action_grid()
    assert grid.shape == (a.size * d.size, 2)


def test_every_grid_action_pours_over_a_useful_range_of_levels() -> None:
    rc = QUIET.receiver
    for alpha, d in default_action_grid():
        # from a full bottle every action pours at least 1 % level
        assert first_pour(QUIET, alpha, d) >= 0.01 * rc.max_fill_volume_ml
    for alpha in DEFAULT_ALPHA_GRID[1:]:
        # the bottle left when the container is 90 % full still pours
        v = QUIET.initial_volume_ml - float(rc.volume_for_level(90.0))
        assert first_pour(replace(QUIET, initial_volume_ml=v), alpha, 0.1) > 0.01 * 502.0
    # 1.5 rad still pours at 40 % for the shortest hold
    v40 = QUIET.initial_volume_ml - float(rc.volume_for_level(40.0))
    assert first_pour(replace(QUIET, initial_volume_ml=v40), 1.5, 0.1) > 0.0


def test_targets_from_20_to_80_percent_take_one_to_four_pours() -> None:
    single = []
    for alpha, d in default_action_grid():
        single.append(PouringPlant(QUIET).pour(alpha, d).true_level_pct)
    assert min(abs(x - 20.0) for x in single) <= 2.5  # 20 % in one pour
    assert max(single) < 80.0  # 80 % needs more than one pour ...
    plant = PouringPlant(QUIET)
    for _ in range(2):
        level = plant.pour(2.25, 1.5).true_level_pct
    assert level >= 80.0  # ... and no more than a few
    assert 10.0 < float(np.mean(single)) < 40.0  # a pour moves the level by tens of %


def test_query_validation_names_the_parameter() -> None:
    plant = PouringPlant(QUIET)
    with pytest.raises(ValueError, match="alpha"):
        plant.retained_volume_ml(4.0)
    with pytest.raises(ValueError, match="volume_ml"):
        plant.critical_angle(-5.0)
    with pytest.raises(TypeError, match="alpha"):
        plant.can_pour("2")  # type: ignore[arg-type]
    assert plant.can_pour(2.0) and not plant.can_pour(1.25)
