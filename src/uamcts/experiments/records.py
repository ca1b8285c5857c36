"""What an episode record of ``results.jsonl`` must hold, checked when it is read.

A record is what the worker writes (:func:`uamcts.experiments.worker.run_one`): the
episode's key (``settings_id``, ``planner``, ``dataset_size``, ``trial``), the study's
``wall_s`` and the ``to_dict()`` of the task's episode result (the dataclass named by
``TaskSpec.record``: :class:`~uamcts.pouring.episode.EpisodeResult` for pouring,
:class:`~uamcts.mixing.episode.MixingEpisodeResult` for mixing), whose ``steps`` are
its step dataclass's. :func:`record_problem` compares a record with those fields and
types; the results store (:mod:`uamcts.experiments.store`) calls it on every line it
reads, so a hand-edited or foreign record is refused with its line number instead of
being counted. Fields a record has beyond these are allowed. ``docs/folders.md``.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import typing
from collections.abc import Mapping
from typing import Any

from uamcts.study.tasks import get_task, task_names

__all__ = ["COMMON_FIELDS", "episode_key", "record_fields", "record_problem"]

#: The fields of every task's records, in the order a message lists missing ones:
#: the worker's key, then what ``StudyTask.episode`` guarantees.
COMMON_FIELDS: dict[str, type] = {
    "settings_id": str,
    "planner": str,
    "dataset_size": int,
    "trial": int,
    "success": bool,
    "success_measured": bool,
    "n_actions": int,
    "hit_action_limit": bool,
    "steps": list,
}
#: Fields a record may lack (the study adds ``wall_s``; the worker adds ``environment``,
#: which records from before it lack; a plugin task need not).
_OPTIONAL: dict[str, type] = {"wall_s": float, "environment": dict}
#: The smallest value of the integer fields that have one (size 0: a model that needs
#: no data, run once).
_LOW = {"dataset_size": 0, "trial": 0, "n_actions": 0, "step": 0, "iterations": 0}

_WHAT = {
    bool: "true or false",
    int: "an integer",
    float: "a number",
    str: "a string",
    dict: "a JSON object",
}


def episode_key(rec: Mapping[str, Any]) -> tuple[str, int, int]:
    """The episode a record holds: ``(planner, dataset_size, trial)``."""
    return (rec["planner"], int(rec["dataset_size"]), int(rec["trial"]))


def _field_types(cls: type) -> tuple[dict[str, type], dict[str, type]]:
    """The scalar fields of a record dataclass, and of its step dataclass (from the
    ``steps: tuple[Step, ...]`` annotation; empty without one)."""
    hints = typing.get_type_hints(cls)
    top: dict[str, type] = {}
    steps: dict[str, type] = {}
    for f in dataclasses.fields(cls):
        hint = hints[f.name]
        if f.name == "steps":
            args = typing.get_args(hint)
            if args and dataclasses.is_dataclass(args[0]):
                steps = _field_types(typing.cast(type, args[0]))[0]
            top["steps"] = list
        elif hint in (bool, int, float, str):
            top[f.name] = hint
    return top, steps


@functools.cache
def record_fields(task: str | None) -> tuple[dict[str, type], dict[str, type]]:
    """The fields (name -> type) a record of ``task`` must have, and those of each of its
    steps. ``None`` or a task without ``TaskSpec.record``: the common fields only."""
    top = dict(COMMON_FIELDS)
    steps: dict[str, type] = {}
    spec = get_task(task) if task in task_names() else None
    if spec is not None and spec.record:
        module, attr = spec.record.split(":")
        own, steps = _field_types(getattr(importlib.import_module(module), attr))
        top.update(own)
    return top, steps


def _value_problem(name: str, value: Any, kind: type) -> str | None:
    """Why ``value`` is not what the writer writes for a field of type ``kind``."""
    if kind is list:
        return None if isinstance(value, list) else f"{name} must be a list, got {value!r}"
    if kind is bool or kind is str or kind is dict:
        ok = isinstance(value, kind)
    else:  # a JSON number: an int is a float too, true and false are neither
        ok = isinstance(value, (int, float) if kind is float else int)
        ok = ok and not isinstance(value, bool)
    if not ok:
        return f"{name} must be {_WHAT[kind]}, got {value!r}"
    low = _LOW.get(name.rsplit(".", 1)[-1])
    if kind is int and low is not None and value < low:
        return f"{name} must be an integer >= {low}, got {value!r}"
    return None


def record_problem(rec: Any, task: str | None = None) -> str | None:
    """What is wrong with episode record ``rec`` of ``task`` (see the module
    docstring), or ``None`` for a record as the writer writes it."""
    if not isinstance(rec, dict):
        return f"not a JSON object (a {type(rec).__name__})"
    top, step_fields = record_fields(task)
    missing = [k for k in top if k not in rec]
    if missing:
        return f"lacks {', '.join(missing)}: not a record of uamcts reproduce"
    for name, kind in {**top, **{k: v for k, v in _OPTIONAL.items() if k in rec}}.items():
        problem = _value_problem(name, rec[name], kind)
        if problem:
            return problem
    steps = rec["steps"]
    if rec["n_actions"] != len(steps):
        return f"n_actions is {rec['n_actions']} but the record has {len(steps)} steps"
    for i, step in enumerate(steps):
        where = f"steps[{i}]"
        if not isinstance(step, dict):
            return f"{where} must be a JSON object, got {step!r}"
        gone = [k for k in step_fields if k not in step]
        if gone:
            return f"{where} lacks {', '.join(gone)}"
        for name, kind in step_fields.items():
            problem = _value_problem(f"{where}.{name}", step[name], kind)
            if problem:
                return problem
    return None
