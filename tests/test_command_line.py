"""``command_line`` and the options of ``uamcts reproduce`` come from one declaration of
the settings (``uamcts._params``): for any valid settings of every task, the
command a report prints parses back to the same settings, with the planners and the
model of ``tests/plugins/toy_uamcts_plugin.py`` registered (one planner declares a
parameter of its own, ``toy_bonus``)."""

from __future__ import annotations

import argparse
import runpy
import shlex
from collections.abc import Iterator
from dataclasses import fields
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from uamcts._params import option_of
from uamcts.cli import build_parser
from uamcts.cli.reproduce import settings_from_args
from uamcts.engine import registry
from uamcts.engine.config import MAX_ITERATIONS, MAX_K_ACTION, MAX_SECONDS, PlannerConfig
from uamcts.engine.registry import own_parameters, planner_names
from uamcts.experiments.report import command_line
from uamcts.experiments.settings import BUILTIN_POURS, MAX_TRIALS, ReproduceSettings
from uamcts.models import fit_model, get_model_spec, model_names
from uamcts.models.registry import MODELS
from uamcts.pouring.data import make_paper_datasets, write_csv
from uamcts.pouring.model_fit import data_digest
from uamcts.pouring.plants import plant_names
from uamcts.pouring.problem import REWARDS
from uamcts.study.model_files import file_sha256
from uamcts.study.tasks import get_task

PLUGIN = Path(__file__).parent / "plugins" / "toy_uamcts_plugin.py"
PARSER: argparse.ArgumentParser
PROPERTY = settings(
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)


@pytest.fixture(scope="module", autouse=True)
def _plugin() -> Iterator[None]:
    """The toy plugin's planners and model registered for this module's tests (as
    ``--plugin`` registers them), and the command line's parser built with them."""
    global PARSER
    with pytest.MonkeyPatch.context() as mp:
        for entries in (registry.PLANNERS, MODELS):
            mp.setattr(entries, "_entries", dict(entries._entries))
        runpy.run_path(str(PLUGIN))
        PARSER = build_parser()
        yield


def parse_back(s: ReproduceSettings) -> ReproduceSettings:
    """The settings of ``uamcts reproduce`` run with ``command_line(s)``, built as the
    command builds them."""
    argv = shlex.split(command_line(s))
    assert argv[:2] == ["uamcts", "reproduce"]
    args = PARSER.parse_args(argv[1:])
    again, _ = settings_from_args(args)
    return again  # type: ignore[no-any-return]


def assert_round_trip(s: ReproduceSettings) -> None:
    again = parse_back(s)
    assert again == s, command_line(s)
    assert (again.data_dir, again.model_file) == (s.data_dir, s.model_file)
    assert again.identity_hash() == s.identity_hash()


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A folder of the user's pours (train_7.csv, train_5.csv, test.csv) and a 5-point
    GP file as ``uamcts table1 --out`` writes it."""
    root = tmp_path_factory.mktemp("cmdline inputs")  # a space: the command quotes it
    data = make_paper_datasets(0, sizes=(40, 7, 5))
    pours = root / "pours"
    pours.mkdir()
    for n in (7, 5):
        write_csv(data.train[n], pours / f"train_{n}.csv")
    write_csv(data.test, pours / "test.csv")
    fit_model("gp", data.train[5].features(), data.train[5].targets()).save(root / "gp_5.json")
    return {"pours": pours, "gp": root / "gp_5.json"}


def _real(low: float, high: float, *, low_open: bool = False, high_open: bool = False) -> Any:
    return st.floats(low, high, exclude_min=low_open, exclude_max=high_open, allow_nan=False)


def _unique(elements: Any, *, min_size: int = 1, max_size: int = 4) -> Any:
    return st.lists(elements, min_size=min_size, max_size=max_size, unique=True).map(tuple)


@st.composite
def reproduce_settings(draw: Any, task: str, source: str = "builtin", **fixed: Any) -> Any:
    """Valid settings of ``task`` with every field drawn from its range; ``source``:
    the built-in data, the user's data (``fixed`` has data_dir; its sizes 7 and 5) or a
    model file (``fixed`` has model_file)."""
    spec = get_task(task)
    kw: dict[str, Any] = {"task": task}
    kw["trials"] = draw(st.integers(1, MAX_TRIALS))
    budget = draw(st.sampled_from(["iterations", "seconds", "both"]))
    kw["iterations"] = draw(st.integers(1, MAX_ITERATIONS)) if budget != "seconds" else None
    kw["seconds"] = draw(_real(0.0, MAX_SECONDS, low_open=True)) if budget != "iterations" else None
    kw["seed"] = draw(st.integers(0, 2**63))
    kw["data_seed"] = draw(st.integers(0, 2**63))
    kw["planners"] = draw(_unique(st.sampled_from(planner_names())))
    kw["h"] = draw(_real(0.0, 100.0))
    kw["tau"] = draw(_real(0.0, 10.0, low_open=True))
    kw["w"] = draw(_real(0.0, 10.0))
    kw["c_uct"] = draw(_real(0.0, 10.0, low_open=True))
    kw["tolerance"] = draw(_real(0.0, 50.0, low_open=True))
    kw["n_max"] = draw(st.integers(0, 30))
    kw["x_ref_low"] = draw(_real(0.0, 60.0, low_open=True))
    kw["x_ref_high"] = draw(_real(kw["x_ref_low"], 100.0, high_open=True))
    kw["max_actions"] = draw(st.integers(1, 50))
    kw["max_depth"] = draw(st.integers(1, 200))
    kw["n_rollouts"] = draw(st.integers(1, 50))
    kw["gamma"] = draw(_real(0.0, 1.0, low_open=True))
    kw["mde"] = draw(st.sampled_from(spec.mde_kinds))
    kw["reward"] = draw(st.sampled_from(REWARDS))
    kw["measure"] = draw(st.sampled_from(spec.measures))
    kw["plant"] = draw(st.sampled_from(plant_names()))
    kw["actions"] = draw(st.sampled_from(spec.action_kinds))
    if kw["actions"] == "continuous":  # the widening parameters apply to it only
        kw["k_action"] = draw(_real(0.0, MAX_K_ACTION, low_open=True))
        kw["alpha_action"] = draw(_real(0.0, 1.0, low_open=True, high_open=True))
    for name, p in own_parameters().items():  # a planner's own: drawn where it applies
        if set(p.planners) & set(kw["planners"]):
            low, high = p.option.bounds()
            opts = {"low_open": p.option.low_open, "high_open": p.option.high_open}
            kw[name] = draw(_real(low, high, **opts))
    own = {f.name for f in fields(spec.settings)}
    if "tolerance_y" in own:
        kw["tolerance_y"] = draw(_real(0.0, 10.0, low_open=True))
    if "inflation_signs" in own and "mcts-inflated" in kw["planners"]:
        kw["inflation_signs"] = draw(st.tuples(*[st.sampled_from((-1, 0, 1))] * 2))
    if source == "model file":
        kw.update(fixed, model="gp", sizes=(draw(st.integers(0, 100)),))
        kw["model_sha256"] = file_sha256(kw["model_file"])
    else:
        names = [
            n
            for n in model_names(task=task)
            if source == "builtin"
            or (get_model_spec(n).fit is not None and get_model_spec(n).min_rows <= 5)
        ]
        kw["model"] = draw(st.sampled_from(names))
        model = get_model_spec(kw["model"])
        if model.fit is None:  # needs no data: one run, labelled with one size
            kw["sizes"] = (draw(st.integers(0, BUILTIN_POURS)),)
        elif source == "data":
            kw.update(fixed, sizes=draw(st.permutations([7, 5]).map(tuple)))
            kw["sizes"] = kw["sizes"][: draw(st.integers(1, 2))]
            kw["data_sha256"] = data_digest(kw["data_dir"], kw["sizes"])
        else:
            low = max(2, model.min_rows)
            kw["sizes"] = draw(_unique(st.integers(low, BUILTIN_POURS)))
        if spec.knob and model.fit is not None and kw["actions"] == "grid":
            kw["mde_rho"] = draw(st.none() | _real(0.0, 1.0))
    try:
        return ReproduceSettings(**kw)
    except ValueError:  # a combination the settings refuse (the oracle's grid, ...)
        assume(False)


@PROPERTY
@given(reproduce_settings("pouring"))
def test_pouring_settings_come_back_from_their_command_line(s: ReproduceSettings) -> None:
    assert_round_trip(s)


@PROPERTY
@given(reproduce_settings("mixing"))
def test_mixing_settings_come_back_from_their_command_line(s: ReproduceSettings) -> None:
    assert_round_trip(s)


@PROPERTY
@given(data=st.data())
def test_settings_of_the_users_data_and_of_a_model_file_come_back(files, data) -> None:  # type: ignore[no-untyped-def]
    s = data.draw(reproduce_settings("pouring", "data", data_dir=str(files["pours"])))
    assert_round_trip(s)
    s = data.draw(reproduce_settings("pouring", "model file", model_file=str(files["gp"])))
    assert_round_trip(s)


def test_the_mixing_tolerance_and_the_planner_parameters_are_written() -> None:
    s = ReproduceSettings(task="mixing", tolerance_y=0.5, planners=("mcts",))
    line = command_line(s)
    assert line.startswith("uamcts reproduce --task mixing --trials 30 --seconds 0.5")
    assert "--tolerance-y 0.5" in line
    assert parse_back(s) == s
    changed = ReproduceSettings(
        c_uct=0.7, tolerance=3.0, max_actions=7, n_rollouts=4, gamma=0.9, max_depth=12
    )
    line = command_line(changed)
    for words in (
        "--c-uct 0.7",
        "--tolerance 3.0",
        "--max-actions 7",
        "--n-rollouts 4",
        "--gamma 0.9",
        "--max-depth 12",
    ):
        assert words in line
    assert parse_back(changed) == changed
    # a float is written so that it reads back, not rounded to six digits
    assert "--seconds 0.123456789" in command_line(ReproduceSettings(seconds=0.123456789))


def test_every_planner_parameter_can_be_set_from_reproduce() -> None:
    settable = {
        f.name for part in ReproduceSettings.declared_parts() for f in fields(part) if option_of(f)
    }
    budget_and_tree = {"iterations", "seconds", "keep_tree"}
    assert set(PlannerConfig.parameter_names()) - budget_and_tree <= settable
    help_text = PARSER._subparsers._group_actions[0].choices["reproduce"].format_help()  # type: ignore[union-attr]
    for flag in (
        "--c-uct",
        "--n-rollouts",
        "--gamma",
        "--max-depth",
        "--tolerance ",
        "--toy-bonus",
    ):
        assert flag in help_text


def test_the_new_fields_at_their_defaults_keep_the_settings_id() -> None:
    assert ReproduceSettings().identity_hash() == "decfd4990d38e05f"
    assert ReproduceSettings(max_depth=49).identity_hash() != "decfd4990d38e05f"


def test_a_new_planner_parameter_out_of_range_names_its_flag(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    from uamcts.cli import main

    for argv, words in (
        (["--gamma", "0"], "--gamma must be in (0, 1], got 0.0"),
        (["--n-rollouts", "0"], "--n-rollouts must be an integer >= 1, got 0"),
        (["--max-depth", "0"], "--max-depth must be an integer >= 1, got 0"),
        (["--c-uct", "0"], "--c-uct must be > 0, got 0.0"),
        (["--max-actions", "0"], "--max-actions must be an integer >= 1, got 0"),
    ):
        assert main(["reproduce", *argv, "--out", str(tmp_path / "r")]) == 2
        err = capsys.readouterr().err
        assert words in err and err.count("\n") == 1, err


def test_a_planners_own_parameter_is_written_and_identified_where_its_planner_runs() -> None:
    s = ReproduceSettings(planners=("toy-bonus", "mcts"), toy_bonus=2.5)
    assert "--toy-bonus 2.5" in command_line(s) and parse_back(s) == s
    assert s.to_dict()["toy_bonus"] == 2.5 and ReproduceSettings.from_dict(s.to_dict()) == s
    at_default = ReproduceSettings(planners=("toy-bonus",))
    assert at_default.to_dict()["toy_bonus"] == 0.5  # in the id wherever its planner runs
    assert "--toy-bonus" not in command_line(at_default)
    assert (
        at_default.identity_hash() != s.replace(toy_bonus=0.5, planners=("mcts",)).identity_hash()
    )
    # without its planner it is no part of the settings
    assert "toy_bonus" not in ReproduceSettings().to_dict()
    assert ReproduceSettings().identity_hash() == "decfd4990d38e05f"
