"""Plugin modules: code outside the package that registers planners, models or tasks.

A plugin is an importable module that calls :func:`uamcts.register_planner` (or
:func:`uamcts.models.register_model`) at import. The command line loads the modules
named by ``--plugin MODULE`` and by the environment variable ``UAMCTS_PLUGINS``
(comma-separated), before it builds its option lists; experiment workers load the
same modules before they run an episode. See ``docs/architecture.md``.
"""

from __future__ import annotations

import importlib
import json
import os
from collections.abc import Iterable
from pathlib import Path

__all__ = [
    "ENV_VAR",
    "PLUGINS_FILE",
    "load_plugins",
    "plugin_modules",
    "record_plugins",
    "recorded_plugins",
]

#: Environment variable with comma-separated plugin module names.
ENV_VAR = "UAMCTS_PLUGINS"

#: The file of an output folder that names the plugin modules its run loaded (only
#: written when there were any), so that a resume without them can say which to load.
PLUGINS_FILE = "plugins.json"

_LOADED: list[str] = []


def plugin_modules(extra: Iterable[str] = ()) -> tuple[str, ...]:
    """The plugin modules of ``UAMCTS_PLUGINS`` followed by ``extra``, each once."""
    names = [n.strip() for n in os.environ.get(ENV_VAR, "").split(",")]
    names += [n.strip() for n in extra]
    out: list[str] = []
    for n in names:
        if n and n not in out:
            out.append(n)
    return tuple(out)


def load_plugins(extra: Iterable[str] = ()) -> tuple[str, ...]:
    """Import every plugin module of :func:`plugin_modules` (once per process) and
    return their names. A module that cannot be imported raises :class:`ValueError`
    naming it and the reason. The built-in tasks are registered first, so that a
    plugin's task comes after them."""
    names = plugin_modules(extra)
    if names:
        importlib.import_module("uamcts.builtin_tasks")
    for name in names:
        if name in _LOADED:
            continue
        try:
            importlib.import_module(name)
        except ImportError as exc:
            raise ValueError(
                f"plugin module {name!r} cannot be imported ({exc}); is it on PYTHONPATH?"
            ) from exc
        _LOADED.append(name)
    return names


def record_plugins(folder: str | Path, modules: Iterable[str]) -> None:
    """Write :data:`PLUGINS_FILE` into ``folder`` naming ``modules`` (nothing if none)."""
    names = list(dict.fromkeys(modules))
    if names:
        doc = {"plugins": names}
        (Path(folder) / PLUGINS_FILE).write_text(json.dumps(doc, indent=2) + "\n")


def recorded_plugins(folder: str | Path) -> tuple[str, ...]:
    """The plugin modules :func:`record_plugins` wrote into ``folder`` (none if it did
    not, or the file is unreadable)."""
    try:
        doc = json.loads((Path(folder) / PLUGINS_FILE).read_text())
    except (OSError, ValueError):
        return ()
    names = doc.get("plugins") if isinstance(doc, dict) else None
    if not isinstance(names, list):
        return ()
    return tuple(n for n in names if isinstance(n, str) and n)
