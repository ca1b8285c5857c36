"""Plugin modules: code outside the package that registers planners, models or tasks.

A plugin is an importable module that calls :func:`uamcts.register_planner` (or
:func:`uamcts.models.register_model`) at import. The command line loads the modules
named by ``--plugin MODULE`` and by the environment variable ``UAMCTS_PLUGINS``
(comma-separated), before it builds its option lists; experiment workers load the
same modules before they run an episode. An installed distribution can name its
plugin modules in the entry-point group ``uamcts.plugins`` (:data:`ENTRY_POINTS`);
every process that loads plugins imports those first (a ``module:function`` entry
point is called after the import). See ``docs/architecture.md``.
"""

from __future__ import annotations

import functools
import importlib
import importlib.metadata
import json
import os
from collections.abc import Iterable
from pathlib import Path

__all__ = [
    "ENTRY_POINTS",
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

#: The entry-point group of the plugin modules of installed distributions.
ENTRY_POINTS = "uamcts.plugins"

_LOADED: list[str] = []


def _import(name: str, where: str = "") -> None:
    try:
        importlib.import_module(name)
    except ImportError as exc:
        raise ValueError(
            f"plugin module {name!r}{where} cannot be imported ({exc}); is it on PYTHONPATH?"
        ) from exc


def plugin_modules(extra: Iterable[str] = ()) -> tuple[str, ...]:
    """The plugin modules of ``UAMCTS_PLUGINS`` followed by ``extra``, each once."""
    names = [n.strip() for n in os.environ.get(ENV_VAR, "").split(",")]
    names += [n.strip() for n in extra]
    out: list[str] = []
    for n in names:
        if n and n not in out:
            out.append(n)
    return tuple(out)


@functools.cache
def _load_entry_points() -> None:
    for ep in importlib.metadata.entry_points(group=ENTRY_POINTS):
        _import(ep.module, f" (entry point {ep.name!r} of {ENTRY_POINTS!r})")
        if ep.attr:
            ep.load()()
        _LOADED.append(ep.module)


def load_plugins(extra: Iterable[str] = ()) -> tuple[str, ...]:
    """Import the plugin modules of the installed distributions' entry points, then every
    plugin module of :func:`plugin_modules`, each once per process, and return the names
    of the latter (the entry points' are found again by every process). A module that
    cannot be imported raises :class:`ValueError` naming it and the reason."""
    _load_entry_points()
    names = plugin_modules(extra)
    for name in names:
        if name not in _LOADED:
            _import(name)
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
