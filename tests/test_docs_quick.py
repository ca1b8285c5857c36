"""The quick reproduction prints the table in docs/results.md (slow: about a minute).

``bash scripts/reproduce`` runs 4 planners x 4 GPs x 30 trials at 1000 iterations per
decision. With the versions of ``requirements/lock.txt`` its numbers are fixed, except
that the uncertainty-aware planners' episodes also depend on the last bits of the
arithmetic (BLAS kernels, SIMD level: ``uamcts.environment``), which docs/results.md
records beside its table. So: MCTS and MCTS-inflated must match on any machine with
the locked versions; every row must match where the arithmetic fingerprint is the one
the table was made with.
"""

from __future__ import annotations

import re
from importlib import metadata
from pathlib import Path

import pytest

from uamcts.engine.registry import get_planner_spec
from uamcts.environment import arithmetic_fingerprint

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results.md"
LOCK = ROOT / "requirements" / "lock.txt"
#: The planners whose episodes use the model only through threshold comparisons.
ROBUST = ("MCTS", "MCTS-inflated")

pytestmark = pytest.mark.slow


def _locked_mismatches() -> list[str]:
    out = []
    for line in LOCK.read_text().splitlines():
        if not line or line.startswith("#") or "==" not in line:
            continue
        name, version = (part.strip() for part in line.split(";")[0].split("=="))
        try:
            have = metadata.version(name)
        except metadata.PackageNotFoundError:
            out.append(f"{name} not installed")
            continue
        if have != version:
            out.append(f"{name} {have} (lock: {version})")
    return out


def _doc_section() -> str:
    text = RESULTS.read_text()
    start = text.index("## The quick reproduction")
    return text[start : text.index("\n## ", start + 1)]


def _doc_rows() -> dict[tuple[str, str], str]:
    rows = {}
    for line in _doc_section().splitlines():
        m = re.match(r"^\| (\d+) \| ([\w-]+) \| (.+) \|$", line)
        if m:
            rows[(m[1], m[2])] = m[3]
    return rows


def _doc_fingerprint() -> str:
    m = re.search(r"arithmetic ([0-9a-f]{12})", _doc_section())
    assert m, "docs/results.md's quick table must state the arithmetic it was made with"
    return m[1]


@pytest.fixture(scope="module")
def quick_rows(tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[str, str], str]:
    mismatches = _locked_mismatches()
    if mismatches:
        pytest.skip("not the locked versions: " + ", ".join(mismatches))
    from uamcts.experiments.reproduce import run_reproduction
    from uamcts.experiments.settings import ReproduceSettings

    settings = ReproduceSettings(trials=30, iterations=1000, seconds=None)
    out = run_reproduction(
        settings, tmp_path_factory.mktemp("quick") / "runs", jobs=2, progress=False, report=False
    )
    rows = {}
    for r in out.table2:
        lo, hi = r["success_ci95"]
        label = get_planner_spec(r["planner"]).label
        rows[(str(r["dataset_size"]), label)] = (
            f"{100 * r['success_rate']:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}] | "
            f"{r['actions_mean']:.2f} ({r['actions_std']:.2f})"
        )
    return rows


def test_docs_table_has_every_row() -> None:
    assert len(_doc_rows()) == 16


def test_quick_reproduction_matches_the_docs_for_the_threshold_planners(
    quick_rows: dict[tuple[str, str], str],
) -> None:
    doc = _doc_rows()
    for key, value in quick_rows.items():
        if key[1] in ROBUST:
            assert value == doc[key], key


def test_quick_reproduction_matches_the_docs_table(
    quick_rows: dict[tuple[str, str], str],
) -> None:
    if arithmetic_fingerprint() != _doc_fingerprint():
        pytest.skip(
            f"this machine's arithmetic ({arithmetic_fingerprint()}) is not the one of "
            f"docs/results.md's table ({_doc_fingerprint()}); the threshold planners' rows "
            "were compared"
        )
    assert quick_rows == _doc_rows()
