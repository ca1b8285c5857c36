"""``ReproduceSettings`` in three parts: the settings ids and documents of before the split."""

from __future__ import annotations

import json
from typing import Any

import pytest

from uamcts.experiments.settings import PlannerParameters, ReproduceSettings, RunSettings
from uamcts.mixing.settings import MixingSettings
from uamcts.pouring.settings import PouringSettings
from uamcts.study.migrate import first_form, migrate

#: Settings and the ids the flat settings of before the split gave them.
IDS: list[tuple[dict[str, Any], str]] = [
    ({}, "decfd4990d38e05f"),
    ({"trials": 6, "iterations": 300, "seconds": None}, "a4850fc8ef1910f6"),
    (
        {
            "task": "mixing",
            "inflation_signs": (1, 0),
            "trials": 4,
            "iterations": 300,
            "seconds": None,
        },
        "912aa39beeaa3ebb",
    ),
    ({"task": "mixing", "planners": ("mcts", "ua-mcts-1"), "tolerance_y": 0.5}, "de74c61ab7e8a42f"),
    (
        {"task": "mixing", "inflation_signs": (-1, 1), "tolerance": 3.0, "x_ref_high": 60.0},
        "488ce66bbfe507bb",
    ),
    (
        {"actions": "continuous", "sizes": (5, 40), "iterations": 300, "seconds": None},
        "8b9262f502fb1313",
    ),
    ({"actions": "continuous", "k_action": 3.0, "alpha_action": 0.4}, "4e0b84c935d38609"),
    (
        {
            "plant": "table1-steady",
            "mde_rho": 0.8,
            "sizes": (5, 10),
            "planners": ("mcts", "ua-mcts-1"),
        },
        "06865ab03e0139cb",
    ),
    (
        {
            "tolerance": 3.0,
            "n_max": 5,
            "reward": "goal-only",
            "x_ref_low": 30.0,
            "x_ref_high": 70.0,
        },
        "d3bb47b922b8fb8c",
    ),
    (
        {
            "h": 5.0,
            "tau": 0.2,
            "w": 1.0,
            "c_uct": 2.0,
            "max_depth": 20,
            "n_rollouts": 3,
            "gamma": 0.9,
        },
        "51063d424fb94668",
    ),
    ({"model": "oracle", "sizes": (0,)}, "480a8575ec3364e7"),
    (
        {"mde": "std", "measure": "camera", "max_actions": 12, "seed": 3, "data_seed": 2},
        "f77cc7ae7f00b854",
    ),
    (
        {"task": "mixing", "model": "mixing-oracle", "sizes": (0,), "planners": ("mcts",)},
        "9e2a47604f0a05bb",
    ),
]


@pytest.mark.parametrize(("kw", "sid"), IDS)
def test_the_settings_ids_are_those_of_the_flat_settings(kw: dict[str, Any], sid: str) -> None:
    s = ReproduceSettings(**kw)
    assert s.identity_hash() == sid
    assert ReproduceSettings.from_dict(json.loads(json.dumps(s.to_dict()))) == s


def test_a_pouring_document_holds_the_mixing_fields_as_the_flat_settings_wrote_them() -> None:
    doc = ReproduceSettings().to_dict()
    assert (
        doc["tolerance_y"] == 0.25 and doc["inflation_signs"] is None and doc["plant"] == "table1"
    )
    with pytest.raises(ValueError, match="tolerance_y is a setting of the mixing task"):
        ReproduceSettings.from_dict({**doc, "tolerance_y": 0.5})


def test_the_parts_are_the_settings_by_name() -> None:
    s = ReproduceSettings(task="mixing", inflation_signs=(1, 0), tolerance=3.0, c_uct=2.0, trials=4)
    assert isinstance(s.run, RunSettings) and isinstance(s.planner, PlannerParameters)
    assert isinstance(s.task_settings, MixingSettings) and s.tolerance == 3.0
    assert ReproduceSettings(s.run, s.planner, s.task_settings) == s
    assert (
        s.replace(trials=5).trials == 5 and s.replace(trials=5).identity_hash() == s.identity_hash()
    )
    with pytest.raises(TypeError, match="task_settings must be the settings of task 'mixing'"):
        ReproduceSettings(s.run, s.planner, PouringSettings())
    with pytest.raises(TypeError, match="unknown field 'colour'"):
        ReproduceSettings(colour="red")


def test_migrate_and_first_form_undo_each_other() -> None:
    old = {"c": 3.0, "seed": 1}  # a document of the first version
    now = migrate(old, "reproduce")
    assert now["tolerance"] == 3.0 and "c" not in now and now["plant"] == "table1"
    assert first_form(now, "reproduce") == old
    assert migrate({"c": 2.5, "success": True}, "record") == {"tolerance": 2.5, "success": True}
