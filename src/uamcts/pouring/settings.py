"""The pouring task of a reproduction: its settings and its registry entry.

:class:`PouringSettings` holds the settings of ``uamcts reproduce`` that only the task
reads (eq. 8-9's tolerance, depth and reward, the targets' range, the plant); its
fields declare their options. :data:`POURING_TASK` is what the task registry
(:mod:`uamcts.study.tasks`) knows of it; its study code is
:mod:`uamcts.pouring.study`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from uamcts._params import setting
from uamcts._validation import check_real
from uamcts.pouring.plants import DEFAULT_PLANT, get_plant, plant_names
from uamcts.pouring.problem import (
    ACTION_KINDS,
    MDE_KINDS,
    REWARDS,
    X_REF_RANGE,
    PouringProblemConfig,
)
from uamcts.study.tasks import DEFAULT_TASK, TaskSettings, TaskSpec

__all__ = ["POURING_TASK", "PouringSettings"]


@dataclass(frozen=True)
class PouringSettings(TaskSettings):
    """The pouring task's settings (defaults:
    :class:`~uamcts.pouring.problem.PouringProblemConfig`)."""

    #: The mixing task's fields, which a pouring ``settings.json`` holds at their defaults.
    carried: ClassVar[dict[str, Any]] = {"tolerance_y": 0.25, "inflation_signs": None}

    tolerance: float = setting(
        PouringProblemConfig.tolerance,
        help="the goal tolerance c of eq. 8-9: half width of the level's goal, %% level",
        low=0.0,
        high=50.0,
        low_open=True,
    )
    n_max: int = setting(
        PouringProblemConfig.n_max,
        help="N_max of eq. 9: the depth after which every transition is terminal",
        integer=True,
        low=0,
    )
    x_ref_low: float = setting(
        X_REF_RANGE[0],
        help="the lowest target level, %% (targets are uniform in [low, high))",
        low=0.0,
        high=100.0,
        low_open=True,
    )
    x_ref_high: float = setting(
        X_REF_RANGE[1], help="the highest target level, %% (above --x-ref-low, below 100)"
    )
    reward: str = setting(
        PouringProblemConfig.reward, help="reward of eq. 8", choices=lambda: REWARDS
    )
    plant: str = setting(
        DEFAULT_PLANT,
        help=lambda: (
            "the simulated plant: "
            + "; ".join(f"{n}: {get_plant(n).help}" for n in plant_names()).replace("%", "%%")
        ),
        choices=plant_names,
        metavar="NAME",
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        check_real("x_ref_high", self.x_ref_high, low=self.x_ref_low, high=100.0, high_open=True)
        get_plant(self.plant, "plant")
        if self.reward not in REWARDS:
            raise ValueError(f"reward must be one of {', '.join(REWARDS)}; got {self.reward!r}")


POURING_TASK = TaskSpec(
    name=DEFAULT_TASK,
    help="the paper's task: one bottle, a target level",
    default_model="gp",
    mde_kinds=MDE_KINDS,
    action_kinds=ACTION_KINDS,
    measures=("direct", "camera"),
    knob=True,
    runner="uamcts.pouring.study:POURING",
    settings=PouringSettings,
    record="uamcts.pouring.episode:EpisodeResult",
)
