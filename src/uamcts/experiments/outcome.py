"""What a reproduction run returns: :class:`ReproductionOutcome`.

Kept apart from the run (:mod:`uamcts.experiments.reproduce`) so that the report and the
summary writers can take it without importing the run. The files of an output folder:
``docs/results.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from uamcts.experiments.settings import ReproduceSettings

__all__ = ["ReproductionOutcome"]


@dataclass
class ReproductionOutcome:
    """What ``run_reproduction`` returns.

    ``records`` are the folder's episode records of this run's trials, each
    (planner, dataset size, trial) once (:func:`~uamcts.experiments.stats.counted_episodes`);
    ``table2`` summarises them; ``beyond`` counts the recorded episodes of later trials
    (of an earlier run with more trials), which they leave out. ``table1`` holds the rows
    of the task's Table I (``StudyTask.table1``).
    """

    out: Path
    settings: ReproduceSettings
    table1: list[Any]
    table2: list[dict[str, Any]]
    ran: int
    skipped: int
    interrupted: bool = False
    jobs: int = 1
    messages: list[str] = field(default_factory=list)
    records: list[dict[str, Any]] = field(default_factory=list)
    beyond: int = 0
    workers: str = ""
    """What ran the episodes at once, in words (``"2 worker processes"``, ``"4 Ray tasks at
    a time on a local Ray on this machine's 4 cores"``)."""
