"""The robot interface and the ROS nodes' decision logic, without ROS.

Everything here runs on a machine without rospy: the nodes only move messages, the
decisions are in uamcts.ros.protocol, .settings, .planner_core, .robot_core and
.perception_core, and are driven here with a fake clock.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from uamcts.models import VarianceMDEMixin
from uamcts.pouring.episode import run_episode
from uamcts.pouring.perception import NoLiquidFound
from uamcts.pouring.plant import PouringPlant
from uamcts.pouring.problem import PouringProblem, PouringProblemConfig
from uamcts.pouring.robot import FAULT_KINDS, PourCompletion, Robot, RobotFault, SimulatedRobot
from uamcts.ros import images, protocol, runtime
from uamcts.ros.perception_core import PerceptionCore
from uamcts.ros.planner_core import PlannerCore, PlanOutcome
from uamcts.ros.protocol import (
    ABORTED,
    ACTIVE,
    ERROR,
    OK,
    PREEMPTED,
    REJECTED,
    SUCCEEDED,
    WARN,
    GoalReport,
    InputRefused,
    RobotReport,
)
from uamcts.ros.robot_core import RobotCore
from uamcts.ros.settings import PLANNER_OPTIONS, PlannerSettings

DOCS = Path(__file__).resolve().parents[1] / "docs" / "ros.md"


class Clock:
    def __init__(self, t: float = 1000.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t

    def tick(self, dt: float) -> float:
        self.t += dt
        return self.t


class LinearModel(VarianceMDEMixin):
    """A cheap stand-in for the GP: level + 25 d (alpha - 1.2), variance 0.5."""

    n_features = 3

    def predict_mean_var_prior(
        self, Z: np.ndarray, *, check_input: bool = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        Z = np.asarray(Z, dtype=float)
        n = Z.shape[0]
        return Z[:, 0] + 25.0 * Z[:, 2] * (Z[:, 1] - 1.2), np.full(n, 0.5), np.ones(n)


def _task(x_ref: float = 50.0) -> PouringProblem:
    return PouringProblem(LinearModel(), PouringProblemConfig(x_ref=x_ref))


def _planner(task: PouringProblem, seed: int = 0):
    import uamcts

    return uamcts.make_planner("ua-mcts-1", task, iterations=200, seconds=None, rng=seed)


# -- the robot interface -----------------------------------------------------------------------
def test_simulated_robot_is_an_episode_executor_like_the_plant() -> None:
    task = _task(40.0)
    direct = run_episode(_planner(task), task, PouringPlant(seed=1), plant_seed=5)
    robot = SimulatedRobot(PouringPlant(seed=1))
    assert isinstance(robot, Robot)
    via_robot = run_episode(_planner(task), task, robot, plant_seed=5)

    def timeless(r):
        return [replace(s, elapsed_s=0.0) for s in r.steps]

    assert timeless(via_robot) == timeless(direct)
    assert replace(via_robot, steps=()) == replace(direct, steps=())
    assert robot.n_pours == direct.n_actions == len(robot.history)
    assert robot.history[-1].true_level_pct == pytest.approx(direct.final_true_level)
    assert [c.pour_index for c in robot.history] == list(range(1, direct.n_actions + 1))


def test_invalid_action_is_rejected_before_anything_moves() -> None:
    robot = SimulatedRobot(PouringPlant(seed=3))
    robot.reset(seed=4)
    state = robot.plant.state
    rng_state = robot.plant.rng.bit_generator.state
    for alpha, d in ((3.0, 0.5), (2.0, 9.0), (math.nan, 0.5), ("2", 0.5), (2.0, math.inf)):
        with pytest.raises(RobotFault) as err:
            robot.execute(alpha, d)
        assert err.value.kind == "rejected" and not err.value.may_have_moved
    assert robot.plant.state == state and robot.n_pours == 0
    assert robot.plant.rng.bit_generator.state == rng_state


def test_injected_fault_aborts_without_pouring_and_clears() -> None:
    robot = SimulatedRobot(PouringPlant(seed=3))
    robot.reset()
    robot.inject_fault("protective stop")
    with pytest.raises(RobotFault, match="protective stop") as err:
        robot.execute(2.0, 0.5)
    assert err.value.kind == "aborted" and err.value.may_have_moved
    assert robot.n_pours == 0 and robot.true_level_pct == 0.0
    done = robot.execute(2.0, 0.5)
    assert isinstance(done, PourCompletion) and done.pour_index == 1 and done.poured_ml > 0
    with pytest.raises(ValueError):
        RobotFault("exploded", "x")
    assert set(FAULT_KINDS) == {"rejected", "aborted", "timeout", "unavailable"}


def test_snapshot_restores_the_whole_world() -> None:
    a = SimulatedRobot(PouringPlant(seed=7))
    a.reset(seed=8)
    a.execute(2.0, 0.5)
    snap = a.snapshot()
    import json

    snap = json.loads(json.dumps(snap))  # as saved in a file
    first = a.execute(1.75, 0.8)
    b = SimulatedRobot(PouringPlant(seed=99))
    b.restore_snapshot(snap)
    assert b.n_pours == 1 and len(b.history) == 1
    again = b.execute(1.75, 0.8)
    assert again == first
    with pytest.raises(ValueError):
        b.restore_snapshot({"n_pours": -1})


def test_sensor_replaces_the_plants_measurement() -> None:
    robot = SimulatedRobot(PouringPlant(seed=1), sensor=lambda true: round(true))
    assert robot.reset() == 0
    done = robot.execute(2.0, 0.7)
    assert done.measured_level_pct == round(done.true_level_pct)


# -- input checks ------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("value", "stamp", "reason"),
    [
        (math.nan, 999.9, "not a finite number"),
        (math.inf, 999.9, "not a finite number"),
        ("ten", 999.9, "must be a number"),
        (-0.1, 999.9, "outside [0, 115]"),
        (120.0, 999.9, "outside [0, 115]"),
        (10.0, 0.0, "no time stamp"),
        (10.0, 995.0, "stale: 5.00 s old"),
        (10.0, 1003.0, "in the future"),
    ],
)
def test_bad_levels_are_refused_with_a_reason(value, stamp, reason) -> None:
    with pytest.raises(InputRefused) as err:
        protocol.check_level(value, stamp, 1000.0, max_age=1.0)
    assert reason in str(err.value)


def test_good_level_and_targets() -> None:
    assert protocol.check_level(0.0, 999.5, 1000.0, max_age=1.0) == 0.0
    assert protocol.check_level(115.0, 1000.2, 1000.0, max_age=1.0) == 115.0  # small skew ok
    assert protocol.check_target(50, 1.0, 1000.0) == 50.0
    for bad in (0.0, 100.0, -5.0, 150.0, math.nan):
        with pytest.raises(InputRefused, match="target"):
            protocol.check_target(bad, 999.0, 1000.0)


def test_command_checks() -> None:
    kw = dict(alpha_range=(1.5, 2.25), d_range=(0.1, 1.5), max_age=5.0, settled_at=990.0)
    assert protocol.check_command(2.0, 0.5, 999.0, 1000.0, busy=False, **kw) == (2.0, 0.5)
    cases = [  # alpha, d, stamp, now, busy, reason
        (2.0, 0.5, 999.0, 1000.0, True, "executing another pour"),
        (2.5, 0.5, 999.0, 1000.0, False, "alpha 2.5 rad is outside the limits"),
        (2.0, 0.0, 999.0, 1000.0, False, "d 0 s is outside the limits"),
        (math.nan, 0.5, 999.0, 1000.0, False, "alpha is not a finite number"),
        (2.0, 0.5, 994.0, 1000.0, False, "stale: 6.00 s old"),
        (2.0, 0.5, 0.0, 1000.0, False, "no time stamp"),
        (2.0, 0.5, 989.5, 993.0, False, "before the robot's last report"),
    ]
    for alpha, d, stamp, now, busy, reason in cases:
        with pytest.raises(InputRefused) as err:
            protocol.check_command(alpha, d, stamp, now, busy=busy, **kw)
        assert reason in str(err.value), (reason, err.value)


def test_goal_ids_and_reports() -> None:
    assert protocol.format_goal_id(3, 2) == "episode/3/pour/2"
    assert protocol.parse_goal_id("episode/3/pour/2") == (3, 2)
    for bad in ("pour/2", "episode/x/pour/1", ""):
        with pytest.raises(InputRefused):
            protocol.parse_goal_id(bad)
    rep = protocol.parse_report(
        10.0,
        [
            ("episode/1/pour/0", 5.0, SUCCEEDED, "reset"),
            ("episode/1/pour/2", 9.0, ACTIVE, "executing"),
            ("episode/1/pour/3", 9.5, REJECTED, "busy"),
        ],
    )
    assert rep.episode == 1 and rep.episode_start == 5.0 and rep.busy and rep.n_pours == 1
    assert rep.refused is not None and rep.refused.text == "busy"
    assert [g.pour for g in rep.entries()] == [0, 2, 3]
    bad_reports = [
        (10.0, []),
        (0.0, [("episode/1/pour/0", 5.0, SUCCEEDED, "")]),
        (10.0, [("episode/1/pour/2", 5.0, SUCCEEDED, "")]),
        (10.0, [("episode/1/pour/0", 5.0, 42, "")]),
        (10.0, [("episode/1/pour/0", 5.0, SUCCEEDED, ""), ("episode/2/pour/1", 6, ACTIVE, "")]),
    ]
    for stamp, entries in bad_reports:
        with pytest.raises(InputRefused):
            protocol.parse_report(stamp, entries)
    for status, n in ((SUCCEEDED, 2), (ACTIVE, 1), (ABORTED, 1), (PREEMPTED, 1)):
        g = GoalReport(1, 2, status, "", 9.0)
        assert RobotReport(10.0, GoalReport(1, 0, SUCCEEDED, "", 5.0), g).n_pours == n


# -- the planner's decisions -------------------------------------------------------------------
class Plans:
    """A fake plan factory: records its calls, returns a fixed action."""

    def __init__(self, alpha: float = 2.0, d: float = 0.5) -> None:
        self.calls: list[tuple[float, int]] = []
        self.levels: list[float] = []
        self.action = (alpha, d)

    def __call__(self, settings, x_ref, episode):
        self.calls.append((x_ref, episode))

        def plan(level: float) -> PlanOutcome:
            self.levels.append(level)
            return PlanOutcome(*self.action, predicted_level=level + 20, mde=0.5, iterations=7)

        return plan


def _setup(settings: PlannerSettings | None = None, plans: Plans | None = None):
    clock = Clock()
    plans = plans or Plans()
    pc = PlannerCore(settings or PlannerSettings(), plans, clock)
    robot = RobotCore((1.5, 2.25), (0.1, 1.5), 5.0, clock)
    return clock, plans, pc, robot


def test_planner_waits_for_robot_target_and_a_fresh_level() -> None:
    clock, plans, pc, robot = _setup()
    assert pc.step()[0] is None and "robot's report" in pc.message
    pc.on_report(robot.report())
    clock.tick(0.1)
    pc.on_level(0.0, clock())
    assert pc.step()[0] is None and "target" in pc.message
    pc.on_target(50.0, clock())
    cmd, _ = pc.step()
    assert cmd is not None and cmd.stamp == clock() - 0.0 and cmd.pour == 1
    assert (cmd.alpha, cmd.d, cmd.level, cmd.episode) == (2.0, 0.5, 0.0, 0)
    assert plans.calls == [(50.0, 0)]
    # one decision per measurement, and nothing while the command is pending
    assert pc.step()[0] is None and pc.state == "commanded"
    pc.on_level(1.0, clock.tick(0.1))
    assert pc.step()[0] is None and pc.state == "commanded"


def test_planner_refuses_bad_input_and_holds_still() -> None:
    clock, plans, pc, robot = _setup()
    pc.on_report(robot.report())
    clock.tick(0.1)
    for value, stamp in ((math.nan, clock()), (10.0, clock() - 5.0), (300.0, clock())):
        pc.on_target(50.0, clock())
        ev = pc.on_level(value, stamp)
        assert ev and ev[0].level == WARN and "holding still" in ev[0].message
        assert pc.step()[0] is None
    pc.on_level(10.0, clock())
    ev = pc.on_target(150.0, clock())
    assert ev[0].level == WARN and "outside (0, 100)" in ev[0].message
    assert pc.target is None and pc.step()[0] is None
    assert "refused target" in pc.values()["last_refusal"]
    assert plans.levels == []
    # a refused level also forgets the valid one before it
    pc.on_target(50.0, clock())
    pc.on_level(10.0, clock())
    pc.on_level(math.nan, clock())
    assert pc.step()[0] is None
    ev = pc.on_bad_report("goal id 'x' is not of the form")
    assert pc.report is None and "refused robot report" in ev[0].message
    pc.on_level(10.0, clock())
    assert pc.step()[0] is None


def test_planner_needs_a_measurement_after_the_robots_last_report() -> None:
    clock, _, pc, robot = _setup()
    pc.on_report(robot.report())
    pc.on_target(50.0, clock.tick(0.05))
    pc.on_level(0.0, clock.tick(0.05))
    cmd, _ = pc.step()
    assert cmd is not None
    robot.accept(cmd.alpha, cmd.d, cmd.stamp)
    pc.on_report(robot.report())
    assert pc.pending is None and pc.step()[0] is None and pc.state == "executing"
    clock.tick(1.0)
    robot.finish(SUCCEEDED, "done")
    stale = clock() - 0.01  # taken during the pour, before its report
    pc.on_report(robot.report())
    pc.on_level(20.0, stale)
    assert pc.step()[0] is None and "after the robot's last report" in pc.message
    pc.on_level(21.0, clock.tick(0.1))
    cmd2, _ = pc.step()
    assert cmd2 is not None and cmd2.pour == 2 and cmd2.level == 21.0


def test_goal_reached_is_final_for_the_episode_and_target() -> None:
    clock, _, pc, robot = _setup()
    pc.on_report(robot.report())
    pc.on_target(50.0, clock.tick(0.05))
    pc.on_level(48.0, clock.tick(0.05))  # >= 47.5
    cmd, ev = pc.step()
    assert cmd is None and pc.state == "done" and "goal reached" in ev[0].message
    assert pc.values()["final_level"] == "48.0000"
    pc.on_level(47.0, clock.tick(0.1))  # measurement noise below the goal
    assert pc.step()[0] is None and pc.state == "done"
    pc.on_target(60.0, clock.tick(0.05))  # a new target continues the episode
    pc.on_level(47.0, clock.tick(0.05))
    assert pc.step()[0] is not None


def test_action_limit_and_faults_pause() -> None:
    clock, _, pc, robot = _setup(PlannerSettings(max_actions=1, max_rejections=2))
    pc.on_report(robot.report())
    pc.on_target(50.0, clock.tick(0.05))
    pc.on_level(0.0, clock.tick(0.05))
    cmd, _ = pc.step()
    robot.accept(cmd.alpha, cmd.d, cmd.stamp)
    robot.finish(SUCCEEDED, "ok")
    pc.on_report(robot.report())
    pc.on_level(20.0, clock.tick(0.1))
    assert pc.step()[0] is None and pc.state == "limit" and pc.diag_level == WARN
    # a new episode starts over, and a robot fault pauses it
    robot.reset()
    ev = pc.on_report(robot.report())
    assert "episode 1 started" in ev[0].message
    pc.on_level(0.0, clock.tick(0.1))
    assert pc.step()[0] is None and "predates its reset" in pc.message
    pc.on_target(50.0, clock.tick(0.01))
    pc.on_level(0.0, clock.tick(0.01))
    cmd, _ = pc.step()
    robot.accept(cmd.alpha, cmd.d, cmd.stamp)
    robot.finish(ABORTED, "protective stop")
    ev = pc.on_report(robot.report())
    assert ev[-1].level == ERROR
    pc.on_level(5.0, clock.tick(0.1))
    assert pc.step()[0] is None and pc.state == "paused" and "protective stop" in pc.message


def test_refusals_interruptions_and_timeouts() -> None:
    clock, _, pc, _ = _setup(PlannerSettings(max_rejections=2, command_timeout=2.0))
    robot = RobotCore((1.5, 1.75), (0.1, 1.5), 5.0, clock)  # narrower than the planner's
    pc.on_report(robot.report())
    pc.on_target(50.0, clock.tick(0.05))
    for _ in range(2):
        pc.on_level(0.0, clock.tick(0.1))
        cmd, _ = pc.step()
        assert cmd is not None
        with pytest.raises(InputRefused, match="outside the limits"):
            robot.accept(cmd.alpha, cmd.d, cmd.stamp)
        ev = pc.on_report(robot.report())
        assert "robot refused pour 1" in ev[0].message and pc.pending is None
    pc.on_level(0.0, clock.tick(0.1))
    assert pc.step()[0] is None and pc.state == "paused"
    # an interrupted pour is planned again; an unanswered command times out
    clock, _, pc, robot = _setup(PlannerSettings(command_timeout=2.0))
    pc.on_report(robot.report())
    pc.on_target(50.0, clock.tick(0.05))
    pc.on_level(0.0, clock.tick(0.05))
    cmd, _ = pc.step()
    robot.accept(cmd.alpha, cmd.d, cmd.stamp)
    assert robot.restarted()
    ev = pc.on_report(robot.report())
    assert "interrupted" in ev[0].message
    pc.on_level(0.0, clock.tick(0.1))
    cmd, _ = pc.step()
    assert cmd is not None and cmd.pour == 1
    clock.tick(2.5)
    pc.on_level(0.0, clock())
    cmd2, ev = pc.step()
    assert cmd2 is not None and "no answer from the robot" in ev[0].message


def test_planner_never_commands_outside_its_limits() -> None:
    s = PlannerSettings(alpha_max=1.75, d_max=0.5)
    assert s.alphas == (1.5, 1.75) and s.durations == (0.1, 0.2, 0.3, 0.4, 0.5)
    clock, _, pc, robot = _setup(s, Plans(alpha=2.0, d=0.5))
    pc.on_report(robot.report())
    pc.on_target(50.0, clock.tick(0.05))
    pc.on_level(0.0, clock.tick(0.05))
    cmd, ev = pc.step()
    assert cmd is None and ev[0].level == ERROR and "outside the limits" in ev[0].message
    # the real planner on the limited grid stays inside
    from uamcts.ros.planning import build_planner, build_task

    task = build_task(s, 50.0, model=LinearModel())
    assert set(map(tuple, task.actions)) <= {(a, d) for a in s.alphas for d in s.durations}
    planner = build_planner(replace(s, iterations=100, seconds=None), task, 0)
    action, _ = planner.plan(np.array([0.0]))
    assert s.within_limits(float(action[0]), float(action[1]))


def test_continuous_planner_plans_any_action_inside_its_limits() -> None:
    from uamcts.ros.planning import build_planner, build_task

    s = PlannerSettings(actions="continuous", alpha_min=1.6, alpha_max=1.9, d_max=0.55)
    task = build_task(s, 50.0, model=LinearModel())
    assert task.action_space.low == (1.6, 0.1) and task.action_space.high == (1.9, 0.55)
    planner = build_planner(replace(s, iterations=200, seconds=None), task, 0)
    for level in (0.0, 20.0):
        action, _ = planner.plan(np.array([level]))
        assert s.within_limits(float(action[0]), float(action[1]))
    with pytest.raises(ValueError, match="continuous actions need alpha_min < alpha_max"):
        PlannerSettings(actions="continuous", alpha_min=1.75, alpha_max=1.75)
    with pytest.raises(ValueError, match="actions must be one of grid, continuous"):
        PlannerSettings(actions="box")
    with pytest.raises(ValueError, match=r"k_action must be in \(0, 10000\]"):
        PlannerSettings(k_action=0)


def test_planner_settings_validation_and_params() -> None:
    with pytest.raises(ValueError, match="budget is required"):
        PlannerSettings(seconds=None, iterations=None)
    # 0 is no budget: refused with what to do instead (as everywhere in the package)
    with pytest.raises(ValueError, match=r"seconds must be > 0.*leave seconds unset"):
        PlannerSettings(seconds=0, iterations=100)
    with pytest.raises(ValueError, match="iterations must be >= 1"):
        PlannerSettings(iterations=0)
    with pytest.raises(ValueError, match="no grid action"):
        PlannerSettings(alpha_min=1.55, alpha_max=1.6)
    with pytest.raises(ValueError, match="planner must be one of"):
        PlannerSettings(planner="astar")
    with pytest.raises(ValueError, match="max_age"):
        PlannerSettings(max_age=0)
    with pytest.raises(ValueError, match="tolerance"):
        PlannerSettings(tolerance=0)
    defaults = PlannerSettings()
    assert (defaults.seconds, defaults.iterations, defaults.budget) == (0.5, None, "0.5 s")
    assert PlannerSettings(iterations=9).budget == "0.5 s or 9 iterations"

    def getter(params):
        return lambda name, default: params.get(name, default)

    # ~iterations alone is a pure iteration budget; neither: the default time budget
    s = PlannerSettings.from_params(getter({"planner": "mcts", "iterations": 50}))
    assert (s.planner, s.iterations, s.seconds, s.h) == ("mcts", 50, None, 10.0)
    s = PlannerSettings.from_params(getter({"iterations": 50, "seconds": 0.2}))
    assert (s.iterations, s.seconds) == (50, 0.2)
    assert PlannerSettings.from_params(getter({"tolerance": 4})).tolerance == 4.0
    assert PlannerSettings.from_params(getter({})) == defaults
    with pytest.raises(ValueError, match="seconds must be > 0"):
        PlannerSettings.from_params(getter({"seconds": 0}))


def test_the_old_tolerance_parameter_is_refused_by_name() -> None:
    params = {"c": 2.5}
    with pytest.raises(ValueError, match=r"^parameter ~c was renamed ~tolerance$"):
        PlannerSettings.from_params(lambda name, default: params.get(name, default))
    assert "c" not in PlannerSettings.names() and "tolerance" in PlannerSettings.names()


def test_plan_function_of_a_model_file(tmp_path) -> None:
    from uamcts.models.gp import GPModel
    from uamcts.pouring.data import make_paper_datasets
    from uamcts.ros.planning import load_model, make_plan_fn

    data = make_paper_datasets(0, sizes=(10,), n_test=1).train[10]
    path = tmp_path / "gp.json"
    GPModel(n_restarts_optimizer=0).fit(data.features(), data.targets()).save(path)
    s = PlannerSettings(model_file=str(path), iterations=50, seconds=None, d_max=1.0)
    assert isinstance(load_model(s), GPModel)
    out = make_plan_fn(s, 40.0, 0)(10.0)
    assert s.within_limits(out.alpha, out.d) and out.iterations == 50 and out.mde >= 0
    with pytest.raises(ValueError, match="cannot be read"):
        load_model(PlannerSettings(model_file=str(tmp_path / "missing.json")))


def test_the_planner_node_refuses_a_mixing_model(tmp_path) -> None:
    from uamcts.mixing.data import make_mixing_datasets
    from uamcts.mixing.model import PerOutputGP
    from uamcts.ros.planning import load_model

    train = make_mixing_datasets(0, sizes=(5,), n_test=1).train[5]
    path = PerOutputGP.fit(train.features, train.targets).save(tmp_path / "mix.json")
    with pytest.raises(ValueError, match=r"holds a model of 2 outputs .* pouring task's one level"):
        load_model(PlannerSettings(model_file=str(path)))


# -- the robot's bookkeeping -------------------------------------------------------------------
def test_robot_core_accepts_once_and_reports() -> None:
    clock = Clock()
    rc = RobotCore((1.5, 2.25), (0.1, 1.5), 5.0, clock)
    assert rc.report().current.pour == 0 and rc.n_pours == 0
    t = clock.tick(0.1)
    assert rc.accept(2.0, 0.5, t) == (2.0, 0.5) and rc.busy
    with pytest.raises(InputRefused, match="executing another"):
        rc.accept(2.0, 0.5, clock.tick(0.1))
    assert rc.refused is not None and rc.refused.pour == 1 and rc.busy
    with pytest.raises(InputRefused, match="while executing"):
        rc.reset()
    clock.tick(1.0)
    rc.finish(SUCCEEDED, "poured")
    assert rc.n_pours == 1 and not rc.busy
    with pytest.raises(InputRefused, match="before the robot's last report"):
        rc.accept(2.0, 0.5, t)  # the same command again: never executed twice
    assert [g.pour for g in rc.report().entries()] == [0, 1, 2]
    doc = rc.to_dict()
    other = RobotCore((1.5, 2.25), (0.1, 1.5), 5.0, clock)
    other.load(doc)
    assert other.report() == rc.report()
    with pytest.raises(ValueError):
        other.load({"episode": 1})
    rc.reset()
    assert rc.episode == 1 and rc.n_pours == 0 and rc.refused is None


# -- images and perception ---------------------------------------------------------------------
def test_image_conversion_roundtrip_and_broken_images() -> None:
    img = np.arange(4 * 5 * 3, dtype=np.uint8).reshape(4, 5, 3)
    h, w, enc, step, data = images.bgr_to_image_fields(img)
    assert (h, w, enc, step) == (4, 5, "bgr8", 15)
    assert np.array_equal(images.image_to_bgr(h, w, enc, step, data), img)
    rgb = images.image_to_bgr(h, w, "rgb8", step, data)
    assert np.array_equal(rgb, img[:, :, ::-1])
    padded = b"".join(data[i * 15 : (i + 1) * 15] + b"\0" for i in range(4))
    assert np.array_equal(images.image_to_bgr(4, 5, "bgr8", 16, padded), img)
    for args, reason in (
        ((4, 5, "bgr8", 15, data[:-1]), "bytes of data"),
        ((4, 5, "mono8", 15, data), "encoding 'mono8'"),
        ((4, 5, "bgr8", 10, data), "step 10"),
        ((0, 5, "bgr8", 15, b""), "empty"),
    ):
        with pytest.raises(InputRefused, match="broken image") as err:
            images.image_to_bgr(*args)
        assert reason in str(err.value)


class FakeMeter:
    def __init__(self) -> None:
        self.value: float | Exception = 40.0

    def measure(self, img: np.ndarray) -> float:
        if isinstance(self.value, Exception):
            raise self.value
        return self.value


def test_perception_pauses_instead_of_guessing() -> None:
    clock = Clock()
    meter = FakeMeter()
    pc = PerceptionCore(meter, no_liquid_grace=1.0)
    robot = RobotCore((1.5, 2.25), (0.1, 1.5), 5.0, clock)
    fields = images.bgr_to_image_fields(np.zeros((8, 8, 3), dtype=np.uint8))
    meter.value = NoLiquidFound("nothing")
    # no robot report yet: an empty view is not known to be an empty container; no level,
    # a warning while the report may be on its way, then the pause
    r = pc.process(*fields, clock.tick(0.1))
    assert r.level is None and r.diag_level == WARN and "no liquid found" in r.message
    r = pc.process(*fields, clock.tick(1.0))
    assert r.level is None and r.diag_level == ERROR and "no liquid found" in r.message
    pc.on_report(robot.report())
    r = pc.process(*fields, clock.tick(0.1))
    assert r.level == 0.0 and r.diag_level == OK  # right after the reset
    robot.accept(2.0, 0.5, clock())
    robot.restarted()  # an interrupted pour poured nothing: still known empty
    pc.on_report(robot.report())
    assert pc.process(*fields, clock.tick(0.1)).level == 0.0
    robot.accept(2.0, 0.5, clock.tick(0.1))
    robot.finish(SUCCEEDED, "poured")
    pc.on_report(robot.report())
    r = pc.process(*fields, clock.tick(0.1))
    assert r.level is None and r.diag_level == WARN and "no liquid found" in r.message
    r = pc.process(*fields, clock.tick(1.0))
    assert r.level is None and r.diag_level == ERROR and "no liquid found" in r.message
    meter.value = 130.0
    assert pc.process(*fields, clock()).level == 115.0  # clipped to the brim
    meter.value = ValueError("roi outside the image")
    r = pc.process(*fields, clock())
    assert r.level is None and "broken image: roi outside" in r.message
    r = pc.process(8, 8, "bgr8", 24, b"short", clock())
    assert r.level is None and "broken image" in r.message
    meter.value = 40.0
    assert pc.process(*fields, 0.0).level is None  # no stamp


def test_an_episode_opens_on_its_empty_container_without_a_pause() -> None:
    # The robot resets after a pour; the first image of the emptied container reaches the
    # perception before the robot's report of the reset (another topic). That image is
    # not a pause (a WARN, no level); once the report is in, the empty container reads 0 %.
    clock = Clock()
    meter = FakeMeter()
    pc = PerceptionCore(meter)
    robot = RobotCore((1.5, 2.25), (0.1, 1.5), 5.0, clock)
    robot.accept(2.0, 0.5, clock.tick(0.1))
    robot.finish(SUCCEEDED, "poured")
    pc.on_report(robot.report())
    meter.value = 40.0
    assert pc.process(*FIELDS, clock.tick(0.1)).level == 40.0
    robot.reset()
    reset_report = robot.report()  # still on its way
    meter.value = NoLiquidFound("nothing")
    first = pc.process(*FIELDS, clock.tick(0.05))
    assert first.level is None and first.diag_level == WARN, first
    assert "waiting for the robot's report" in first.message
    assert pc.overdue(clock.t + 0.1) is None
    pc.on_report(reset_report)
    r = pc.process(*FIELDS, clock.tick(0.2))
    assert (r.level, r.diag_level) == (0.0, OK) and "0 %" in r.message
    # and nothing pauses later on that first image
    assert pc.overdue(clock.t + 10.0) is None


def test_no_liquid_after_a_pour_pauses_even_without_another_image() -> None:
    clock = Clock()
    meter = FakeMeter()
    pc = PerceptionCore(meter, no_liquid_grace=1.0)
    robot = RobotCore((1.5, 2.25), (0.1, 1.5), 5.0, clock)
    robot.accept(2.0, 0.5, clock.tick(0.1))
    robot.finish(SUCCEEDED, "poured")
    pc.on_report(robot.report())
    meter.value = NoLiquidFound("nothing")
    stamp = clock.tick(0.1)
    assert pc.process(*FIELDS, stamp).diag_level == WARN
    assert pc.overdue(stamp + 0.5) is None
    late = pc.overdue(stamp + 1.0)  # the node's loop asks: no report explained it
    assert late is not None and late.level is None and late.diag_level == ERROR
    assert "no liquid found" in late.message
    assert pc.overdue(stamp + 2.0) is None  # said once
    meter.value = 30.0
    assert pc.process(*FIELDS, stamp + 2.5).level == 30.0


FIELDS = images.bgr_to_image_fields(np.zeros((8, 8, 3), dtype=np.uint8))


def test_perception_with_the_real_meter_and_camera() -> None:
    pytest.importorskip("cv2")
    from uamcts.pouring.camera import CameraSimulator, nominal_meter

    sim = CameraSimulator(None, seed=3)
    pc = PerceptionCore(nominal_meter())
    r = pc.process(*images.bgr_to_image_fields(sim.render(40.0)), 5.0)
    assert r.level is not None and abs(r.level - 40.0) < 3.0
    r = pc.process(*images.bgr_to_image_fields(sim.render(0.0)), 5.0)
    assert r.level is None and "no liquid found" in r.message
    # right after the reset the same empty container reads 0 %
    pc.on_report(RobotCore((1.5, 2.25), (0.1, 1.5), 5.0, Clock(6.0)).report())
    r = pc.process(*images.bgr_to_image_fields(sim.render(0.0)), 7.0)
    assert (r.level, r.diag_level) == (0.0, OK)


# -- ROS is optional ---------------------------------------------------------------------------
def test_the_package_imports_without_rospy() -> None:
    code = (
        "import sys, uamcts, uamcts.ros, uamcts.ros.protocol, uamcts.ros.settings, "
        "uamcts.ros.planner_core, uamcts.ros.robot_core, uamcts.ros.perception_core, "
        "uamcts.ros.images, uamcts.ros.client, uamcts.cli.ros_episode, "
        "uamcts.ros.planner_node, uamcts.ros.sim_robot_node, uamcts.ros.perception_node, "
        "uamcts.pouring.robot, uamcts.cli\n"
        "assert 'rospy' not in sys.modules, 'rospy imported'\n"
        "uamcts.cli.build_parser().parse_args(['ros-episode', '--target', '40'])\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr


def test_missing_ros_says_how_to_enable_it(monkeypatch, capsys) -> None:
    def fail():
        raise ImportError("No module named 'rospy'")

    monkeypatch.setattr(runtime, "_load", fail)
    monkeypatch.setattr(runtime, "_CACHE", [])
    monkeypatch.setenv("UAMCTS_ROS_PYTHONPATH", "")
    with pytest.raises(runtime.RosUnavailableError) as err:
        runtime.import_ros()
    text = str(err.value)
    assert "apt-get install" in text and "python3-rospy" in text and "ros-core" in text
    assert not runtime.ros_available()
    from uamcts.cli import main

    assert main(["ros-episode", "--target", "40"]) == 2
    assert "python3-rospy" in capsys.readouterr().err
    from uamcts.ros import perception_node, planner_node, sim_robot_node

    for node in (planner_node, sim_robot_node, perception_node):
        with pytest.raises(SystemExit) as exit_:
            node.main([])
        assert exit_.value.code == 2
        assert "apt-get install" in capsys.readouterr().err


def test_search_path_and_launch_environment(monkeypatch) -> None:
    monkeypatch.delenv("UAMCTS_ROS_PYTHONPATH", raising=False)
    assert runtime.ros_search_path() == ["/usr/lib/python3/dist-packages"]
    monkeypatch.setenv("UAMCTS_ROS_PYTHONPATH", f"/a{os.pathsep}/b")
    assert runtime.ros_search_path() == ["/a", "/b"]
    env = runtime.launch_environment({"ROS_PACKAGE_PATH": "/x"})
    assert env["ROS_PACKAGE_PATH"] == f"{runtime.launch_dir()}{os.pathsep}/x"
    assert env["ROS_IP"] == "127.0.0.1" and env["ROS_MASTER_URI"].startswith("http://127.0.0.1")
    assert env["UAMCTS_PYTHON"] == sys.executable
    kept = runtime.launch_environment({"ROS_HOSTNAME": "robot", "ROS_MASTER_URI": "http://m:1"})
    assert "ROS_IP" not in kept and kept["ROS_MASTER_URI"] == "http://m:1"


def test_episode_command_usage(capsys) -> None:
    from uamcts.cli import main

    assert main(["ros-episode", "--print-env"]) == 0
    out = capsys.readouterr().out
    assert "ROS_PACKAGE_PATH" in out and str(runtime.launch_dir()) in out
    assert main(["ros-episode", "--target", "120"]) == 2
    assert "target must be in (0, 100)" in capsys.readouterr().err
    assert main(["ros-episode", "--seconds", "0", "--iterations", "0"]) == 2
    capsys.readouterr()
    # --seconds 0 is refused, as by the other commands: no time limit is --iterations alone
    assert main(["ros-episode", "--seconds", "0"]) == 2
    assert "seconds must be > 0" in capsys.readouterr().err
    assert main(["ros-episode", "--tolerance", "0"]) == 2
    assert "tolerance must be" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["ros-episode", "--c", "3"])  # renamed --tolerance
    assert "--c" in capsys.readouterr().err


def test_episode_options_show_the_planner_defaults_and_names(capsys) -> None:
    from uamcts.cli import main
    from uamcts.engine.registry import planner_names

    with pytest.raises(SystemExit) as exit_:
        main(["ros-episode", "--help"])
    assert exit_.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    defaults = PlannerSettings()
    for opt in PLANNER_OPTIONS:
        assert opt.flag in text, opt.flag
    for name in ("h", "tau", "w", "max_actions", "seconds", "tolerance"):
        assert f"(planner default: {getattr(defaults, name):g})" in text, name
    assert "goal tolerance, % level" in text
    assert "{" + ",".join(planner_names()) + "}" in text
    import argparse

    from uamcts.cli.ros_episode import add_parser

    parser = add_parser(argparse.ArgumentParser().add_subparsers())
    assert all(a.help for a in parser._actions), [a.dest for a in parser._actions if not a.help]


def test_episode_options_are_planner_parameters_and_launch_arguments() -> None:
    """One table: option --NAME -> parameter ~NAME -> launch argument NAME, which sets the
    parameter only when given (so that the node's defaults apply)."""
    from uamcts.ros.launcher import launch_args

    names = PlannerSettings.names()
    launch = ET.parse(runtime.launch_file()).getroot()
    planner = next(n for n in launch.findall(".//node") if n.get("name") == "planner")
    params = {p.get("name"): p for p in planner.findall("param")}
    args = {a.get("name"): a for a in launch.findall("arg")}
    for opt in PLANNER_OPTIONS:
        assert opt.name in names and opt.name in args, opt.name
        assert args[opt.name].get("default") == "", opt.name
        assert params[opt.name].get("value") == f"$(arg {opt.name})"
        assert params[opt.name].get("unless") == f"$(eval arg('{opt.name}') == '')"
    for p in params.values():
        assert p.get("name") in names, p.get("name")
    ns = _namespace(ns="/x", iterations=200, tolerance=5.0, planner=None)
    assert launch_args(ns) == ["ns:=x", "iterations:=200", "tolerance:=5.0"]


def _namespace(**given):
    import argparse

    base = {o.name: None for o in PLANNER_OPTIONS}
    base.update(time_scale=None, seed=None, local=False, launch_arg=None)
    return argparse.Namespace(**{**base, **given})


def test_print_env_output_is_safe_to_eval(tmp_path, monkeypatch) -> None:
    """A path with shell syntax in it is printed quoted: eval-ing the output runs nothing
    and exports the paths unchanged."""
    from uamcts.ros import launcher

    evil = tmp_path / "$(touch PWNED)" / "it's `touch PWNED2`"
    monkeypatch.setattr(launcher, "launch_dir", lambda: evil / "launch")
    monkeypatch.setattr(sys, "executable", str(evil / "python"))
    text = launcher.print_env()
    env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "ROS_PACKAGE_PATH": "$(touch PWNED3)"}
    script = text + '\nprintf "%s\\n" "$ROS_PACKAGE_PATH" "$UAMCTS_PYTHON" "$ROS_IP"'
    r = subprocess.run(
        ["bash", "-c", script], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=30
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == [
        f"{evil / 'launch'}:$(touch PWNED3)",
        str(evil / "python"),
        "127.0.0.1",
    ]
    assert not list(tmp_path.rglob("PWNED*")), list(tmp_path.rglob("*"))


# -- the launch package and the documentation --------------------------------------------------
def test_launch_package_files() -> None:
    pkg = ET.parse(runtime.launch_dir() / "package.xml").getroot()
    assert pkg.findtext("name") == runtime.LAUNCH_PACKAGE
    launch = ET.parse(runtime.launch_file()).getroot()
    nodes = launch.findall(".//node")
    assert {n.get("name") for n in nodes} == {"sim_robot", "perception", "planner"}
    for n in nodes:
        exe = runtime.launch_dir() / "nodes" / n.get("type")
        assert n.get("pkg") == runtime.LAUNCH_PACKAGE and os.access(exe, os.X_OK), exe
        module = exe.read_text().split("from ")[1].split(" import")[0]
        assert callable(__import__(module, fromlist=["main"]).main)


def test_docs_table_names_every_topic_and_parameter() -> None:
    text = DOCS.read_text()
    table = [line for line in text.splitlines() if line.startswith("| ")]
    body = "\n".join(table)
    for topic in (
        protocol.TARGET_TOPIC,
        protocol.LEVEL_TOPIC,
        protocol.COMMAND_TOPIC,
        protocol.STATUS_TOPIC,
        protocol.IMAGE_TOPIC,
        protocol.JOINT_TOPIC,
        protocol.DIAGNOSTICS_TOPIC,
        "~reset",
        "~ground_truth",
    ):
        assert f"`{topic}`" in body, topic
    for name in PlannerSettings.names():
        assert f"`~{name}`" in body, name
    launch = ET.parse(runtime.launch_file()).getroot()
    for param in launch.findall(".//param"):
        assert f"`~{param.get('name')}`" in body, param.get("name")
    for arg in launch.findall("arg"):
        assert f"`{arg.get('name')}`" in text, arg.get("name")


def test_docs_table_shows_the_planner_defaults() -> None:
    import re

    defaults = PlannerSettings()
    checked = set()
    for line in DOCS.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 6 or cells[3] != "planner" or not cells[1].startswith("param"):
            continue
        names = re.findall(r"`~(\w+)`", cells[0])
        shown = re.findall(r"`([^`]*)`", cells[2]) or [cells[2]]
        for name, text in zip(names, shown, strict=True):
            if name not in PlannerSettings.names():
                continue  # set by the node itself, not a setting
            value = getattr(defaults, name)
            if value is None:
                assert text == "unset", name
            elif isinstance(value, str):
                assert text.strip('"') == value, name
            else:
                assert float(text) == pytest.approx(value, abs=1e-3), name
            checked.add(name)
    assert checked == set(PlannerSettings.names())


def test_episode_progress_prints_a_pour_after_the_end_of_the_one_before(capsys):
    """The planner may send pour 2 before the robot's report of pour 1's end reaches the
    episode: pour 2's line waits for that end (or for a grace period), so the lines
    read in the order things happened; at the end of an episode nothing stays held."""
    import argparse

    from uamcts.ros.watcher import Progress, Seen

    def seen(cmds, reports, plans):
        return Seen(commands=list(cmds), reports=list(reports), plans=dict(plans))

    args = argparse.Namespace(json=False)
    progress = Progress(args, 1)
    reset = GoalReport(1, 0, SUCCEEDED, "reset", 1.0)
    cmd1, cmd2 = (10.0, 1.75, 0.5), (20.0, 2.0, 0.3)
    plans = {
        "10.0": {"command_pour": "1", "level_before": "0.0", "predicted_level": "17.0"},
        "20.0": {"command_pour": "2", "level_before": "21.5", "predicted_level": "42.0"},
    }
    active1 = RobotReport(11.0, reset, GoalReport(1, 1, ACTIVE, "executing", 10.0))
    done1 = RobotReport(15.0, reset, GoalReport(1, 1, SUCCEEDED, "poured 108 ml", 10.0))
    progress.update(seen([cmd1], [active1], plans))
    # pour 2's command and plan arrive before the report that pour 1 is done
    progress.update(seen([cmd1, cmd2], [active1], plans))
    out = capsys.readouterr().out.splitlines()
    assert [line.split(":")[0] for line in out] == ["  pour 1"]
    progress.update(seen([cmd1, cmd2], [active1, done1], plans))
    out = capsys.readouterr().out.splitlines()
    assert [line.split(":")[0] for line in out] == ["  pour 1 done", "  pour 2"]
    # a command whose predecessor never reports an end is printed at the episode's end
    cmd3 = (30.0, 2.25, 0.9)
    plans["30.0"] = {"command_pour": "3", "level_before": "44.0", "predicted_level": "78.0"}
    progress.update(seen([cmd1, cmd2, cmd3], [active1, done1], plans))
    assert capsys.readouterr().out == ""
    progress.flush(seen([cmd1, cmd2, cmd3], [active1, done1], plans))
    assert capsys.readouterr().out.startswith("  pour 3: from level 44.00 %")


# roslaunch's output as it prints it (colour codes included) when the planner node cannot
# load its model
FATAL_LAUNCH_OUTPUT = [
    "\x1b[1mprocess[uamcts/planner-4]: started with pid [8401]\x1b[0m",
    "[FATAL] [1797635061.250252]: cannot load the model: model_file 'x.json' cannot be read",
    "\x1b[31m[uamcts/planner-4] process has died [pid 8401, exit code 2, cmd python "
    "planner_node __name:=planner].",
    "log file: /tmp/log/uamcts-planner-4*.log\x1b[0m",
]


def test_a_launched_nodes_fatal_error_is_one_line_at_once() -> None:
    from uamcts.ros.launcher import FATAL_GRACE_S, LaunchWatch

    clock = Clock()
    watch = LaunchWatch(clock=clock)
    watch.feed(FATAL_LAUNCH_OUTPUT[0])
    assert watch.failure() is None
    watch.feed(FATAL_LAUNCH_OUTPUT[1])
    assert watch.failure() is None  # a moment for the line that names the node
    for line in FATAL_LAUNCH_OUTPUT[2:]:
        watch.feed(line)
    assert watch.failure() == (
        "the node /uamcts/planner stopped (exit code 2): cannot load the model: "
        "model_file 'x.json' cannot be read"
    )
    # a fatal line alone is a failure too, a moment later
    alone = LaunchWatch(clock=clock)
    alone.feed(FATAL_LAUNCH_OUTPUT[1])
    clock.tick(FATAL_GRACE_S)
    assert alone.failure() == (
        "a launched node stopped: cannot load the model: model_file 'x.json' cannot be read"
    )


def test_a_node_that_dies_is_a_failure_unless_it_respawns() -> None:
    from uamcts.ros.launcher import LaunchWatch

    died = "[uamcts/sim_robot-2] process has died [pid 7, exit code -9, cmd python x]."
    watch = LaunchWatch()
    watch.feed(died)
    assert watch.failure() == "the node /uamcts/sim_robot stopped (exit code -9)"
    respawned = LaunchWatch(respawn=True)
    respawned.feed(died)
    assert respawned.failure() is None
    clean = LaunchWatch()
    clean.feed("[uamcts/sim_robot-2] process has died [pid 7, exit code 0, cmd python x].")
    assert clean.failure() is None
    gone = LaunchWatch()
    gone.feed("RLException: unused args [nope] for include of [sim_loop.launch]")
    gone.exited(1)
    assert gone.failure() == (
        "roslaunch stopped (exit code 1): RLException: unused args [nope] for include of "
        "[sim_loop.launch]"
    )


def test_launch_refuses_a_missing_model_file_before_starting(tmp_path, monkeypatch, capsys) -> None:
    import argparse

    from uamcts.cli import build_parser, main
    from uamcts.cli.ros_episode import _check

    missing = tmp_path / "nope.json"
    assert main(["ros-episode", "--launch", "--model-file", str(missing)]) == 2
    err = capsys.readouterr().err
    assert err == f"uamcts: error: --model-file {str(missing)!r} does not exist\n"
    # a relative model file goes to the launched nodes (started in ROS_HOME) absolute
    (tmp_path / "gp.json").write_text("{}")
    monkeypatch.chdir(tmp_path)
    args = build_parser().parse_args(["ros-episode", "--launch", "--model-file", "gp.json"])
    assert isinstance(args, argparse.Namespace)
    _check(args)
    assert args.model_file == str(tmp_path / "gp.json")
    for name in ("oracle",):  # a model name, not a file: as it is
        args = build_parser().parse_args(["ros-episode", "--launch", "--model-file", name])
        _check(args)
        assert args.model_file == name


def test_the_node_sets_every_planner_parameter() -> None:
    """Every parameter of ``PlannerConfig`` but the tree's keeping is a node parameter,
    checked with the planner's range and passed to the planner."""
    from uamcts.engine.config import PlannerConfig
    from uamcts.ros.planning import build_planner, build_task

    assert set(PlannerConfig.parameter_names()) - {"keep_tree"} <= set(PlannerSettings.names())
    s = PlannerSettings.from_values({"max_depth": 7, "n_rollouts": 3, "gamma": 0.5})
    planner = build_planner(s, build_task(s, 50.0, model=LinearModel()), 0)
    cfg = planner.config
    assert (cfg.max_depth, cfg.n_rollouts, cfg.gamma) == (7, 3, 0.5)
    for name, value, words in (
        ("gamma", 0, "gamma must be in (0, 1]"),
        ("n_rollouts", 0, "n_rollouts must be an integer >= 1"),
        ("max_depth", 0, "max_depth must be an integer >= 1"),
    ):
        with pytest.raises(ValueError, match=words.replace("(", r"\(").replace("]", r"\]")):
            PlannerSettings.from_values({name: value})
