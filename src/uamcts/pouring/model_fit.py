"""Table I: the GP models of the pouring data and their test MSE (Sec. V-C).

The data sets and their seeds: ``docs/defaults.md``; the numbers: ``docs/results.md``.
"""

from __future__ import annotations

import hashlib
import logging
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uamcts.models import fit_model, get_model_spec
from uamcts.models.gp import GPModel
from uamcts.pouring.data import (
    PaperDatasets,
    PourDataset,
    load_csv,
    make_paper_datasets,
    write_csv,
)
from uamcts.pouring.paper import DATASET_SIZES, TABLE1_MSE
from uamcts.pouring.plant import PlantConfig

__all__ = [
    "ModelRow",
    "UserDatasets",
    "copy_datasets",
    "data_digest",
    "data_sizes",
    "fit_models",
    "fit_paper_models",
    "format_table1",
    "load_datasets",
    "load_user_datasets",
    "save_datasets",
    "table1",
    "table1_over_seeds",
]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ModelRow:
    """One column of Table I."""

    dataset_size: int
    mse: float
    paper_mse: float | None
    n_test: int
    fit_warnings: tuple[str, ...] = field(default=())

    def to_dict(self) -> dict[str, Any]:
        return {
            "dataset_size": self.dataset_size,
            "mse": self.mse,
            "paper_mse": self.paper_mse,
            "n_test": self.n_test,
            "fit_warnings": list(self.fit_warnings),
        }


def fit_models(
    train: Mapping[int, PourDataset],
    gp_params: Mapping[str, Any] | None = None,
    *,
    model: str = "gp",
) -> dict[int, Any]:
    """Fit one model per training set (features ``(x, alpha, d)``, target ``x_{k+1}``):
    the registered model ``model`` (:func:`uamcts.models.fit_model`, seed 0), or a GP
    with the settings ``gp_params``."""
    if gp_params:
        if model != "gp":
            raise ValueError(f"gp_params are settings of the GP, not of model {model!r}")
        return {s: GPModel(**gp_params).fit(ds.features(), ds.targets()) for s, ds in train.items()}
    if get_model_spec(model).fit is None:
        raise ValueError(f"model {model!r} is not fitted from data")
    return {s: fit_model(model, ds.features(), ds.targets()) for s, ds in train.items()}


def fit_paper_models(
    data_seed: int,
    sizes: Sequence[int],
    model: str = "gp",
    plant_config: PlantConfig | None = None,
) -> tuple[PaperDatasets, dict[int, Any]]:
    """The paper's data sets of ``data_seed`` on the plant ``plant_config`` (default the
    default plant) and a model fitted on each of ``sizes``: the models of the
    reproduction and of the benchmark. The data sets are drawn for every paper size, so
    that the nested subsets are the same whichever sizes are fitted; any other size up to
    the largest paper size is a nested subset of the same pours."""
    top = max(DATASET_SIZES)
    wrong = [s for s in sizes if not 1 <= s <= top]
    if wrong:
        raise ValueError(f"sizes must be in [1, {top}] (the built-in data's pours), got {wrong[0]}")
    drawn = tuple(sorted(set(DATASET_SIZES) | set(sizes)))
    data = make_paper_datasets(data_seed, plant_config, sizes=drawn)
    return data, fit_models({s: data.train[s] for s in sizes}, model=model)


def table1(models: Mapping[int, Any], test: PourDataset) -> list[ModelRow]:
    """Test MSE of each model, in (% level)^2, beside the paper's."""
    rows = []
    X, y = test.features(), test.targets()
    for size in sorted(models, reverse=True):
        mean, _ = models[size].predict_mean_var(X)
        rows.append(
            ModelRow(
                dataset_size=size,
                mse=float(np.mean((mean - y) ** 2)),
                paper_mse=TABLE1_MSE.get(size),
                n_test=len(test),
                fit_warnings=tuple(getattr(models[size], "fit_warnings_", ())),
            )
        )
    return rows


def table1_over_seeds(
    seeds: Sequence[int],
    plant_config: PlantConfig | None = None,
    gp_params: Mapping[str, Any] | None = None,
    sizes: Sequence[int] = DATASET_SIZES,
    progress: Callable[[int, int], None] | None = None,
) -> dict[int, np.ndarray]:
    """Test MSE per size for each data seed: how much Table I depends on which pours
    happened to be collected. ``progress(done, total)`` is called after each seed."""
    out: dict[int, list[float]] = {s: [] for s in sizes}
    seeds = list(seeds)
    for i, seed in enumerate(seeds):
        data = make_paper_datasets(seed, plant_config, sizes=sizes)
        for row in table1(fit_models(data.train, gp_params), data.test):
            out[row.dataset_size].append(row.mse)
        if progress is not None:
            progress(i + 1, len(seeds))
    return {s: np.asarray(v) for s, v in out.items()}


def format_table1(rows: Sequence[ModelRow], spread: Mapping[int, np.ndarray] | None = None) -> str:
    """Plain-text Table I beside the paper's."""
    sizes = [r.dataset_size for r in rows]
    head = f"{'dataset size':<22}" + "".join(f"{s:>10d}" for s in sizes)
    lines = [head, "-" * len(head)]
    lines.append(
        f"{'paper MSE':<22}"
        + "".join(
            f"{r.paper_mse:>10.1f}" if r.paper_mse is not None else f"{'-':>10}" for r in rows
        )
    )
    lines.append(f"{'uamcts MSE':<22}" + "".join(f"{r.mse:>10.1f}" for r in rows))
    if spread:
        n = len(next(iter(spread.values())))
        lines.append(
            f"{f'median over {n} seeds':<22}"
            + "".join(f"{np.median(spread[s]):>10.1f}" for s in sizes)
        )
        lines.append(
            f"{'interquartile range':<22}"
            + "".join(
                f"{np.percentile(spread[s], 25):.0f}-{np.percentile(spread[s], 75):.0f}".rjust(10)
                for s in sizes
            )
        )
    return "\n".join(lines)


def save_datasets(data: PaperDatasets | UserDatasets, folder: str | Path) -> list[Path]:
    """Write ``train_<n>.csv`` for each size and ``test.csv``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = [write_csv(ds, folder / f"train_{n}.csv") for n, ds in sorted(data.train.items())]
    paths.append(write_csv(data.test, folder / "test.csv"))
    return paths


def load_datasets(
    folder: str | Path, sizes: Sequence[int] = DATASET_SIZES
) -> tuple[dict[int, PourDataset], PourDataset]:
    """Read ``train_<n>.csv`` and ``test.csv`` (for example pours of a real robot)."""
    folder = Path(folder)
    if not folder.exists():
        raise ValueError(f"data folder {folder} does not exist")
    if not folder.is_dir():
        raise ValueError(f"data folder {folder} is a file, not a folder")
    names = [f"train_{n}.csv" for n in sizes] + ["test.csv"]
    missing = [n for n in names if not (folder / n).is_file()]
    if missing:
        raise ValueError(
            f"data folder {folder} has no {', '.join(missing)} (it needs {', '.join(names)})"
        )
    train = {n: load_csv(folder / f"train_{n}.csv") for n in sizes}
    test_path = folder / "test.csv"
    return train, load_csv(test_path)


_TRAIN_FILE = re.compile(r"^train_([1-9][0-9]*)\.csv$")


@dataclass(frozen=True)
class UserDatasets:
    """The user's pours read from a folder (``train_<n>.csv``, ``test.csv``):
    ``train[n]`` holds the ``n`` pours of ``train_<n>.csv``, ``digest`` is
    :func:`data_digest` of the files read."""

    train: dict[int, PourDataset]
    test: PourDataset
    folder: Path
    digest: str


def data_sizes(folder: str | Path) -> tuple[int, ...]:
    """The sizes ``n`` of the ``train_<n>.csv`` files in ``folder``, largest first."""
    found = (_TRAIN_FILE.match(p.name) for p in Path(folder).iterdir() if p.is_file())
    return tuple(sorted((int(m.group(1)) for m in found if m), reverse=True))


def _data_files(sizes: Sequence[int]) -> list[str]:
    return sorted([f"train_{n}.csv" for n in sizes] + ["test.csv"])


def data_digest(folder: str | Path, sizes: Sequence[int]) -> str:
    """The SHA-256 of the listing ``"<sha256 of the file>  <name>\\n"`` of ``test.csv``
    and ``train_<n>.csv`` for each of ``sizes``, in name order (what ``sha256sum`` prints
    for them): any change to the bytes of a file read changes it."""
    folder = Path(folder)
    listing = "".join(
        f"{hashlib.sha256((folder / name).read_bytes()).hexdigest()}  {name}\n"
        for name in _data_files(sizes)
    )
    return hashlib.sha256(listing.encode()).hexdigest()


def load_user_datasets(
    folder: str | Path, sizes: Sequence[int] | None = None, *, what: str = "data folder"
) -> UserDatasets:
    """The user's pours of ``folder`` for ``sizes`` (default: every ``train_<n>.csv``
    there) and its ``test.csv``. A missing folder, a size without its file, a
    ``train_<n>.csv`` that does not hold ``n`` pours and a malformed file raise
    :class:`ValueError` naming ``what`` (for example the command-line flag) and the file."""
    folder = Path(folder)
    where = f"{what} {str(folder)!r}"
    if not folder.exists():
        raise ValueError(f"{where} does not exist")
    if not folder.is_dir():
        raise ValueError(f"{where} is a file, not a folder")
    found = data_sizes(folder)
    if sizes is None:
        if not found:
            raise ValueError(
                f"{where} has no train_<n>.csv file (it needs train_<n>.csv files of n "
                "pours and test.csv, as uamcts table1 --out writes them)"
            )
        sizes = found
    missing = [f"train_{n}.csv" for n in sizes if n not in found]
    if not (folder / "test.csv").is_file():
        missing.append("test.csv")
    if missing:
        has = ", ".join(f"train_{n}.csv" for n in found) or "no train_<n>.csv"
        raise ValueError(f"{where} has no {', '.join(missing)} (it has {has})")
    digest = data_digest(folder, sizes)
    try:
        train = {n: load_csv(folder / f"train_{n}.csv") for n in sizes}
        test = load_csv(folder / "test.csv")
    except ValueError as exc:
        raise ValueError(f"{what}: {exc}") from exc
    for n, ds in train.items():
        if len(ds) != n:
            raise ValueError(
                f"{where}: train_{n}.csv holds {len(ds)} pours; train_<n>.csv must hold n pours"
            )
    return UserDatasets(train, test, folder, digest)


def copy_datasets(data: UserDatasets, folder: str | Path) -> list[Path]:
    """Copy the user's files read (``train_<n>.csv``, ``test.csv``) byte for byte into
    ``folder``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name in _data_files(tuple(data.train)):
        (folder / name).write_bytes((data.folder / name).read_bytes())
        paths.append(folder / name)
    if data_digest(folder, tuple(data.train)) != data.digest:
        raise ValueError(f"the data files of {str(data.folder)!r} changed while the run read them")
    return paths
