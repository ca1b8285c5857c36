"""Pour-data collection, the paper's datasets and the CSV files."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from uamcts.pouring.data import (
    CSV_COLUMNS,
    DataFormatError,
    PaperDatasets,
    PourDataset,
    collect_pours,
    load_csv,
    make_paper_datasets,
    write_csv,
)
from uamcts.pouring.plant import (
    DEFAULT_ALPHA_GRID,
    DEFAULT_D_GRID,
    PlantConfig,
    PouringPlant,
)

QUIET = PlantConfig(noise=False)
HEADER = ",".join(CSV_COLUMNS)


@pytest.fixture(scope="module")
def paper() -> PaperDatasets:
    return make_paper_datasets(seed=2024)


def _sequences(ds: PourDataset) -> list[np.ndarray]:
    """Split rows into sequences: a new one starts where x does not chain on."""
    starts = [0] + [k for k in range(1, len(ds)) if ds.x[k] != ds.x_next[k - 1]]
    bounds = [*starts, len(ds)]
    return [np.arange(a, b) for a, b in itertools.pairwise(bounds)]


def test_collect_pours_chains_levels_and_uses_grid_actions() -> None:
    plant = PouringPlant(QUIET)
    ds = collect_pours(plant, 30, rng=5)
    assert len(ds) == 30
    assert set(ds.alpha.tolist()) <= set(DEFAULT_ALPHA_GRID)
    assert set(np.round(ds.d, 6).tolist()) <= set(DEFAULT_D_GRID)
    seqs = _sequences(ds)
    assert len(seqs) >= 3
    for seq in seqs:
        assert ds.x[seq[0]] == 0.0  # each sequence: empty container, full bottle
        assert np.all(np.diff(ds.x[seq]) >= 0.0)  # noise-free: the level never drops
    for seq in seqs[:-1]:
        # a finished sequence ended nearly full (the bottle holds more than the container)
        assert ds.x_next[seq[-1]] >= 90.0
        assert np.all(ds.x_next[seq[:-1]] < 90.0)
    assert np.all(ds.x_next >= ds.x)


def test_collect_pours_is_deterministic_and_seeded() -> None:
    a = collect_pours(PouringPlant(seed=1), 12, rng=7)
    b = collect_pours(PouringPlant(seed=1), 12, rng=7)
    c = collect_pours(PouringPlant(seed=1), 12, rng=8)
    assert np.array_equal(a.rows(), b.rows())
    assert not np.array_equal(a.rows(), c.rows())


def test_collect_pours_validates_its_arguments() -> None:
    plant = PouringPlant(QUIET)
    with pytest.raises(ValueError, match="n"):
        collect_pours(plant, 0, rng=0)
    with pytest.raises(ValueError, match="nearly_full_pct"):
        collect_pours(plant, 3, rng=0, nearly_full_pct=-1.0)
    with pytest.raises(ValueError, match="alpha"):
        collect_pours(plant, 3, rng=0, alpha_grid=[1.0])  # outside the plant's limits
    with pytest.raises(ValueError, match="alpha_grid"):
        collect_pours(PouringPlant(PlantConfig(alpha_min=0.5)), 3, rng=0, alpha_grid=[1.0])


def test_paper_datasets_sizes_nesting_and_test_set(paper: PaperDatasets) -> None:
    sets = paper
    assert {n: len(ds) for n, ds in sets.train.items()} == {40: 40, 20: 20, 10: 10, 5: 5}
    assert len(sets.test) == 20
    idx = sets.train_indices
    assert set(idx[5]) <= set(idx[10]) <= set(idx[20]) <= set(idx[40]) == set(range(40))
    full = sets.train[40].rows()
    for n in (20, 10, 5):
        assert np.array_equal(sets.train[n].rows(), full[idx[n]])
    test_rows = {tuple(r) for r in sets.test.rows()}
    assert not test_rows & {tuple(r) for r in full}


def test_paper_datasets_are_reproducible_and_independent_streams(paper: PaperDatasets) -> None:
    again = make_paper_datasets(seed=2024)
    assert np.array_equal(again.train[40].rows(), paper.train[40].rows())
    assert np.array_equal(again.test.rows(), paper.test.rows())
    other = make_paper_datasets(seed=2025)
    assert not np.array_equal(other.train[40].rows(), paper.train[40].rows())
    # the test set does not depend on the training sizes
    small = make_paper_datasets(seed=2024, sizes=(12, 6))
    assert np.array_equal(small.test.rows(), paper.test.rows())


def test_paper_datasets_are_calibrated_like_the_paper(paper: PaperDatasets) -> None:
    ds = paper.train[40]
    delta = ds.x_next - ds.x
    assert 10.0 < float(np.mean(delta)) < 40.0  # a pour moves the level by tens of %
    assert float(np.max(ds.x)) > 60.0  # the data cover the useful range of levels
    assert float(np.min(ds.x)) < 2.0


def test_csv_round_trip(tmp_path: Path, paper: PaperDatasets) -> None:
    ds = paper.train[10]
    path = write_csv(ds, tmp_path / "train10.csv")
    assert path.read_text().splitlines()[0] == HEADER
    back = load_csv(path)
    assert np.allclose(back.rows(), ds.rows(), atol=1e-6)
    assert back.features().shape == (10, 3) and back.targets().shape == (10,)
    assert back.source == str(path)


def test_loader_accepts_other_column_orders_and_extra_columns(tmp_path: Path) -> None:
    p = tmp_path / "reordered.csv"
    p.write_text("note,alpha_rad,level_after_pct,duration_s,level_before_pct\nx,2.0,30,0.5,10\n\n")
    ds = load_csv(p)
    assert ds.rows().tolist() == [[10.0, 2.0, 0.5, 30.0]]


def _write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


GOOD_ROW = "10.0,2.0,0.5,30.0"


@pytest.mark.parametrize(
    ("body", "row", "column", "problem"),
    [
        (f"{GOOD_ROW}\n{GOOD_ROW}\n12.0,abc,0.5,30.0\n", 3, "alpha_rad", "not a number"),
        (f"{GOOD_ROW}\n10.0,2.0,nan,30.0\n", 2, "duration_s", "not a finite number"),
        (f"{GOOD_ROW}\n10.0,2.0,0.5,inf\n", 2, "level_after_pct", "not a finite number"),
        ("10.0,7.0,0.5,30.0\n", 1, "alpha_rad", "outside"),
        (f"{GOOD_ROW}\n-4.0,2.0,0.5,30.0\n", 2, "level_before_pct", "outside"),
        (f"{GOOD_ROW}\n10.0,2.0,-0.5,30.0\n", 2, "duration_s", "outside"),
        ("10.0,,0.5,30.0\n", 1, "alpha_rad", "empty"),
    ],
)
def test_loader_errors_name_file_row_and_column(
    tmp_path: Path, body: str, row: int, column: str, problem: str
) -> None:
    p = _write(tmp_path, "bad.csv", f"{HEADER}\n{body}")
    with pytest.raises(DataFormatError) as err:
        load_csv(p)
    msg = str(err.value)
    assert str(p) in msg
    assert f"row {row} " in msg
    assert f"column '{column}'" in msg
    assert problem in msg


def test_loader_error_for_missing_column_names_it(tmp_path: Path) -> None:
    p = _write(tmp_path, "missing.csv", "level_before_pct,alpha_rad,level_after_pct\n1,2,3\n")
    with pytest.raises(DataFormatError, match="duration_s") as err:
        load_csv(p)
    assert str(p) in str(err.value)


def test_loader_errors_for_malformed_files(tmp_path: Path) -> None:
    cases = {
        "empty.csv": ("", "empty"),
        "header_only.csv": (f"{HEADER}\n", "no data rows"),
        "short_row.csv": (f"{HEADER}\n{GOOD_ROW}\n1,2,3\n", "row 2"),
        "dup.csv": (f"{HEADER},alpha_rad\n{GOOD_ROW},1\n", "duplicate"),
    }
    for name, (text, fragment) in cases.items():
        p = _write(tmp_path, name, text)
        with pytest.raises(DataFormatError, match=fragment) as err:
            load_csv(p)
        assert name in str(err.value)
    with pytest.raises(DataFormatError, match=r"nope\.csv"):
        load_csv(tmp_path / "nope.csv")


def test_loader_ranges_are_configurable(tmp_path: Path) -> None:
    p = _write(tmp_path, "ok.csv", f"{HEADER}\n{GOOD_ROW}\n")
    with pytest.raises(DataFormatError, match="alpha_rad"):
        load_csv(p, alpha_range=(0.0, 1.5))


def test_dataset_validation() -> None:
    with pytest.raises(ValueError, match="alpha"):
        PourDataset(np.zeros(3), np.zeros(2), np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="x_next"):
        PourDataset(np.zeros(2), np.zeros(2), np.zeros(2), np.array([1.0, np.nan]))
    ds = PourDataset.from_rows([[0.0, 2.0, 0.5, 20.0], [20.0, 1.75, 0.3, 30.0]])
    assert ds.subset([1]).rows().tolist() == [[20.0, 1.75, 0.3, 30.0]]
    with pytest.raises(ValueError):
        ds.x[0] = 5.0  # read-only


def test_make_paper_datasets_validation_names_the_parameter() -> None:
    with pytest.raises(ValueError, match="seed"):
        make_paper_datasets(seed=-1)
    with pytest.raises(ValueError, match="n_test"):
        make_paper_datasets(seed=0, n_test=0)
    with pytest.raises(ValueError, match=r"sizes\[i\]"):
        make_paper_datasets(seed=0, sizes=(40, 0))
    with pytest.raises(TypeError, match="seed"):
        make_paper_datasets(seed=1.5)  # type: ignore[arg-type]


def test_collect_pours_continuous_draws_inside_the_plant_limits() -> None:
    plant = PouringPlant(PlantConfig(), seed=3)
    data = collect_pours(plant, 30, 5, continuous=True)
    assert len(data.x) == 30
    assert np.all((data.alpha >= 1.5) & (data.alpha <= 2.25))
    assert np.all((data.d >= 0.1) & (data.d <= 1.5))
    assert np.unique(data.alpha).size == 30  # off the grid
    with pytest.raises(ValueError, match="give no alpha_grid"):
        collect_pours(plant, 3, 5, continuous=True, alpha_grid=[1.5])
