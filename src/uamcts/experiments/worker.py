"""One episode of a reproduction, as a worker process runs it.

:func:`run_one` takes only plain data (the settings dict, the model document, the
episode's key and the plugin module names), so that any execution backend
(:mod:`uamcts.experiments.backend`) can ship it to another process; the settings' task
(:mod:`uamcts.study.tasks`) runs the episode. The seeds: ``docs/defaults.md``.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Any

from uamcts.environment import environment
from uamcts.experiments.settings import ReproduceSettings
from uamcts.plugins import load_plugins
from uamcts.study.tasks import get_task

__all__ = ["run_one"]


def run_one(
    settings_dict: dict[str, Any],
    model_doc: dict[str, Any],
    planner: str,
    size: int,
    trial: int,
    plugins: Sequence[str] = (),
) -> dict[str, Any]:
    """Run one episode and return its record (a JSON-serializable dict), which ends with
    the worker's :func:`~uamcts.environment.environment`. ``plugins``: the plugin modules
    to import first (those of the driver process)."""
    load_plugins(plugins)
    logging.getLogger("uamcts").setLevel(logging.ERROR)
    settings = ReproduceSettings.from_dict(settings_dict)
    episode = get_task(settings.task).study().episode(settings, model_doc, planner, size, trial)
    return {
        "settings_id": settings.identity_hash(),
        "planner": planner,
        "dataset_size": size,
        "trial": trial,
        **episode,
        "environment": environment(),
    }
