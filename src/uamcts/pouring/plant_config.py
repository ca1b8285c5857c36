"""The simulated plant's configuration, its action grid and its seeds (``docs/plant.md``)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from uamcts._params import check_fields, setting
from uamcts._validation import plain
from uamcts.pouring.containers import (
    Container,
    ReceivingContainer,
    bordeaux_bottle,
    default_receiver,
)

__all__ = [
    "DEFAULT_ALPHA_GRID",
    "DEFAULT_D_GRID",
    "PlantConfig",
    "SeedLike",
    "default_action_grid",
    "default_alpha_grid",
    "default_d_grid",
    "make_rng",
]

SeedLike = int | np.random.Generator | np.random.SeedSequence | None
"""What a seed may be: ``None`` (fresh OS entropy), an int, a SeedSequence or a Generator
(used as is). The global numpy RNG is never used."""

DEFAULT_ALPHA_GRID: tuple[float, ...] = (1.5, 1.75, 2.0, 2.25)
"""Recommended tilts (rad), step 0.25 rad (paper Sec. V-A). 1.5 rad pours only while the
bottle holds more than ``V_ret(1.5) ~ 432 ml`` (levels up to ~60 %) and saturates there; 1.75
rad and beyond empty the bottle if held long enough. 1.25 rad would not pour from a full
bottle (its critical angle is 1.27 rad)."""

DEFAULT_D_GRID: tuple[float, ...] = tuple(round(0.1 * k, 1) for k in range(1, 16))
"""Recommended hold durations (s): 0.1 s to 1.5 s in steps of 0.1 s (paper Sec. V-A)."""


def default_alpha_grid() -> np.ndarray:
    """The recommended tilt grid (rad) as an array, see :data:`DEFAULT_ALPHA_GRID`."""
    return np.asarray(DEFAULT_ALPHA_GRID, dtype=np.float64)


def default_d_grid() -> np.ndarray:
    """The recommended hold-duration grid (s) as an array, see :data:`DEFAULT_D_GRID`."""
    return np.asarray(DEFAULT_D_GRID, dtype=np.float64)


def default_action_grid() -> np.ndarray:
    """All grid actions as rows ``(alpha, d)``, alpha-major, shape ``(n_alpha * n_d, 2)``."""
    a, d = np.meshgrid(default_alpha_grid(), default_d_grid(), indexing="ij")
    return np.column_stack([a.ravel(), d.ravel()])


def make_rng(seed: SeedLike) -> np.random.Generator:
    """An explicit :class:`numpy.random.Generator` from ``seed`` (a Generator is returned as
    is). Never touches the global numpy RNG."""
    if isinstance(seed, np.random.Generator):
        return seed
    if seed is not None and not isinstance(seed, np.random.SeedSequence):
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
            raise TypeError(
                f"seed must be None, an int, a numpy SeedSequence or a numpy Generator, "
                f"got {plain(seed)}"
            )
        if seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {plain(seed)}")
    return np.random.default_rng(seed)


@dataclass(frozen=True)
class PlantConfig:
    """Parameters of the simulated plant; the defaults are the documented calibration
    (``docs/plant.md``). Every field is validated on construction.

    Attributes
    ----------
    bottle:
        The pouring container, default :func:`~uamcts.pouring.containers.bordeaux_bottle`.
    receiver:
        The receiving container, default a cylinder of 40 mm radius whose 100 % mark is at
        100 mm (502.7 ml, brim at 115 %).
    initial_volume_ml:
        Liquid in the bottle at reset, in ``(0, brim volume]``; default 750 ml.
    angular_speed_rad_s:
        Wrist speed of the ramps, in ``[0.1, 3]`` rad/s (a UR5e wrist turns at up to about
        3 rad/s); default 1.0 rad/s, a careful pour.
    alpha_min, alpha_max:
        Tilt limits (rad), ``0 <= alpha_min < alpha_max <= pi``; default the ends of the
        recommended grid, 1.5 and 2.25.
    d_min, d_max:
        Hold-duration limits (s), ``0 <= d_min < d_max <= 30``; default 0.1 and 1.5.
    discharge_coefficient:
        Nominal weir discharge coefficient ``C_d``, in ``(0, 1]``; default 0.6, the textbook
        value for a sharp-crested weir.
    glug_cap_ml_s:
        Nominal glug-limited flow through a flooded neck, in ``[1, 1000]`` ml/s; default
        75 ml/s, so 750 ml upside down empties in about 10 s.
    discharge_rel_std, glug_cap_rel_std:
        Relative standard deviation of the per-pour factors on ``C_d`` and on the glug cap, in
        ``[0, 0.3]``; default 0.10 each. The spec asks for "several %"; 10 % (glugging is
        irregular) puts the 40- and 20-point GP test MSEs at the paper's order (Table I),
        where 5 % left them at less than half of it (``docs/plant.md``).
    alpha_std_rad:
        Standard deviation of the executed tilt around the commanded one, in ``[0, 0.2]``
        rad; default 0.02 rad (1.1 deg: tool compliance and the bottle's seating in a
        printed holder).
    onset_delay_s, onset_delay_jitter_s:
        Mean delay of the flow onset after the critical angle is passed, in ``[0, 2]`` s, and
        the half width of its uniform spread, in ``[0, onset_delay_s]``; default 0.1 s and
        0.05 s.
    level_noise_std_pct:
        Standard deviation of the level measurement, in ``[0, 20]`` % level; default 1.0
        (the paper's camera accuracy).
    noise:
        ``False`` gives the nominal, deterministic plant: no per-pour variability, exact
        measurements, onset delay ``onset_delay_s``.
    time_step_s:
        Integration step of the ramps, in ``[0.001, 0.1]`` s; default 0.02 s.
    """

    bottle: Container = field(default_factory=bordeaux_bottle)
    receiver: ReceivingContainer = field(default_factory=default_receiver)
    initial_volume_ml: float = setting(
        750.0, low=0.0, high=lambda c: c.bottle.brim_volume_ml, low_open=True
    )
    angular_speed_rad_s: float = setting(1.0, low=0.1, high=3.0)
    alpha_min: float = setting(DEFAULT_ALPHA_GRID[0], low=0.0, high=math.pi)
    alpha_max: float = setting(DEFAULT_ALPHA_GRID[-1], low=0.0, high=math.pi)
    d_min: float = setting(DEFAULT_D_GRID[0], low=0.0, high=30.0)
    d_max: float = setting(DEFAULT_D_GRID[-1], low=0.0, high=30.0)
    discharge_coefficient: float = setting(0.6, low=0.0, high=1.0, low_open=True)
    glug_cap_ml_s: float = setting(75.0, low=1.0, high=1000.0)
    discharge_rel_std: float = setting(0.10, low=0.0, high=0.3)
    glug_cap_rel_std: float = setting(0.10, low=0.0, high=0.3)
    alpha_std_rad: float = setting(0.02, low=0.0, high=0.2)
    onset_delay_s: float = setting(0.1, low=0.0, high=2.0)
    onset_delay_jitter_s: float = setting(0.05, low=0.0, high=lambda c: c.onset_delay_s)
    level_noise_std_pct: float = setting(1.0, low=0.0, high=20.0)
    noise: bool = True
    time_step_s: float = setting(0.02, low=0.001, high=0.1)

    def __post_init__(self) -> None:
        if not isinstance(self.bottle, Container):
            raise TypeError(f"bottle must be a Container, got {self.bottle!r}")
        if not isinstance(self.receiver, ReceivingContainer):
            raise TypeError(f"receiver must be a ReceivingContainer, got {self.receiver!r}")
        if not isinstance(self.noise, bool):
            raise TypeError(f"noise must be a bool, got {self.noise!r}")
        check_fields(self, store=True)
        if not self.alpha_min < self.alpha_max:
            raise ValueError(
                f"alpha_max must be > alpha_min ({self.alpha_min!r}), got {self.alpha_max!r}"
            )
        if not self.d_min < self.d_max:
            raise ValueError(f"d_max must be > d_min ({self.d_min!r}), got {self.d_max!r}")
