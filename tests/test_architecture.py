"""The layering and the one-place-per-concept rules of ``docs/architecture.md``."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

import uamcts

SRC = Path(uamcts.__file__).parent
ROOT = SRC.parent.parent

#: What each layer may import from the package (besides itself and the shared helpers).
ALLOWED = {
    "engine": set(),
    "models": set(),
    "study": {"engine", "models"},
    "pouring": {"engine", "models", "study"},
    "mixing": {"engine", "models", "study", "pouring"},
    "experiments": {"engine", "models", "study", "pouring", "mixing", "studies"},
    "studies": {"engine", "models", "study", "pouring", "mixing", "experiments"},
    "bench": {"engine", "models", "study", "pouring", "mixing", "experiments"},
    "ros": {"engine", "models", "study", "pouring", "mixing", "experiments"},
    "cli": {
        "engine",
        "models",
        "study",
        "pouring",
        "mixing",
        "experiments",
        "studies",
        "bench",
        "ros",
    },
}
SHARED = {"_validation", "_registry", "_params", "plugins", "environment"}


def _modules() -> list[Path]:
    return sorted(p for p in SRC.rglob("*.py") if "__pycache__" not in p.parts)


def _layer(path: Path) -> str:
    rel = path.relative_to(SRC).parts
    return rel[0] if len(rel) > 1 else rel[0].removesuffix(".py")


def _imported_layers(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found = set()
    for node in ast.walk(tree):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        for n in names:
            parts = n.split(".")
            if parts[0] == "uamcts" and len(parts) > 1:
                found.add(parts[1])
    if "__import__(" in path.read_text(encoding="utf-8"):
        found |= set(re.findall(r"__import__\(\"uamcts\.(\w+)", path.read_text()))
    return found


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(SRC)))
def test_layers_import_only_what_they_may(path):
    layer = _layer(path)
    if layer not in ALLOWED:
        return  # the package's top level and the shared helpers
    bad = _imported_layers(path) - ALLOWED[layer] - SHARED - {layer}
    assert not bad, f"{path.relative_to(SRC)} ({layer}) imports {sorted(bad)}"


_PLANNER_NAMES = ('"mcts"', '"ua-mcts-0"', '"mcts-inflated"', '"ua-mcts-1"')


def _literal_groups(text: str) -> list[str]:
    """Bracketed or braced groups of the text that hold two or more planner names."""
    hits = []
    for m in re.finditer(r"[\[({][^\[\](){}]*[\])}]", text, flags=re.S):
        group = m.group(0)
        if sum(name in group for name in _PLANNER_NAMES) >= 2:
            hits.append(group)
    return hits


@pytest.mark.parametrize(
    "path",
    [p for p in _modules() if p.name != "planners.py"]
    + sorted((ROOT / "scripts").glob("*.py"))
    + sorted((SRC / "ros" / "launch").rglob("*.launch")),
    ids=lambda p: p.name,
)
def test_no_literal_list_of_planner_names(path):
    # Every list of planner names derives from the registry (uamcts.planner_names()).
    assert not _literal_groups(path.read_text(encoding="utf-8")), path


def _model_name_groups(text: str) -> list[str]:
    from uamcts.models import model_names

    names = [f'"{n}"' for n in model_names(task=None)]
    return [
        m.group(0)
        for m in re.finditer(r"[\[({][^\[\](){}]*[\])}]", text, flags=re.S)
        if sum(n in m.group(0) for n in names) >= 2
    ]


@pytest.mark.parametrize(
    "path",
    [p for p in _modules() if p.relative_to(SRC).as_posix() != "models/registry.py"],
    ids=lambda p: str(p.relative_to(SRC)),
)
def test_no_literal_list_of_model_names(path):
    # Every list of model names derives from the registry (uamcts.models.model_names()),
    # which declares the built-in models.
    assert not _model_name_groups(path.read_text(encoding="utf-8")), path


def test_the_literal_list_finder_finds_one():
    assert _literal_groups('x = ("mcts", "ua-mcts-1")') and not _literal_groups('("mcts",)')


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(SRC)))
def test_modules_are_small(path):
    lines = path.read_text(encoding="utf-8").count("\n")
    assert lines <= 500, f"{path.name}: {lines} lines; split it by concern"


def _project_files() -> list[Path]:
    keep = (".py", ".md", ".launch", ".toml", ".txt", ".cfg", ".xml")
    out = []
    for folder in ("src", "docs", "scripts", "tests", ".ci"):
        out += [
            p
            for p in (ROOT / folder).rglob("*")
            if p.is_file()
            and (p.suffix in keep or p.parent.name == ".ci")
            and "__pycache__" not in p.parts
            and ".egg-info" not in str(p)
        ]
    return [*out, ROOT / "README.md", ROOT / "pyproject.toml", ROOT / "Makefile"]


#: Markdown files the package writes into output folders (not documents of the repository).
OUTPUT_MARKDOWN = {"report.md", "tune.md", "knob.md"}


def test_the_project_stands_alone():
    # No file points at notes outside the repository or at an issue tracker.
    pattern = re.compile(r"shared/(specs|paper)|/work/|\.\./shared|issue #?\d+|\(#\d+\)", re.I)
    me = Path(__file__).resolve()
    bad = [
        str(p.relative_to(ROOT))
        for p in _project_files()
        if p.resolve() != me and pattern.search(p.read_text(encoding="utf-8", errors="replace"))
    ]
    assert not bad, bad


def test_every_cited_markdown_file_is_in_the_repository():
    here = {p.name for p in _project_files() if p.suffix == ".md"} | OUTPUT_MARKDOWN
    cited = {
        (m.group(0).rsplit("/", 1)[-1], str(p.relative_to(ROOT)))
        for p in _project_files()
        for m in re.finditer(r"[\w.-]+\.md\b", p.read_text(encoding="utf-8", errors="replace"))
    }
    missing = sorted((name, where) for name, where in cited if name not in here)
    assert not missing, missing
