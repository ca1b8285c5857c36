"""One episode of a reproduction, as a worker process runs it.

:func:`run_one` takes only plain data (the settings dict, the model document, the
episode's key and the plugin module names), so that any execution backend
(:mod:`uamcts.experiments.backend`) can ship it to another process; the fitted models
and the oracle are built once per process. The seeds: ``docs/defaults.md``.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from uamcts.engine.config import PlannerConfig
from uamcts.engine.planner import make_planner
from uamcts.experiments.episode import run_episode
from uamcts.experiments.settings import (
    ReproduceSettings,
    planner_seed,
    trial_plant_seed,
    trial_x_ref,
)
from uamcts.models import get_model_spec, load_model, model_from_dict
from uamcts.plugins import load_plugins
from uamcts.pouring.knob import KnobMDE
from uamcts.pouring.oracle import NominalPlantModel
from uamcts.pouring.plant import PouringPlant
from uamcts.pouring.plants import plant_config
from uamcts.pouring.task import PouringTask, PouringTaskConfig

__all__ = ["knob_seed", "run_one"]

_MODEL_CACHE: dict[tuple[Any, ...], Any] = {}


def _truth(plant: str) -> NominalPlantModel:
    key = ("truth", plant)
    if key not in _MODEL_CACHE:
        _MODEL_CACHE[key] = NominalPlantModel(plant_config(plant))
    truth: NominalPlantModel = _MODEL_CACHE[key]
    return truth


def knob_seed(data_seed: int, size: int) -> int:
    """The noise-field seed of the MDE-quality knob for the ``size``-point model: fixed
    per model, so the knob's MDE is a function of the transition, the same in every
    trial and for every ``rho``."""
    return int(np.random.SeedSequence([data_seed, size, 4]).generate_state(1)[0])


def _model(settings: ReproduceSettings, doc: dict[str, Any], size: int) -> Any:
    """The episode's model, built once per process: the registered model itself if it
    needs no data (the oracle, of the settings' plant), else the fitted model of the
    document ``doc``, its MDE replaced by the knob's if ``settings.mde_rho`` is set."""
    name, plant = settings.model, settings.plant
    if get_model_spec(name).make is not None:
        key: tuple[Any, ...] = (name, plant)
        if key not in _MODEL_CACHE:
            _MODEL_CACHE[key] = load_model(name, plant_config=plant_config(plant))
        return _MODEL_CACHE[key]
    key = (str(doc.get("sha256")),)
    if key not in _MODEL_CACHE:
        _MODEL_CACHE[key] = model_from_dict(doc, "<reproduction model>")
    if settings.mde_rho is None:
        return _MODEL_CACHE[key]
    knob_key = (*key, plant, settings.mde_rho, settings.data_seed, size)
    if knob_key not in _MODEL_CACHE:
        _MODEL_CACHE[knob_key] = KnobMDE(
            _MODEL_CACHE[key],
            settings.mde_rho,
            seed=knob_seed(settings.data_seed, size),
            truth=_truth(plant),
        )
    return _MODEL_CACHE[knob_key]


def _task_config(settings: ReproduceSettings, x_ref: float) -> PouringTaskConfig:
    """The episode's task; continuous actions span the limits of the settings' plant."""
    cfg = PouringTaskConfig.from_settings(settings, x_ref)
    if cfg.actions != "continuous":
        return cfg
    pc = plant_config(settings.plant)
    return replace(cfg, alpha_box=(pc.alpha_min, pc.alpha_max), d_box=(pc.d_min, pc.d_max))


def _make_measure(settings: ReproduceSettings, seed: np.random.SeedSequence) -> Any:
    if settings.measure == "direct":
        return None
    from uamcts.pouring.camera import camera_sensor  # optional: needs OpenCV

    return camera_sensor(np.random.default_rng(seed))


def run_one(
    settings_dict: dict[str, Any],
    model_doc: dict[str, Any],
    planner: str,
    size: int,
    trial: int,
    plugins: Sequence[str] = (),
) -> dict[str, Any]:
    """Run one episode and return its record (a JSON-serializable dict). ``plugins``:
    the plugin modules to import first (those of the driver process)."""
    load_plugins(plugins)
    logging.getLogger("uamcts").setLevel(logging.ERROR)
    settings = ReproduceSettings.from_dict(settings_dict)
    model = _model(settings, model_doc, size)
    x_ref = trial_x_ref(settings, trial)
    task = PouringTask(model, _task_config(settings, x_ref))
    p = make_planner(
        planner,
        task,
        rng=np.random.default_rng(planner_seed(settings, trial, size, planner)),
        **PlannerConfig.params_of(settings),
    )
    plant_seed, camera_seed = trial_plant_seed(settings, trial).spawn(2)
    t0 = time.perf_counter()
    result = run_episode(
        p,
        task,
        PouringPlant(plant_config(settings.plant)),
        max_actions=settings.max_actions,
        plant_seed=np.random.default_rng(plant_seed),
        measure=_make_measure(settings, camera_seed),
    )
    record = {
        "settings_id": settings.identity_hash(),
        "planner": planner,
        "dataset_size": size,
        "trial": trial,
        "wall_s": time.perf_counter() - t0,
    }
    record.update(result.to_dict())
    return record
