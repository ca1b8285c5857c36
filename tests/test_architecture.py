"""The layering and the one-place-per-concept rules of ``docs/architecture.md``."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

import uamcts

SRC = Path(uamcts.__file__).parent
ROOT = SRC.parent.parent

#: What each layer may import from the package (besides itself and the shared helpers):
#: the engine and the models nothing; the tasks (pouring, mixing) the study layer below
#: them; the run framework (experiments) no task, study or benchmark, it reaches a task
#: through the task registry only; the studies and the benchmark the run framework and
#: the tasks; the command line everything.
_BELOW_TASKS = {"engine", "models", "study"}
_TASKS = {"pouring", "mixing"}
ALLOWED = {
    "engine": set(),
    "models": set(),
    "study": {"engine", "models"},
    "pouring": _BELOW_TASKS,
    "mixing": _BELOW_TASKS | {"pouring"},
    "experiments": _BELOW_TASKS,
    "studies": _BELOW_TASKS | _TASKS | {"experiments"},
    "bench": _BELOW_TASKS | _TASKS | {"experiments"},
    "ros": _BELOW_TASKS | _TASKS | {"experiments"},
    "cli": _BELOW_TASKS | _TASKS | {"experiments", "studies", "bench", "ros"},
}
SHARED = {"_validation", "_registry", "_params", "_two_piece", "plugins", "environment"}


def _modules() -> list[Path]:
    return sorted(p for p in SRC.rglob("*.py") if "__pycache__" not in p.parts)


def _layer(path: Path) -> str:
    rel = path.relative_to(SRC).parts
    return rel[0] if len(rel) > 1 else rel[0].removesuffix(".py")


def _is_module(name: str) -> bool:
    return (SRC / name).is_dir() or (SRC / f"{name}.py").is_file()


def _imported_layers(text: str) -> set[str]:
    """The package's top-level names a module's source imports (anywhere in it, also
    under ``TYPE_CHECKING`` and inside functions)."""
    found = set()
    for node in ast.walk(ast.parse(text)):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
            if node.module == "uamcts":  # from uamcts import bench (a module of it)
                names = [f"uamcts.{a.name}" for a in node.names if _is_module(a.name)]
        for n in names:
            parts = n.split(".")
            if parts[0] == "uamcts" and len(parts) > 1:
                found.add(parts[1])
    found |= set(re.findall(r"__import__\(\"uamcts\.(\w+)", text))
    return found


def _forbidden_imports(layer: str, text: str) -> set[str]:
    return _imported_layers(text) - ALLOWED[layer] - SHARED - {layer}


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(SRC)))
def test_layers_import_only_what_they_may(path):
    layer = _layer(path)
    if layer not in ALLOWED:
        return  # the package's top level and the shared helpers
    bad = _forbidden_imports(layer, path.read_text(encoding="utf-8"))
    assert not bad, f"{path.relative_to(SRC)} ({layer}) imports {sorted(bad)}"


def _task_names_in_code(text: str) -> list[str]:
    """The built-in task names that a module's code (not its docstrings) holds as a
    string of its own: a comparison with ``settings.task``, a default, a dict key."""
    from uamcts.study.tasks import task_names

    tree = ast.parse(text)
    docstrings = {
        id(node.body[0].value)
        for node in ast.walk(tree)
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))
        and node.body
        and isinstance(node.body[0], ast.Expr)
        and isinstance(node.body[0].value, ast.Constant)
    }
    names = set(task_names())
    return sorted(
        node.value
        for node in ast.walk(tree)
        if isinstance(node, ast.Constant) and node.value in names and id(node) not in docstrings
    )


@pytest.mark.parametrize(
    "path",
    sorted((SRC / "experiments").rglob("*.py")),
    ids=lambda p: str(p.relative_to(SRC)),
)
def test_the_run_framework_names_no_task(path):
    # experiments/ reaches a task through the registry (study/tasks.py) only: it imports
    # no task and names none; a study or a benchmark of one task lives in studies/ or
    # bench/, the task's own code in its package.
    text = path.read_text(encoding="utf-8")
    assert not _forbidden_imports("experiments", text), path
    names = _task_names_in_code(text)
    assert not names, f"{path.relative_to(SRC)} names the tasks {names}"


def test_the_run_framework_sizes_are_the_tasks_data_sets():
    from uamcts.experiments.sources import DATASET_SIZES
    from uamcts.mixing.data import PAPER_SIZES
    from uamcts.pouring.paper import DATASET_SIZES as PAPER

    assert DATASET_SIZES == PAPER == PAPER_SIZES


def test_the_layer_rules_find_a_violation():
    lazy = "def f():\n    from uamcts.mixing.data import X\n"
    assert _forbidden_imports("experiments", lazy) == {"mixing"}
    assert _forbidden_imports("experiments", "from uamcts import bench\n") == {"bench"}
    assert _forbidden_imports("experiments", "import uamcts.studies.tune\n") == {"studies"}
    assert not _forbidden_imports("studies", "from uamcts.pouring.data import X\n")
    assert _forbidden_imports("pouring", "from uamcts.studies import knob\n") == {"studies"}
    assert _task_names_in_code('"""pouring"""\nif task == "mixing":\n    pass\n') == ["mixing"]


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
OUTPUT_MARKDOWN = {"report.md", "tune.md", "knob.md", "pooled.md"}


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
