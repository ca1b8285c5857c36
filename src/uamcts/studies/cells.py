"""A study's runs: one reproduction per labelled cell of settings, each in its folder."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from uamcts.experiments.backend import Backend
from uamcts.experiments.reproduce import ReproduceSettings, run_reproduction

__all__ = ["run_cells"]


def run_cells(
    cells: Sequence[tuple[str, ReproduceSettings, Path]],
    *,
    say: Callable[[str], None],
    jobs: int = 1,
    backend: Backend | None = None,
    plugins: Sequence[str] = (),
    progress: bool = True,
    report: bool = True,
) -> None:
    """Run (or resume) each cell ``(label, settings, folder)`` in turn; an interrupted
    cell raises :class:`KeyboardInterrupt` once it has kept what it finished."""
    for i, (label, settings, folder) in enumerate(cells):
        say(f"[{i + 1}/{len(cells)}] {label}")
        outcome: Any = run_reproduction(
            settings,
            folder,
            jobs=jobs,
            backend=backend,
            plugins=plugins,
            progress=progress,
            report=report,
            on_message=say,
        )
        if outcome.interrupted:
            raise KeyboardInterrupt
