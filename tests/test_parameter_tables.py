"""The parameters are declared once (``uamcts._params``): the checks, the node's parameters
and the tables of ``docs/defaults.md`` and ``docs/ros.md`` derive from the declarations."""

from __future__ import annotations

import importlib.util
import math
from dataclasses import fields
from pathlib import Path

import pytest

from uamcts._params import declarations
from uamcts.engine.config import PlannerConfig
from uamcts.ros.settings import PlannerSettings

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location(
    "parameter_tables", ROOT / "scripts/parameter_tables.py"
)
assert _spec is not None and _spec.loader is not None
tables = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(tables)


@pytest.mark.parametrize("doc", sorted(tables.TABLES))
def test_the_committed_tables_are_the_generated_ones(doc):
    name, make = tables.TABLES[doc]
    text = (ROOT / "docs" / doc).read_text(encoding="utf-8")
    assert tables.updated(text, name, make()) == text, f"run scripts/parameter_tables.py ({doc})"


def test_a_changed_declaration_changes_the_table():
    table = tables.planner_table()
    row = next(r for r in table.splitlines() if r.startswith("| `gamma` |"))
    assert "| in (0, 1] | `--gamma` | `~gamma` |" in row
    with pytest.raises(ValueError, match="markers of x are missing"):
        tables.updated("no markers", "x", table)


def test_every_planner_parameter_is_declared_with_a_help_and_a_reason():
    declared = PlannerConfig.parameters()
    # every field but own, the values of the planners' own parameters (declared by them)
    assert list(declared) == [f.name for f in fields(PlannerConfig) if f.name != "own"]
    for name, option in declared.items():
        assert option.help, name
        assert option.why or name == "keep_tree", name
        assert getattr(PlannerConfig(), name) == getattr(PlannerConfig, name)


def test_the_node_takes_every_planner_parameter_under_its_declared_name():
    node = {f.name: o for f, o in declarations(PlannerSettings)}
    assert [f.name for f in fields(PlannerSettings)] == list(node)
    for name, option in PlannerConfig.parameters().items():
        ros = option.ros_of(name)
        if ros is None:
            assert name == "keep_tree"
            continue
        mine = node[ros]
        assert (mine.low_open, mine.high_open, mine.integer) == (
            option.low_open,
            option.high_open,
            option.integer,
        ), name
        assert mine.low == option.low, name
        # the node may narrow a range (seconds: at most 600 s per decision), never widen it
        assert (mine.high or math.inf) <= (option.high or math.inf), name


@pytest.mark.parametrize(
    ("name", "value", "message"),
    [
        ("c_uct", 0.0, "c_uct must be > 0, got 0.0"),
        ("tau", -1, "tau must be > 0, got -1.0"),
        ("h", -0.5, "h must be >= 0, got -0.5"),
        ("w", float("nan"), "w must be a finite number >= 0, got nan"),
        ("max_depth", 0, "max_depth must be an integer >= 1, got 0"),
        ("n_rollouts", 2.0, "n_rollouts must be an integer >= 1, got 2.0"),
        ("gamma", 1.5, "gamma must be in (0, 1], got 1.5"),
        ("k_action", 1e5, "k_action must be in (0, 10000], got 100000.0"),
        ("alpha_action", 1.0, "alpha_action must be in (0, 1), got 1.0"),
        ("iterations", 0, "iterations must be an integer in [1, 1000000000], got 0"),
        ("seconds", 3601, "seconds must be in (0, 3600], got 3601.0"),
    ],
)
def test_planner_config_refuses_each_value_out_of_its_declared_range(name, value, message):
    with pytest.raises((ValueError, TypeError)) as err:
        PlannerConfig(**{name: value})
    assert str(err.value) == message


def test_the_node_checks_and_converts_with_the_declarations():
    s = PlannerSettings(tolerance=4, c_uct=1, seed=3)
    assert (type(s.tolerance), type(s.c_uct), type(s.seed)) == (float, float, int)
    with pytest.raises(ValueError, match=r"^seconds must be in \(0, 600\], got 601.0$"):
        PlannerSettings(seconds=601)
    with pytest.raises(
        ValueError, match=r"^mde must be one of variance, std, normalized; got 'x'$"
    ):
        PlannerSettings(mde="x")


def test_planner_options_come_from_the_declarations_and_write_back():
    import argparse
    import shlex

    from uamcts._params import add_options, command_words

    parser = argparse.ArgumentParser()
    add_options(parser, PlannerConfig)
    argv = ["--planner", "ua-mcts-1", "--c-uct", "0.5", "--iterations", "20", "--max-depth", "7"]
    cfg = PlannerConfig(**vars(parser.parse_args(argv)))
    assert cfg == PlannerConfig(name="ua-mcts-1", c_uct=0.5, iterations=20, max_depth=7)
    words = shlex.split(" ".join(command_words(cfg, PlannerConfig())))
    assert PlannerConfig(**vars(parser.parse_args(words))) == cfg
    with pytest.raises(SystemExit):
        parser.parse_args(["--keep-tree", "1"])  # not an option: no flag declared
