"""The one registry behind the planners, models, tasks and plants, and the plugins that
fill it (``uamcts._registry``, ``uamcts.plugins``)."""

from __future__ import annotations

import importlib.metadata
import os
import subprocess
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import pytest

from uamcts import plugins
from uamcts._registry import Registry
from uamcts.engine.config import PlannerConfig
from uamcts.engine.registry import PLANNERS, get_planner_spec, planner_names
from uamcts.models.registry import MODELS, model_names
from uamcts.pouring.plants import PLANTS
from uamcts.study.tasks import TASKS

PLUGINS = Path(__file__).parent / "plugins"


@dataclass(frozen=True)
class Thing:
    name: str
    size: int = 0


#: A spec of a lazy entry below.
LAZY_THING = Thing("lazy", 3)


def test_register_get_unregister_and_the_order_of_names() -> None:
    reg = Registry("thing", Thing, builtin={"lazy": f"{__name__}:LAZY_THING"})
    a = reg.register(Thing("a"))
    assert reg.register(Thing("a")) == a  # an equal spec again: nothing happens
    with pytest.raises(ValueError, match="a different thing named 'a' is registered already"):
        reg.register(Thing("a", 1))
    reg.register(Thing("a", 1), replace=True)
    reg.register(Thing("b"))
    assert reg.names() == ("lazy", "a", "b") and "lazy" in reg
    assert reg.get("lazy") is LAZY_THING and reg.get("a").size == 1
    with pytest.raises(ValueError, match=r"^--thing must be one of lazy, a, b; got 'c'$"):
        reg.get("c", "--thing")
    with pytest.raises(TypeError, match="register_thing takes a Thing, got str"):
        reg.register("a")  # type: ignore[arg-type]
    assert reg.unregister("a") == Thing("a", 1) and reg.names() == ("lazy", "b")
    reg.register(Thing("a"))
    assert reg.names() == ("lazy", "b", "a")
    with pytest.raises(ValueError, match="thing must be one of lazy, b, a; got 'x'"):
        reg.unregister("x")


def test_a_lazy_entry_must_be_the_spec_of_its_name() -> None:
    reg = Registry("thing", Thing, builtin={"other": f"{__name__}:LAZY_THING"})
    assert reg.names() == ("other",)
    with pytest.raises(TypeError, match="LAZY_THING is not the Thing of 'other'"):
        reg.get("other")


def test_the_check_refuses_before_anything_is_registered() -> None:
    def check(spec: Thing) -> None:
        if spec.size < 0:
            raise ValueError("size must be >= 0")

    reg = Registry("thing", Thing, check=check)
    with pytest.raises(ValueError, match="size must be >= 0"):
        reg.register(Thing("a", -1))
    assert reg.names() == ()


@pytest.mark.parametrize("registry", [PLANNERS, MODELS, TASKS, PLANTS], ids=lambda r: r.what)
def test_the_four_registries_share_one_rule(registry: Registry) -> None:  # type: ignore[type-arg]
    first = registry.get(registry.names()[0])
    assert registry.register(first) is first
    with pytest.raises(ValueError, match=f"a different {registry.what} named"):
        registry.register(replace(first, help="another"))
    with pytest.raises(ValueError, match=f"^{registry.what} must be one of "):
        registry.get("no-such-name")
    copy = {"format": None, "from_dict": None} if registry is MODELS else {}  # one per format
    mine = registry.register(replace(first, name="test-registry-copy", **copy))
    try:
        assert registry.names()[-1] == "test-registry-copy"
    finally:
        assert registry.unregister("test-registry-copy") is mine
    assert "test-registry-copy" not in registry.names()


def test_model_names_do_not_depend_on_what_was_imported() -> None:
    # A fresh process that imports the models layer only lists every built-in model, in
    # the registry's order, and imports a higher layer's model only when asked for it.
    code = (
        "import sys; from uamcts.models import model_names as m, get_model_spec as g\n"
        "print(m(task=None)); print('uamcts.pouring' in sys.modules)\n"
        "print(m(task='mixing')); print(m()[-1], g('oracle').make.__module__)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True
    ).stdout.splitlines()
    assert out[0] == repr(model_names(task=None))
    assert "'oracle'" in out[0] and out[0].endswith("'mixing-gp', 'mixing-oracle')")
    assert out[1] == "False"
    assert out[2] == "('mixing-gp', 'mixing-oracle')"
    assert out[3] == "oracle uamcts.pouring.oracle"


class _EntryPoints:
    """``importlib.metadata.entry_points`` with one extra entry point of ours."""

    def __init__(self, value: str) -> None:
        self.ep = importlib.metadata.EntryPoint("toy", value, plugins.ENTRY_POINTS)
        self.real = importlib.metadata.entry_points

    def __call__(self, **kw: str) -> importlib.metadata.EntryPoints:
        found = list(self.real(**kw))
        if kw.get("group") == plugins.ENTRY_POINTS:
            found.append(self.ep)
        return importlib.metadata.EntryPoints(found)


def test_an_entry_point_plugin_is_loaded_with_the_others(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.syspath_prepend(str(PLUGINS))
    monkeypatch.setattr(importlib.metadata, "entry_points", _EntryPoints("toy_uamcts_plugin"))
    monkeypatch.setattr(plugins, "_LOADED", [])
    monkeypatch.setattr(PLANNERS, "_entries", dict(PLANNERS._entries))
    monkeypatch.setattr(MODELS, "_entries", dict(MODELS._entries))
    monkeypatch.delenv(plugins.ENV_VAR, raising=False)
    monkeypatch.delitem(sys.modules, "toy_uamcts_plugin", raising=False)
    plugins._load_entry_points.cache_clear()
    try:
        assert "ua-select-only" not in planner_names()
        assert plugins.load_plugins() == ()  # the entry points' modules are not recorded
        assert "ua-select-only" in planner_names() and "toy-knn" in model_names()
        phases = get_planner_spec("ua-select-only").phases(PlannerConfig())
        assert phases.selection.kernel() is not None and phases.backup.kernel() is not None
        assert plugins._LOADED == ["toy_uamcts_plugin"]
        # once per process: --plugin of the same module imports nothing again
        assert plugins.load_plugins(["toy_uamcts_plugin"]) == ("toy_uamcts_plugin",)
        assert plugins._LOADED == ["toy_uamcts_plugin"]
    finally:
        plugins._load_entry_points.cache_clear()
        sys.modules.pop("toy_uamcts_plugin", None)


def test_an_entry_point_plugin_that_cannot_be_imported_is_named(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.setattr(importlib.metadata, "entry_points", _EntryPoints("no_such_plugin_xyz"))
    plugins._load_entry_points.cache_clear()
    try:
        with pytest.raises(ValueError, match=r"'no_such_plugin_xyz' \(entry point 'toy' of"):
            plugins.load_plugins()
    finally:
        plugins._load_entry_points.cache_clear()


def test_an_installed_distribution_s_entry_point_reaches_the_command_line(tmp_path) -> None:  # type: ignore[no-untyped-def]
    # A distribution's metadata on the path, as pip would install it: the command line
    # lists its planner without --plugin.
    dist = tmp_path / "toy_uamcts_plugin-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: toy-uamcts-plugin\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text("[uamcts.plugins]\ntoy = toy_uamcts_plugin\n")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(tmp_path), str(PLUGINS), env.get("PYTHONPATH", "")])
    env.pop(plugins.ENV_VAR, None)
    r = subprocess.run(
        [sys.executable, "-m", "uamcts", "demo", "--help"],
        capture_output=True, text=True, timeout=300, cwd=tmp_path, env=env,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "ua-select-only" in r.stdout
