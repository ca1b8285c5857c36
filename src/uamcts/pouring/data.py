"""Pour data from the simulated plant: collection, the paper's datasets, CSV files.

Paper Sec. V-C: each data point is one pour, the current level ``x_k``, the action
``u_k = (alpha_k, d_k)`` and the next level ``x_{k+1}`` (the regression target). The 40
points are random pours; the 20-, 10- and 5-point sets are random subsets of the 40; a
separate set of 20 pours is the test set. Here the pours come from the simulated plant
(:mod:`uamcts.pouring.plant`): sequences of uniformly random grid actions, each from a full
bottle and an empty receiving container, until the container is nearly full or the bottle
cannot pour any more. Levels are *measured* levels (the camera's, with its noise): the level
measured after pour ``k`` is the ``x_k`` of pour ``k + 1``, as on the robot.

CSV files have the header ``level_before_pct,alpha_rad,duration_s,level_after_pct`` (units in
the names: % of the max-fill level, rad, s). :func:`load_csv` validates every cell and names
the file, the row and the column of the first bad one.
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uamcts._validation import check_int, check_real
from uamcts.pouring.plant import (
    PlantConfig,
    PouringPlant,
    SeedLike,
    default_alpha_grid,
    default_d_grid,
    make_rng,
)

__all__ = [
    "ALPHA_COLUMN",
    "CSV_COLUMNS",
    "CSV_LINE_END",
    "DURATION_COLUMN",
    "LEVEL_AFTER_COLUMN",
    "LEVEL_BEFORE_COLUMN",
    "DataFormatError",
    "PaperDatasets",
    "PourDataset",
    "collect_pours",
    "load_csv",
    "make_paper_datasets",
    "nested_datasets",
    "write_csv",
]

LEVEL_BEFORE_COLUMN = "level_before_pct"
ALPHA_COLUMN = "alpha_rad"
DURATION_COLUMN = "duration_s"
LEVEL_AFTER_COLUMN = "level_after_pct"
CSV_COLUMNS: tuple[str, str, str, str] = (
    LEVEL_BEFORE_COLUMN,
    ALPHA_COLUMN,
    DURATION_COLUMN,
    LEVEL_AFTER_COLUMN,
)
"""Header of a pour-data CSV file, in order."""

DEFAULT_LEVEL_RANGE = (0.0, 200.0)
DEFAULT_ALPHA_RANGE = (0.0, math.pi)
DEFAULT_D_RANGE = (0.0, 30.0)


class DataFormatError(ValueError):
    """A pour-data file is malformed; the message names the file, row and column."""


def _as_column(name: str, values: Iterable[float] | np.ndarray) -> np.ndarray:
    arr = np.array(values, dtype=np.float64)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be 1-d, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must contain only finite numbers")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class PourDataset:
    """Pours as columns: measured level before (``x``, %), tilt ``alpha`` (rad), hold
    duration ``d`` (s), measured level after (``x_next``, %). Arrays are read-only."""

    x: np.ndarray
    alpha: np.ndarray
    d: np.ndarray
    x_next: np.ndarray
    source: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        cols = {}
        for name in ("x", "alpha", "d", "x_next"):
            cols[name] = _as_column(name, getattr(self, name))
            object.__setattr__(self, name, cols[name])
        n = cols["x"].size
        for name, col in cols.items():
            if col.size != n:
                raise ValueError(f"{name} must have length {n} (as x), got {col.size}")

    def __len__(self) -> int:
        return int(self.x.size)

    def features(self) -> np.ndarray:
        """GP inputs, shape ``(n, 3)``, columns ``(x, alpha, d)``."""
        return np.column_stack([self.x, self.alpha, self.d])

    def targets(self) -> np.ndarray:
        """GP targets ``x_next``, shape ``(n,)``."""
        return np.array(self.x_next)

    def rows(self) -> np.ndarray:
        """All four columns, shape ``(n, 4)``, in :data:`CSV_COLUMNS` order."""
        return np.column_stack([self.x, self.alpha, self.d, self.x_next])

    def subset(self, indices: Sequence[int] | np.ndarray) -> PourDataset:
        """The pours at ``indices`` (in that order)."""
        idx = np.asarray(indices, dtype=np.intp)
        return PourDataset(self.x[idx], self.alpha[idx], self.d[idx], self.x_next[idx], self.source)

    @classmethod
    def from_rows(
        cls, rows: np.ndarray | Sequence[Sequence[float]], source: str = ""
    ) -> PourDataset:
        """From rows ``(x, alpha, d, x_next)``."""
        arr = np.asarray(rows, dtype=np.float64).reshape(-1, 4)
        return cls(arr[:, 0], arr[:, 1], arr[:, 2], arr[:, 3], source)


def collect_pours(
    plant: PouringPlant,
    n: int,
    rng: SeedLike,
    *,
    alpha_grid: Sequence[float] | np.ndarray | None = None,
    d_grid: Sequence[float] | np.ndarray | None = None,
    nearly_full_pct: float = 90.0,
    max_pours_per_sequence: int = 100,
    continuous: bool = False,
) -> PourDataset:
    """``n`` random pours from ``plant``.

    Sequences of uniformly random grid actions, each from a reset plant (full bottle, empty
    container); a sequence ends when the measured level reaches ``nearly_full_pct`` or the
    bottle can no longer pour at the largest grid tilt (``plant.can_pour``), and the last
    sequence is cut at ``n`` pours. ``rng`` draws the actions; the plant's own generator draws
    its noise (reset without re-seeding, so the plant's stream continues). ``continuous``:
    actions uniform over the plant's limits (``alpha_range`` x ``d_range``) instead of the
    grid, which must then not be given.
    """
    n = check_int("n", n, low=1)
    nearly_full_pct = check_real("nearly_full_pct", nearly_full_pct, low=0.0, high=200.0)
    max_pours_per_sequence = check_int("max_pours_per_sequence", max_pours_per_sequence, low=1)
    gen = make_rng(rng)
    if not isinstance(continuous, bool):
        raise TypeError(f"continuous must be True or False, got {continuous!r}")
    if continuous and (alpha_grid is not None or d_grid is not None):
        raise ValueError(
            "continuous pours draw from the plant's limits: give no alpha_grid, d_grid"
        )
    a_grid = default_alpha_grid() if alpha_grid is None else np.asarray(alpha_grid, dtype=float)
    d_grid_ = default_d_grid() if d_grid is None else np.asarray(d_grid, dtype=float)
    if a_grid.ndim != 1 or a_grid.size == 0 or d_grid_.ndim != 1 or d_grid_.size == 0:
        raise ValueError("alpha_grid and d_grid must be non-empty 1-d sequences")
    for a in a_grid:
        plant.check_action(float(a), float(d_grid_[0]))
    for d in d_grid_:
        plant.check_action(float(a_grid[0]), float(d))
    alpha_top = plant.alpha_range[1] if continuous else float(np.max(a_grid))
    rows: list[tuple[float, float, float, float]] = []
    while len(rows) < n:
        x = plant.reset()
        if not plant.can_pour(alpha_top):
            raise ValueError(
                f"alpha_grid: a full bottle does not pour at the largest tilt {alpha_top:g} rad"
            )
        for _ in range(max_pours_per_sequence):
            if continuous:
                alpha = float(gen.uniform(*plant.alpha_range))
                d = float(gen.uniform(*plant.d_range))
            else:
                alpha = float(a_grid[gen.integers(a_grid.size)])
                d = float(d_grid_[gen.integers(d_grid_.size)])
            x_next = plant.pour(alpha, d).measured_level_pct
            rows.append((x, alpha, d, x_next))
            x = x_next
            if len(rows) >= n or x >= nearly_full_pct or not plant.can_pour(alpha_top):
                break
    return PourDataset.from_rows(rows, source="plant")


@dataclass(frozen=True)
class PaperDatasets:
    """The paper's datasets (Sec. V-C): ``train[40]`` random pours, ``train[20]``,
    ``train[10]``, ``train[5]`` nested random subsets of it (5 in 10 in 20 in 40), and an
    independent ``test`` set. ``train_indices[n]`` are the rows of ``train[max]`` kept in
    ``train[n]``."""

    train: dict[int, PourDataset]
    test: PourDataset
    train_indices: dict[int, np.ndarray]
    seed: int


def make_paper_datasets(
    seed: int,
    plant_config: PlantConfig | None = None,
    *,
    sizes: Sequence[int] = (40, 20, 10, 5),
    n_test: int = 20,
    nearly_full_pct: float = 90.0,
) -> PaperDatasets:
    """Make the training sets (``sizes``, the largest collected, the others nested random
    subsets of it) and a separate test set of ``n_test`` pours, all from ``seed``.

    ``seed`` is split (:class:`numpy.random.SeedSequence`) into independent streams for the
    training plant, the training actions, the test plant, the test actions and the subsets,
    so the test set does not depend on the training size.
    """
    cfg = PlantConfig() if plant_config is None else plant_config

    def collect(n: int, plant_seed: np.random.SeedSequence, action_seed: Any) -> PourDataset:
        plant = PouringPlant(cfg, seed=plant_seed)
        return collect_pours(plant, n, action_seed, nearly_full_pct=nearly_full_pct)

    train, test, indices = nested_datasets(seed, sizes, n_test, collect)
    return PaperDatasets(train=train, test=test, train_indices=indices, seed=seed)


def nested_datasets(
    seed: int,
    sizes: Sequence[int],
    n_test: int,
    collect: Callable[[int, np.random.SeedSequence, np.random.SeedSequence], Any],
) -> tuple[dict[int, Any], Any, dict[int, np.ndarray]]:
    """The paper's data design for any task: ``collect(n, plant_seed, action_seed)``
    makes a data set of ``n`` pours (with a ``subset(indices)`` method); the largest of
    ``sizes`` is collected and the others are nested random subsets of it, and ``n_test``
    pours are collected apart. ``seed`` is split into independent streams for the
    training plant, the training actions, the test plant, the test actions and the
    subsets, so the test set does not depend on the training size. Returns ``(train,
    test, train_indices)``."""
    seed = check_int("seed", seed, low=0)
    n_test = check_int("n_test", n_test, low=1)
    size_list = sorted({check_int("sizes[i]", s, low=1) for s in sizes}, reverse=True)
    if not size_list:
        raise ValueError("sizes must hold at least one dataset size")
    train_plant, train_act, test_plant, test_act, subset = np.random.SeedSequence(seed).spawn(5)
    full = collect(size_list[0], train_plant, train_act)
    test = collect(n_test, test_plant, test_act)
    order = np.random.default_rng(subset).permutation(size_list[0])
    train: dict[int, Any] = {}
    indices: dict[int, np.ndarray] = {}
    for size in size_list:
        idx = np.sort(order[:size])
        idx.setflags(write=False)
        indices[size] = idx
        train[size] = full.subset(idx)
    return train, test, indices


#: The line ending of every CSV file the package writes (the csv module's, RFC 4180's).
CSV_LINE_END = "\r\n"


def write_csv(dataset: PourDataset, path: str | os.PathLike[str]) -> Path:
    """Write ``dataset`` to ``path`` with the header :data:`CSV_COLUMNS`; returns the path.
    Lines end with :data:`CSV_LINE_END`."""
    p = Path(path)
    with p.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh, lineterminator=CSV_LINE_END)
        writer.writerow(CSV_COLUMNS)
        for row in dataset.rows():
            writer.writerow([f"{v:.6f}" for v in row])
    return p


def load_csv(
    path: str | os.PathLike[str],
    *,
    level_range: tuple[float, float] = DEFAULT_LEVEL_RANGE,
    alpha_range: tuple[float, float] = DEFAULT_ALPHA_RANGE,
    d_range: tuple[float, float] = DEFAULT_D_RANGE,
) -> PourDataset:
    """Read a pour-data CSV file written by :func:`write_csv` (or by hand).

    The header must contain the four :data:`CSV_COLUMNS` (any order; other columns are
    ignored). Every value must be a finite number within its range (levels in
    ``level_range`` %, ``alpha_rad`` in ``alpha_range``, ``duration_s`` in ``d_range``).
    Blank lines are skipped; a UTF-8 byte-order mark and either line ending are fine. Anything
    else (text that is not UTF-8 too) raises :class:`DataFormatError` with a message
    ``"<file>, row <r> (line <l>), column '<name>': <problem>"``; rows count data rows from 1.
    """
    p = Path(path)
    ranges = {
        LEVEL_BEFORE_COLUMN: level_range,
        ALPHA_COLUMN: alpha_range,
        DURATION_COLUMN: d_range,
        LEVEL_AFTER_COLUMN: level_range,
    }
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise DataFormatError(f"{p}: cannot open the file ({exc})") from exc
    try:
        text = raw.decode("utf-8-sig")  # a byte-order mark, as spreadsheets write, is fine
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise DataFormatError(
            f"{p}, line {line}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset "
            f"{exc.start}); expected a CSV file with the header {', '.join(CSV_COLUMNS)}"
        ) from None
    with io.StringIO(text, newline="") as fh:
        reader = csv.reader(fh)
        try:
            header = next(reader)
        except StopIteration:
            raise DataFormatError(
                f"{p}: the file is empty; expected a header {CSV_COLUMNS}"
            ) from None
        except csv.Error as exc:
            raise DataFormatError(f"{p}, line 1: not valid CSV ({exc})") from exc
        names = [h.strip() for h in header]
        missing = [c for c in CSV_COLUMNS if c not in names]
        if missing:
            raise DataFormatError(
                f"{p}, line 1 (header): missing column(s) {', '.join(repr(m) for m in missing)}; "
                f"got {names}"
            )
        dup = [c for c in CSV_COLUMNS if names.count(c) > 1]
        if dup:
            raise DataFormatError(f"{p}, line 1 (header): duplicate column {dup[0]!r}")
        where = {c: names.index(c) for c in CSV_COLUMNS}
        rows: list[list[float]] = []
        row_no = 0
        try:
            for record in reader:
                if not record or all(not cell.strip() for cell in record):
                    continue
                row_no += 1
                line = reader.line_num
                if len(record) != len(names):
                    raise DataFormatError(
                        f"{p}, row {row_no} (line {line}): expected {len(names)} fields, "
                        f"got {len(record)}"
                    )
                values = []
                for col in CSV_COLUMNS:
                    cell = record[where[col]].strip()
                    prefix = f"{p}, row {row_no} (line {line}), column {col!r}"
                    if not cell:
                        raise DataFormatError(f"{prefix}: empty value")
                    try:
                        v = float(cell)
                    except ValueError:
                        raise DataFormatError(f"{prefix}: {cell!r} is not a number") from None
                    if not math.isfinite(v):
                        raise DataFormatError(f"{prefix}: {cell!r} is not a finite number")
                    lo, hi = ranges[col]
                    if not lo <= v <= hi:
                        raise DataFormatError(f"{prefix}: {v:g} is outside [{lo:g}, {hi:g}]")
                    values.append(v)
                rows.append(values)
        except csv.Error as exc:
            raise DataFormatError(f"{p}, line {reader.line_num}: not valid CSV ({exc})") from exc
    if not rows:
        raise DataFormatError(f"{p}: no data rows after the header")
    return PourDataset.from_rows(rows, source=str(p))
