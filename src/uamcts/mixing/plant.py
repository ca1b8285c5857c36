"""The simulated mixing plant: two pouring bottles, water and a dye concentrate, one receiver.

Each bottle is a :class:`~uamcts.pouring.plant.PouringPlant` (the same geometry, retention,
weir and glug flow, ramps and per-pour noise); the receiver is the water bottle's
``PlantConfig.receiver``. The plant keeps the volume of water and of concentrate the
receiver holds and reports the measured level (the pouring plant's level noise) and the
measured dye concentration (a direct measurement with Gaussian noise of
``concentration_noise_std``, or an optional concentration sensor such as the camera's,
:func:`uamcts.mixing.camera.camera_concentration_sensor`; ``docs/mixing.md``). All the
plant's randomness comes from one explicit generator, shared by both bottles; a sensor
has its own.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from uamcts._params import check_fields, setting
from uamcts._validation import check_int
from uamcts.pouring.plant import PlantConfig, PouringPlant, SeedLike, make_rng

__all__ = [
    "BOTTLES",
    "EmptyBottleError",
    "MixingPlant",
    "MixingPlantConfig",
    "MixingPourResult",
]

#: The bottle names, by index: an action's first component.
BOTTLES: tuple[str, str] = ("water", "dye")


class EmptyBottleError(ValueError):
    """A pour was asked of a bottle that cannot pour at any allowed tilt."""


@dataclass(frozen=True)
class MixingPlantConfig:
    """Parameters of the mixing plant (``docs/mixing.md``).

    Attributes:
        water, dye: the two bottles' :class:`PlantConfig` (the receiver, the level
            noise and ``noise`` are read from ``water``; ``dye.receiver`` must equal it).
        concentrate: the dye concentration of the concentrate bottle, in g/l, in
            ``(0, 1000]``; default 10 g/l. The receiver's concentration lies in
            ``[0, concentrate]``.
        concentration_noise_std: standard deviation of the direct concentration
            measurement in g/l, in ``[0, concentrate]``; default 0.1 g/l (1 % of the
            concentrate, as the level's 1 % of its scale).
    """

    water: PlantConfig = field(default_factory=PlantConfig)
    dye: PlantConfig = field(default_factory=PlantConfig)
    concentrate: float = setting(10.0, low=0.0, high=1000.0, low_open=True)
    concentration_noise_std: float = setting(0.1, low=0.0, high=lambda c: c.concentrate)

    def __post_init__(self) -> None:
        for name in BOTTLES:
            if not isinstance(getattr(self, name), PlantConfig):
                raise TypeError(f"{name} must be a PlantConfig, got {getattr(self, name)!r}")
        if self.dye.receiver != self.water.receiver:
            raise ValueError("dye.receiver must equal water.receiver (both pour into one)")
        check_fields(self, store=True)

    def bottle(self, index: int) -> PlantConfig:
        """The :class:`PlantConfig` of bottle ``index`` (0 water, 1 dye)."""
        return self.dye if check_int("bottle", index, low=0, high=1) else self.water


@dataclass(frozen=True)
class MixingPourResult:
    """One executed pour: what a planner may see (the measured level and concentration)
    and the experimenter's log (true values, volumes)."""

    bottle: int
    alpha: float
    d: float
    measured_level_pct: float
    measured_concentration: float
    true_level_pct: float
    true_concentration: float
    poured_ml: float
    spilled_ml: float


class MixingPlant:
    """Two bottles pouring into one receiver. Construction leaves the plant reset (full
    bottles, empty receiver).

    :meth:`pour` from a bottle that holds no more than its retained volume at the highest
    allowed tilt (it can pour nothing at any tilt) raises :class:`EmptyBottleError` before
    anything changes; :meth:`is_empty` tells beforehand.

    ``concentration_sensor(true_level_pct, true_concentration) -> g/l``, when given, replaces
    the direct concentration measurement (the level keeps its own); it owns its randomness.
    """

    def __init__(
        self,
        config: MixingPlantConfig | None = None,
        seed: SeedLike = None,
        *,
        concentration_sensor: Callable[[float, float], float] | None = None,
    ) -> None:
        if config is None:
            config = MixingPlantConfig()
        if not isinstance(config, MixingPlantConfig):
            raise TypeError(f"config must be a MixingPlantConfig, got {config!r}")
        if concentration_sensor is not None and not callable(concentration_sensor):
            raise TypeError(
                f"concentration_sensor must be None or a callable, got {concentration_sensor!r}"
            )
        self._sensor = concentration_sensor
        self._config = config
        self._rng = make_rng(seed)
        self._bottles = [PouringPlant(config.bottle(i), seed=self._rng) for i in range(2)]
        self._water_ml = 0.0
        self._dye_ml = 0.0
        self._spilled_ml = 0.0

    @property
    def config(self) -> MixingPlantConfig:
        return self._config

    @property
    def rng(self) -> np.random.Generator:
        return self._rng

    @property
    def received_ml(self) -> tuple[float, float]:
        """The receiver's content ``(water ml, concentrate ml)`` (hidden state)."""
        return (self._water_ml, self._dye_ml)

    def bottle_ml(self, index: int) -> float:
        """The volume left in bottle ``index`` (hidden state)."""
        return self._bottles[check_int("bottle", index, low=0, high=1)].state.bottle_ml

    def is_empty(self, index: int) -> bool:
        """Whether bottle ``index`` cannot pour at any allowed tilt."""
        plant = self._bottles[check_int("bottle", index, low=0, high=1)]
        return not plant.can_pour(plant.config.alpha_max)

    def reset(self, seed: SeedLike = None) -> tuple[float, float]:
        """Full bottles, empty receiver; returns the measured ``(level, concentration)``.
        ``seed`` re-seeds the plant's generator, not a concentration sensor's."""
        if seed is not None:
            self._rng = make_rng(seed)
            self._bottles = [PouringPlant(self._config.bottle(i), seed=self._rng) for i in range(2)]
        for plant in self._bottles:
            plant.restore(plant.config.initial_volume_ml, 0.0)
        self._water_ml = self._dye_ml = self._spilled_ml = 0.0
        return self.measure()

    def true_state(self) -> tuple[float, float]:
        """The true ``(level %, concentration g/l)``; concentration 0 in an empty receiver."""
        total = self._water_ml + self._dye_ml
        level = float(self._config.water.receiver.level_pct(total))
        conc = self._config.concentrate * self._dye_ml / total if total > 0.0 else 0.0
        return level, conc

    def measure(self) -> tuple[float, float]:
        """Fresh measurements of the level (clipped to ``[0, brim]``) and of the
        concentration (clipped to ``[0, concentrate]``); exact when ``water.noise`` is off
        and no sensor is given. With a ``concentration_sensor`` the concentration is its
        reading of the true state; the plant's generator draws the same numbers either
        way, so that the pours of a seed do not depend on how the concentration is read."""
        true_level, conc = self.true_state()
        level = true_level
        cfg = self._config
        if cfg.water.noise:
            z = self._rng.standard_normal(2)
            level += cfg.water.level_noise_std_pct * float(z[0])
            if self._sensor is None:
                conc += cfg.concentration_noise_std * float(z[1])
        brim = cfg.water.receiver.brim_level_pct
        if self._sensor is not None:
            conc = float(self._sensor(min(true_level, brim), min(conc, cfg.concentrate)))
        return float(min(max(level, 0.0), brim)), float(min(max(conc, 0.0), cfg.concentrate))

    def pour(self, bottle: int, alpha: float, d: float) -> MixingPourResult:
        """Pour ``(alpha, d)`` from bottle ``bottle`` (0 water, 1 dye) into the receiver.

        The action is checked first and a pour from an empty bottle raises
        :class:`EmptyBottleError`; neither changes the state or draws a random number."""
        b = check_int("bottle", bottle, low=0, high=1)
        plant = self._bottles[b]
        alpha_c, d_c = plant.check_action(alpha, d)
        if self.is_empty(b):
            raise EmptyBottleError(
                f"bottle {b} ({BOTTLES[b]}) is empty: it holds {self.bottle_ml(b):.1f} ml, no "
                f"more than it retains at alpha_max={plant.config.alpha_max:g} rad"
            )
        poured = plant.pour(alpha_c, d_c).poured_ml
        plant.restore(plant.state.bottle_ml, 0.0)  # the receiver's content is kept here
        water, dye = self._water_ml, self._dye_ml
        if b == 0:
            water += poured
        else:
            dye += poured
        total = water + dye
        capacity = self._config.water.receiver.capacity_ml
        spilled = max(total - capacity, 0.0)
        if spilled > 0.0:  # the overflow carries the mixture away
            keep = capacity / total
            water, dye = water * keep, dye * keep
        self._water_ml, self._dye_ml = water, dye
        self._spilled_ml += spilled
        level, conc = self.true_state()
        m_level, m_conc = self.measure()
        return MixingPourResult(b, alpha_c, d_c, m_level, m_conc, level, conc, poured, spilled)
