"""The planner node's model and decision function (no ROS needed).

:func:`load_model` reads the model that ``PlannerSettings.model_file`` names (cached per file
and modification time); :func:`make_plan_fn` builds, for one episode and target, the pouring
task on the limited action grid and the planner, and returns ``level -> PlanOutcome``. The
``ros-episode --local`` command uses the same functions, so a local episode plans exactly as
the planner node would.
"""

from __future__ import annotations

import logging
import os
from typing import Any

import numpy as np

from uamcts.engine.config import PlannerConfig
from uamcts.engine.planner import Planner, make_planner
from uamcts.pouring.problem import PouringProblem, PouringProblemConfig
from uamcts.ros.planner_core import PlanFn, PlanOutcome
from uamcts.ros.settings import PlannerSettings

__all__ = ["build_planner", "build_task", "load_model", "make_plan_fn"]

log = logging.getLogger(__name__)

_MODELS: dict[tuple[Any, ...], Any] = {}


def load_model(settings: PlannerSettings) -> Any:
    """The model of ``settings.model_file``: a saved model file of any registered model
    (:func:`uamcts.models.load_model`), the name of a registered model that needs no data
    (``"oracle"``, the noise-free plant, simulation only), or ``""`` (a GP fitted on
    ``train_size`` simulated pours of data seed ``data_seed``). Cached per file and
    modification time."""
    from uamcts.models import fit_model, get_model_spec, model_names
    from uamcts.models import load_model as load_model_file

    source = settings.model_file.strip()
    if source in model_names() and get_model_spec(source).make is not None:
        key: tuple[Any, ...] = ("name", source)
    elif source:
        try:
            mtime = os.stat(source).st_mtime_ns
        except OSError as exc:
            raise ValueError(f"model_file {source!r} cannot be read: {exc}") from exc
        key = ("file", os.path.abspath(source), mtime)
    else:
        key = ("fit", settings.data_seed, settings.train_size)
    if key not in _MODELS:
        _MODELS.clear()
        if key[0] in ("name", "file"):
            model = load_model_file(source)
            if getattr(model, "n_outputs", 1) != 1:
                raise ValueError(
                    f"model_file {source!r} holds a model of {model.n_outputs} outputs (a "
                    "mixing model?): the ROS nodes plan the pouring task's one level only "
                    "(docs/ros.md, 'The mixing task')"
                )
            _MODELS[key] = model
        else:
            from uamcts.pouring.data import make_paper_datasets

            log.info(
                "no model_file: fitting a GP on %d simulated pours (data seed %d)",
                settings.train_size,
                settings.data_seed,
            )
            data = make_paper_datasets(
                settings.data_seed, sizes=(settings.train_size,), n_test=1
            ).train[settings.train_size]
            _MODELS[key] = fit_model("gp", data.features(), data.targets())
    return _MODELS[key]


def build_task(settings: PlannerSettings, x_ref: float, model: Any = None) -> PouringProblem:
    """The pouring task for target ``x_ref`` on the grid inside the configured limits."""
    return PouringProblem(
        load_model(settings) if model is None else model,
        PouringProblemConfig.from_settings(settings, x_ref),
    )


def build_planner(settings: PlannerSettings, task: PouringProblem, episode: int) -> Planner:
    """The configured planner on ``task``; its generator is seeded by ``(seed, episode)``."""
    return make_planner(
        settings.planner,
        task,
        rng=np.random.default_rng(np.random.SeedSequence([settings.seed, episode])),
        **PlannerConfig.params_of(settings),
    )


def make_plan_fn(settings: PlannerSettings, x_ref: float, episode: int) -> PlanFn:
    """``level -> PlanOutcome`` for one episode and target (the planner node's factory)."""
    task = build_task(settings, x_ref)
    planner = build_planner(settings, task, episode)

    def plan(level: float) -> PlanOutcome:
        action, info = planner.plan(np.array([level]))
        pred, mde = task.predict(np.array([[level]]), action[None, :])
        return PlanOutcome(
            alpha=float(action[0]),
            d=float(action[1]),
            predicted_level=float(pred[0]),
            mde=float(mde[0]),
            iterations=int(info.iterations),
            elapsed_s=float(info.elapsed_s),
        )

    return plan
