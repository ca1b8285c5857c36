"""``uamcts reproduce --task mixing``: the task registry, the settings, the run, the
report and the resumption (docs/mixing.md, docs/architecture.md)."""

from __future__ import annotations

import json
import shlex
from pathlib import Path

import pytest

from uamcts.cli import main
from uamcts.experiments.report import command_line
from uamcts.experiments.reproduce import ReproduceSettings, run_reproduction
from uamcts.experiments.settings import trial_x_ref
from uamcts.mixing.problem import MIXING_MDE_KINDS, MixingProblemConfig
from uamcts.mixing.study import trial_targets
from uamcts.models import model_names
from uamcts.study.migrate import CHANGES
from uamcts.study.tasks import TaskSpec, get_task, register_task, task_names

SMALL = dict(
    task="mixing",
    trials=2,
    iterations=60,
    seconds=None,
    sizes=(40, 5),
    planners=("mcts", "mcts-inflated", "ua-mcts-1"),
    inflation_signs=(1, 0),
)


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    out = tmp_path_factory.mktemp("mix") / "run"
    outcome = run_reproduction(ReproduceSettings(**SMALL), out, jobs=1, progress=False)
    return out, outcome


def test_the_registry_lists_both_tasks_and_their_defaults() -> None:
    assert task_names()[:2] == ("pouring", "mixing")
    s = ReproduceSettings(task="mixing", planners=("mcts",))
    assert s.model == get_task("mixing").default_model and s.model in model_names(task="mixing")
    assert s.mde == MIXING_MDE_KINDS[0]
    assert ReproduceSettings().model == "gp" and ReproduceSettings().mde == "variance"
    with pytest.raises(ValueError, match="different task"):
        register_task(TaskSpec("mixing", "x", "gp", ("a",), ("grid",), ("direct",), False, "m:a"))
    with pytest.raises(ValueError, match="task must be one of pouring, mixing"):
        ReproduceSettings(task="brewing")


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"task": "mixing"}, "inflation_signs must be given for planner mcts-inflated"),
        ({"task": "mixing", "planners": ("mcts",), "model": "gp"}, "model must be one of"),
        ({"model": "mixing-gp"}, "model must be one of"),
        ({"tolerance_y": 0.5}, "tolerance_y is a setting of the mixing task"),
        ({"inflation_signs": (1, 0)}, "inflation_signs is a setting of the mixing task"),
        ({"task": "mixing", "planners": ("mcts",), "mde_rho": 0.5}, "not defined for task"),
        ({"task": "mixing", "planners": ("mcts",), "actions": "continuous"}, "actions must be"),
        ({"task": "mixing", "planners": ("mcts",), "mde": "variance"}, "mde must be one of"),
        ({"task": "mixing", "inflation_signs": (2, 0)}, "each -1, 0 or 1"),
        ({"task": "mixing", "planners": ("mcts",), "tolerance_y": 0.0}, "tolerance_y"),
        ({"task": "mixing", "planners": ("mcts",), "tolerance_y": 11.0}, r"tolerance_y.*10"),
    ],
)
def test_settings_refuse_what_the_task_does_not_have(kw, message) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValueError, match=message):
        ReproduceSettings(**kw)


def test_pouring_ids_ignore_the_mixing_fields() -> None:
    assert ReproduceSettings().identity_hash() == "decfd4990d38e05f"
    mixing = ReproduceSettings(task="mixing", planners=("mcts",))
    assert mixing.identity_hash() != ReproduceSettings(planners=("mcts",)).identity_hash()
    signs = ReproduceSettings(**SMALL)
    assert (
        signs.identity_hash()
        != ReproduceSettings(**{**SMALL, "inflation_signs": (1, 1)}).identity_hash()
    )
    assert ReproduceSettings.from_dict(signs.to_dict()) == signs


def test_a_trial_has_the_same_targets_for_every_planner_and_the_pouring_x_ref() -> None:
    s = ReproduceSettings(**SMALL)
    for trial in range(5):
        x_ref, y_ref = trial_targets(s, trial)
        assert x_ref == pytest.approx(trial_x_ref(s, trial))
        MixingProblemConfig(x_ref=x_ref, y_ref=y_ref)  # reachable


def test_the_run_writes_the_folder_of_a_reproduction(run) -> None:  # type: ignore[no-untyped-def]
    out, outcome = run
    for name in ("settings.json", "results.jsonl", "summary.json", "summary.csv", "report.md"):
        assert (out / name).is_file(), name
    for name in ("fig3_states.png", "fig4_actions_level.png", "fig4_actions_concentration.png"):
        assert (out / name).stat().st_size > 1000, name
    assert sorted(p.name for p in (out / "models").iterdir()) == [
        "mixing-gp_40.json",
        "mixing-gp_5.json",
    ]
    header = (out / "data" / "train_40.csv").read_text().splitlines()[0]
    assert header.split(",")[-2:] == ["level_after_pct", "concentration_after"]
    assert len((out / "data" / "train_5.csv").read_text().splitlines()) == 6
    report = (out / "report.md").read_text()
    assert "Table I (mixing)" in report and "paper's success" not in report
    assert "within y_ref ± c_y" in report and command_line(outcome.settings) in report
    assert [r.dataset_size for r in outcome.table1] == [40, 5]
    assert all(r.mse_concentration > 0 for r in outcome.table1)
    assert len(outcome.records) == 2 * 2 * 3
    for r in outcome.records:
        assert r["settings_id"] == outcome.settings.identity_hash()
        assert r["success"] == (
            abs(r["final_true_level"] - r["x_ref"]) <= r["tolerance"]
            and abs(r["final_true_concentration"] - r["y_ref"]) <= r["tolerance_y"]
            and not r["empty_bottle"]
            and not r["no_legal_action"]
        )
        assert r["n_actions"] == len(r["steps"]) >= 1
        assert all(s["iterations"] == 60 and s["bottle"] in (0, 1) for s in r["steps"])
    by_trial = {}
    for r in outcome.records:
        by_trial.setdefault(r["trial"], set()).add((r["x_ref"], r["y_ref"]))
    assert all(len(v) == 1 for v in by_trial.values())
    rows = {(r["planner"], r["dataset_size"]): r for r in outcome.table2}
    assert rows[("mcts", 40)]["trials"] == 2 and rows[("mcts", 40)]["paper_success_rate"] is None


def test_the_command_line_in_the_report_gives_the_same_settings(run) -> None:  # type: ignore[no-untyped-def]
    from uamcts.cli import build_parser

    _, outcome = run
    argv = shlex.split(command_line(outcome.settings))[1:]
    args = build_parser().parse_args(argv)
    again = ReproduceSettings.from_args(args, seconds=args.seconds)
    assert again == outcome.settings


def test_episodes_do_not_depend_on_jobs_and_the_run_resumes(run, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    out, outcome = run
    other = tmp_path / "again"
    more = ReproduceSettings(**{**SMALL, "trials": 3})
    second = run_reproduction(more, other, jobs=2, progress=False)

    def key(r):  # type: ignore[no-untyped-def]
        return (r["planner"], r["dataset_size"], r["trial"])

    def strip(r):  # type: ignore[no-untyped-def]
        r = {k: v for k, v in r.items() if k != "wall_s"}
        r["steps"] = [{k: v for k, v in s.items() if k != "elapsed_s"} for s in r["steps"]]
        return r

    old = {key(r): strip(r) for r in outcome.records}
    new = {key(r): strip(r) for r in second.records}
    assert len(new) == 18 and all(new[k] == v for k, v in old.items())
    # resuming the first folder with a third trial runs only that trial's episodes
    third = run_reproduction(more, out, jobs=1, progress=False)
    assert third.skipped == 12 and third.ran == 6
    assert {key(r): strip(r) for r in third.records} == new


def test_an_old_folder_without_the_added_fields_resumes(tmp_path: Path) -> None:
    s = ReproduceSettings(trials=1, iterations=20, seconds=None, sizes=(5,), planners=("mcts",))
    out = tmp_path / "old"
    run_reproduction(s, out, jobs=1, progress=False, report=False)
    doc = json.loads((out / "settings.json").read_text())
    for name in CHANGES["reproduce"].added:
        doc.pop(name, None)
    (out / "settings.json").write_text(json.dumps(doc))
    again = run_reproduction(s, out, jobs=1, progress=False, report=False)
    assert again.skipped == 1 and again.ran == 0


def test_the_command_line_runs_a_mixing_reproduction(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "cli"
    argv = [
        "reproduce", "--task", "mixing", "--trials", "1", "--iterations", "30",
        "--sizes", "5", "--planners", "mcts", "ua-mcts-1", "--jobs", "1",
        "--quiet", "--out", str(out),
    ]  # fmt: skip
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "Table I (mixing)" in text and "concentration, (g/l)^2" in text
    assert json.loads((out / "settings.json").read_text())["task"] == "mixing"
    assert main(["reproduce", "--task", "mixing", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--inflation-signs must be given" in err[0]
    assert not (tmp_path / "x").exists()


def test_the_camera_reads_the_concentration_in_a_reproduction(tmp_path: Path) -> None:
    pytest.importorskip("cv2")
    kw = dict(task="mixing", trials=1, iterations=20, seconds=None, sizes=(40,), planners=("mcts",))
    direct = run_reproduction(ReproduceSettings(**kw), tmp_path / "d", jobs=1, progress=False)
    camera = run_reproduction(
        ReproduceSettings(**kw, measure="camera"), tmp_path / "c", jobs=1, progress=False
    )
    (d,), (c,) = direct.records, camera.records
    first_d, first_c = d["steps"][0], c["steps"][0]
    # the same first pour from the same state; then the plant noise is the same, the
    # concentration reading is the camera's
    assert (first_d["bottle"], first_d["alpha"], first_d["d"]) == (
        first_c["bottle"], first_c["alpha"], first_c["d"]
    )  # fmt: skip
    assert first_c["true_concentration"] == first_d["true_concentration"]
    assert first_c["true_level"] == first_d["true_level"]
    for s in c["steps"]:
        assert abs(s["measured_concentration"] - s["true_concentration"]) <= 0.3


def test_targets_beyond_what_the_bottles_reach_are_refused_before_anything_is_written(
    tmp_path: Path,
) -> None:
    from uamcts.pouring.plant import PlantConfig
    from uamcts.pouring.plants import PlantSpec, register_plant, unregister_plant

    register_plant(
        PlantSpec("test-small-bottles", "two 200 ml bottles", PlantConfig(initial_volume_ml=200.0))
    )
    try:
        s = ReproduceSettings(**{**SMALL, "plant": "test-small-bottles", "planners": ("mcts",)})
        with pytest.raises(
            ValueError, match=r"x_ref_high must be at most [\d.]+ % on task 'mixing'"
        ):
            run_reproduction(s, tmp_path / "r", jobs=1, progress=False)
    finally:  # later tests draw random settings from every plant
        unregister_plant("test-small-bottles")
    assert not (tmp_path / "r").exists()


def test_analyze_reads_a_mixing_folder(run, capsys) -> None:  # type: ignore[no-untyped-def]
    from uamcts.experiments.analysis import diagnose

    out, outcome = run
    rows = diagnose(outcome.records, "mixing")
    for r in rows:
        mine = [
            s
            for rec in outcome.records
            if rec["planner"] == r["planner"] and rec["dataset_size"] == r["dataset_size"]
            for s in rec["steps"]
        ]
        expected = sum(abs(s["true_concentration"] - s["predicted_concentration"]) for s in mine)
        assert r["abs_error_concentration_mean"] == pytest.approx(expected / len(mine))
    assert main(["analyze", str(out)]) == 0
    assert "|err| conc" in capsys.readouterr().out


def test_the_mixing_report_shows_its_settings_units_and_final_errors(run) -> None:  # type: ignore[no-untyped-def]
    pytest.importorskip("matplotlib")
    out, _ = run
    report = (out / "report.md").read_text()
    settings = next(line for line in report.splitlines() if line.startswith("- run and task:"))
    assert "`tolerance_y=0.25`" in settings and "`inflation_signs=1,0`" in settings
    assert "mde_rho" not in report.split("## Table I")[0]
    assert "k_action" not in report.split("## Table I")[0]
    assert "Level and concentration after each action" in report  # the pouring word
    assert "standard deviation of the concentration after the action, in g/l" in report
    assert "MDE here (normalized-variance)" in report and "unitless" in report
    assert "](final_errors.png)" in report and "band ±c_y = ±0.25 g/l" in report
    data = (out / "final_errors.png").read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 1000
