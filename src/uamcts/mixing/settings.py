"""The mixing task of a reproduction: its settings and its registry entry.

:class:`MixingSettings` holds the settings of ``uamcts reproduce`` that only the task
reads: the pouring task's (the level's tolerance and targets, the plant of the two
bottles) and the concentration's tolerance and the inflation direction
(``docs/mixing.md``). :data:`MIXING_TASK` is what the task registry knows of it; its
study code is :mod:`uamcts.mixing.study`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from uamcts._params import setting
from uamcts._validation import check_real
from uamcts.engine.registry import get_planner_spec
from uamcts.mixing.plant import MixingPlantConfig
from uamcts.mixing.problem import MIXING_MDE_KINDS, MixingProblemConfig, check_inflation_signs
from uamcts.pouring.settings import PouringSettings
from uamcts.study.tasks import TaskSpec

__all__ = ["MIXING_TASK", "MixingSettings"]


@dataclass(frozen=True)
class MixingSettings(PouringSettings):
    """The mixing task's settings (defaults:
    :class:`~uamcts.mixing.problem.MixingProblemConfig`)."""

    carried: ClassVar[dict[str, Any]] = {}

    tolerance_y: float = setting(
        MixingProblemConfig.tolerance_y,
        help="--task mixing: half width of the concentration's goal, g/l",
    )
    inflation_signs: tuple[int, int] | None = setting(
        None,
        help="--task mixing: the direction MCTS-inflated pushes the level and the "
        "concentration, each -1, 0 or 1 (docs/mixing.md); required with mcts-inflated",
        kind=int,
        nargs=2,
        metavar=("S_LEVEL", "S_CONC"),
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        top = MixingPlantConfig.concentrate  # the concentrate of the study's plant
        check_real("tolerance_y", self.tolerance_y, low=0.0, high=top, low_open=True)
        object.__setattr__(self, "inflation_signs", check_inflation_signs(self.inflation_signs))

    def check(self, run: Any) -> None:
        inflated = [p for p in run.planners if "w" in get_planner_spec(p).reads]
        if inflated and self.inflation_signs is None:
            raise ValueError(
                f"inflation_signs must be given for planner {inflated[0]} on task 'mixing': "
                "(s_level, s_concentration), each -1, 0 or 1, the direction it inflates each "
                f"component (docs/mixing.md); or leave {inflated[0]} out of planners"
            )


MIXING_TASK = TaskSpec(
    name="mixing",
    help="two bottles (water, dye concentrate), a target level and concentration",
    default_model="mixing-gp",
    mde_kinds=MIXING_MDE_KINDS,
    action_kinds=("grid",),
    measures=("direct", "camera"),
    knob=False,
    runner="uamcts.mixing.study:MIXING",
    settings=MixingSettings,
    record="uamcts.mixing.episode:MixingEpisodeResult",
)
