"""Named plants: the simulated plant's calibrations, selectable by name (``--plant``).

A named plant is a :class:`~uamcts.pouring.plant_config.PlantConfig` with a name, a one-line
description and the evidence its parameters answer to (``docs/plant.md``, "Named
plants"). The commands that simulate pours (``table1``, ``calibrate``, ``reproduce``,
``sweep``, ``tune``, ``knob``, ``plants``) take ``--plant NAME``; the data sets, the
episodes and the oracle of a run all come from that plant. A plugin adds its own with
:func:`register_plant`.

The built-in plants:

- ``table1``: the calibration against the paper's Table I alone (the
  :class:`PlantConfig` defaults, 10 % pour-to-pour variability); the plant of every
  result before named plants existed, so it is the default.
- ``table1-low`` and ``table1-steady``: the same plant with its pour-to-pour variability
  (the relative spreads of the discharge coefficient and the glug cap, the tilt error,
  the onset jitter) at 30 % of ``table1``'s and at zero; the 1 % level measurement is
  kept. They are the noise levels of the MDE-quality study (``uamcts knob``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from uamcts._registry import Registry
from uamcts._validation import plain
from uamcts.pouring.plant_config import PlantConfig

__all__ = [
    "DEFAULT_PLANT",
    "PLANTS",
    "PlantSpec",
    "get_plant",
    "plant_config",
    "plant_names",
    "register_plant",
    "unregister_plant",
    "with_variability",
]

DEFAULT_PLANT = "table1"
"""The plant of a command without ``--plant``."""

#: The fields that make one pour differ from the next (not the measurement noise).
VARIABILITY_FIELDS = (
    "discharge_rel_std",
    "glug_cap_rel_std",
    "alpha_std_rad",
    "onset_delay_jitter_s",
)


@dataclass(frozen=True)
class PlantSpec:
    """A named plant.

    Attributes:
        name: the name ``--plant`` takes.
        help: one line for ``--help`` and ``uamcts plants``.
        config: the plant's configuration.
        evidence: one line per calibrated parameter: the parameter and the evidence it
            answers to (printed by ``uamcts plants``).
    """

    name: str
    help: str
    config: PlantConfig
    evidence: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name or self.name != self.name.strip():
            raise ValueError(f"plant name must be a non-empty, unpadded string, got {self.name!r}")
        if not isinstance(self.help, str) or not self.help or "\n" in self.help:
            raise ValueError(f"plant {self.name!r}: help must be one non-empty line")
        if not isinstance(self.config, PlantConfig):
            raise TypeError(f"plant {self.name!r}: config must be a PlantConfig")


#: The named plants; the built-in ones are registered below.
PLANTS: Registry[PlantSpec] = Registry("plant", PlantSpec)
#: Add a plant (registering the same spec again does nothing).
register_plant = PLANTS.register
#: Remove a plant and return its spec.
unregister_plant = PLANTS.unregister
#: The plant names: the built-in ones, then the others in registration order.
plant_names = PLANTS.names
#: The plant called ``name``; an unknown name raises :class:`ValueError` naming ``what``.
get_plant = PLANTS.get


def plant_config(name: str = DEFAULT_PLANT, what: str = "plant") -> PlantConfig:
    """The configuration of the plant called ``name``."""
    return get_plant(name, what).config


def with_variability(config: PlantConfig, scale: float) -> PlantConfig:
    """``config`` with every pour-to-pour spread (:data:`VARIABILITY_FIELDS`) multiplied by
    ``scale`` in ``[0, 1]``; the measurement noise is left as it is."""
    if not 0.0 <= scale <= 1.0:
        raise ValueError(f"scale must be in [0, 1], got {plain(scale)}")
    return replace(config, **{f: scale * getattr(config, f) for f in VARIABILITY_FIELDS})


_TABLE1 = PlantConfig()
_TABLE1_EVIDENCE = (
    "level_noise_std_pct 1.0: the camera's accuracy of about 1 % (Sec. V-B)",
    "discharge_rel_std, glug_cap_rel_std 0.10: the GP test MSEs of Table I "
    "(5 % gave less than half of them)",
    "geometry, tilt speed, flow: physics of a 750 ml Bordeaux bottle (docs/plant.md)",
)
register_plant(
    PlantSpec(
        "table1",
        "calibrated against Table I alone: 10 % pour-to-pour variability (the default)",
        _TABLE1,
        _TABLE1_EVIDENCE,
    )
)
register_plant(
    PlantSpec(
        "table1-low",
        "table1 with 30 % of its pour-to-pour variability (3 % flow spread)",
        with_variability(_TABLE1, 0.3),
        ("every pour-to-pour spread at 30 % of table1's; a noise level of the knob study",),
    )
)
register_plant(
    PlantSpec(
        "table1-steady",
        "table1 without pour-to-pour variability (the 1 % measurement noise stays)",
        with_variability(_TABLE1, 0.0),
        ("every pour-to-pour spread 0; a noise level of the knob study",),
    )
)
