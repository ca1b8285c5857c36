"""Numbers in the docs that come from the code are recomputed here, so they stay true."""

import re
from pathlib import Path

import pytest

from uamcts.pouring.plant import PlantConfig, PouringPlant

DOCS = Path(__file__).parents[1] / "docs"


def _pour_table():
    text = (DOCS / "plant.md").read_text()
    header = "| (alpha, d) | 0 % | 30 % | 60 % | 90 % |"
    body = text[text.index(header) :].splitlines()[2:]
    rows = []
    for line in body:
        m = re.match(r"\| \(([\d.]+), ([\d.]+)\) \|(.*)\|$", line)
        if not m:
            break
        cells = [float(c) for c in m.group(3).split("|")]
        rows.append((float(m.group(1)), float(m.group(2)), cells))
    return rows


def test_plant_doc_pour_table_matches_noise_free_plant():
    rows = _pour_table()
    assert len(rows) == 12
    cfg = PlantConfig(noise=False)
    plant = PouringPlant(cfg)
    for alpha, d, cells in rows:
        for level, documented in zip((0.0, 30.0, 60.0, 90.0), cells, strict=True):
            received = cfg.receiver.volume_for_level(level)
            plant.restore(cfg.initial_volume_ml - received, received)
            # Poured volume, spill included (a big pour at 90 % overflows the brim).
            poured = 100.0 * plant.pour(alpha, d).poured_ml / cfg.receiver.max_fill_volume_ml
            assert poured == pytest.approx(documented, abs=0.05), (alpha, d, level)


def test_plant_doc_time_step_claim():
    """docs/plant.md: a ramp step of 0.001 s instead of 0.02 s changes no grid pour from
    0, 30 or 60 % by more than 0.7 ml (0.14 % level)."""
    from uamcts.pouring.plant import default_action_grid

    coarse = PouringPlant(PlantConfig(noise=False))
    fine = PouringPlant(PlantConfig(noise=False, time_step_s=0.001))
    assert coarse.config.time_step_s == 0.02
    worst = 0.0
    for level in (0.0, 30.0, 60.0):
        for alpha, d in default_action_grid():
            poured = []
            for plant in (coarse, fine):
                received = plant.config.receiver.volume_for_level(level)
                plant.restore(plant.config.initial_volume_ml - received, received)
                poured.append(plant.pour(alpha, d).poured_ml)
            worst = max(worst, abs(poured[0] - poured[1]))
    assert worst <= 0.7
    assert round(100.0 * 0.7 / coarse.config.receiver.max_fill_volume_ml, 2) == 0.14
