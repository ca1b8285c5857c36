"""The simulated pouring plant: the "true system" that stands in for the robot.

:class:`PouringPlant` pours ``(alpha, d)`` from a bottle into the receiving container with
the physics of ``docs/plant.md`` (retention by the tilted bottle's geometry, weir flow over
the lip capped by glugging, tilt ramps, pour-to-pour variability, level-measurement noise)
and reports the measured and the true level. Its settings are
:class:`~uamcts.pouring.plant_config.PlantConfig`; every random draw comes from one explicit
generator.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from uamcts._validation import check_real
from uamcts.pouring.containers import (
    Container,
    RetentionTable,
    retention_table,
)
from uamcts.pouring.plant_config import (
    DEFAULT_ALPHA_GRID,
    DEFAULT_D_GRID,
    PlantConfig,
    SeedLike,
    default_action_grid,
    default_alpha_grid,
    default_d_grid,
    make_rng,
)

__all__ = [
    "DEFAULT_ALPHA_GRID",
    "DEFAULT_D_GRID",
    "PlantConfig",
    "PlantState",
    "PourResult",
    "PouringPlant",
    "SeedLike",
    "default_action_grid",
    "default_alpha_grid",
    "default_d_grid",
    "make_rng",
]


@dataclass(frozen=True)
class PourResult:
    """The record of one executed pour.

    ``measured_level_pct`` is what a planner may see; the rest is the experimenter's log
    (hidden state): the true level, the volume that left the bottle (``poured_ml``), the part
    of it that overflowed the receiving container (``spilled_ml``) and the motion's duration.
    """

    alpha: float
    d: float
    measured_level_pct: float
    true_level_pct: float
    poured_ml: float
    spilled_ml: float
    duration_s: float


@dataclass(frozen=True)
class PlantState:
    """The plant's hidden state (for tests and diagnostics; a planner sees only the
    measured level)."""

    bottle_ml: float
    received_ml: float
    spilled_ml: float
    true_level_pct: float
    n_pours: int


class _FlowTables:
    """Per-tilt drain tables of one bottle (unit discharge coefficient).

    Row ``j`` belongs to the tilt ``a_j = j * pi / (n_rows - 1)`` and holds, over a head grid
    ``s_k = s_top (k / K)^2``: the excess ``E_jk = V_below(a_j, s_k) - V_ret(a_j)`` (ml,
    increasing), the weir flow ``q_jk`` (ml/s, increasing) and the drain-time potential
    ``W_jk = sum_{i >= k} (E_{j,i+1} - E_{j,i}) / q_w(a_j, s_{i+1/2})`` (s, decreasing).
    """

    def __init__(self, bottle: Container, n_rows: int = 257, n_heads: int = 96) -> None:
        self.n_rows = n_rows
        self.alpha_step = math.pi / (n_rows - 1)
        alphas = np.linspace(0.0, math.pi, n_rows)
        sin_a = np.sin(alphas)
        cos_a = np.cos(alphas)
        z = np.asarray(bottle.z_mm)
        r = np.asarray(bottle.r_mm)
        lip = bottle.height_mm * cos_a - bottle.mouth_radius_mm * sin_a
        top = np.max(r[None, :] * sin_a[:, None] + z[None, :] * cos_a[:, None], axis=1)
        s_top = np.maximum(top - lip, 1e-6)
        grade = (np.arange(n_heads + 1) / n_heads) ** 2
        s = s_top[:, None] * grade[None, :]
        a_rep = np.broadcast_to(alphas[:, None], s.shape)
        v_below = bottle.volume_below_plane(a_rep, s)
        excess = v_below - v_below[:, :1]
        # strictly increasing (ties only from round-off)
        excess = np.maximum.accumulate(excess, axis=1) + 1e-12 * np.arange(n_heads + 1)
        q = bottle.weir_flow_ml_s(a_rep, s)
        q = np.maximum.accumulate(q, axis=1) + 1e-12 * np.arange(n_heads + 1)
        s_mid = 0.5 * (s[:, 1:] + s[:, :-1])
        q_mid = np.maximum(bottle.weir_flow_ml_s(a_rep[:, 1:], s_mid), 1e-12)
        dw = np.diff(excess, axis=1) / q_mid
        w = np.concatenate([np.cumsum(dw[:, ::-1], axis=1)[:, ::-1], np.zeros((n_rows, 1))], axis=1)
        w = w + 1e-12 * np.arange(n_heads + 1)[::-1]  # strictly decreasing
        self.excess = [excess[j].copy() for j in range(n_rows)]
        self.flow = [q[j].copy() for j in range(n_rows)]
        self.potential = [w[j].copy() for j in range(n_rows)]
        self.excess_rev = [excess[j, ::-1].copy() for j in range(n_rows)]
        self.potential_rev = [w[j, ::-1].copy() for j in range(n_rows)]

    def drain_row(self, j: int, excess: float, dt: float, k_cd: float, cap: float) -> float:
        """Excess left after ``dt`` s of flow at row ``j``'s tilt, starting from ``excess``;
        the flow is ``min(k_cd * q_w, cap)``. Exact for the tabulated (piecewise linear)
        potential."""
        e_tab = self.excess[j]
        q_tab = self.flow[j]
        ratio = cap / k_cd
        if ratio < q_tab[-1]:
            e_star = float(np.interp(ratio, q_tab, e_tab))
            rate_hi = cap
        else:
            e_star = float(e_tab[-1])
            rate_hi = k_cd * float(q_tab[-1])
        if excess > e_star:
            t_hi = (excess - e_star) / rate_hi
            if dt <= t_hi:
                return excess - rate_hi * dt
            dt -= t_hi
            excess = e_star
        w_tab = self.potential[j]
        w_new = float(np.interp(excess, e_tab, w_tab)) + k_cd * dt
        if w_new >= w_tab[0]:
            return 0.0
        return float(np.interp(w_new, self.potential_rev[j], self.excess_rev[j]))

    def drain(self, alpha: float, excess: float, dt: float, k_cd: float, cap: float) -> float:
        """:meth:`drain_row` blended linearly between the two rows around ``alpha``."""
        x = alpha / self.alpha_step
        j = min(int(x), self.n_rows - 2)
        wgt = x - j
        lo = self.drain_row(j, excess, dt, k_cd, cap)
        if wgt <= 0.0:
            return lo
        hi = self.drain_row(j + 1, excess, dt, k_cd, cap)
        return (1.0 - wgt) * lo + wgt * hi


@functools.lru_cache(maxsize=8)
def _flow_tables(bottle: Container) -> _FlowTables:
    return _FlowTables(bottle)


class PouringPlant:
    """The simulated pouring plant (``docs/plant.md``).

    The hidden state is the volume left in the bottle, the volume received and the volume
    spilled; a planner only sees the measured level (``reset``, ``pour(...).
    measured_level_pct``, ``measure``). Construction leaves the plant reset (full bottle,
    empty container).

    Parameters
    ----------
    config:
        A :class:`PlantConfig`; default ``PlantConfig()``.
    seed:
        Seed of the plant's own :class:`numpy.random.Generator` (see :data:`SeedLike`).
    """

    def __init__(self, config: PlantConfig | None = None, seed: SeedLike = None) -> None:
        if config is None:
            config = PlantConfig()
        if not isinstance(config, PlantConfig):
            raise TypeError(f"config must be a PlantConfig, got {config!r}")
        self._config = config
        self._rng = make_rng(seed)
        self._retention: RetentionTable = retention_table(config.bottle)
        self._flow = _flow_tables(config.bottle)
        self._bottle_ml = config.initial_volume_ml
        self._received_ml = 0.0
        self._spilled_ml = 0.0
        self._n_pours = 0

    # -- public API ---------------------------------------------------------------------------
    @property
    def config(self) -> PlantConfig:
        """The plant's parameters."""
        return self._config

    @property
    def alpha_range(self) -> tuple[float, float]:
        """Allowed tilts ``(alpha_min, alpha_max)`` in rad."""
        return (self._config.alpha_min, self._config.alpha_max)

    @property
    def d_range(self) -> tuple[float, float]:
        """Allowed hold durations ``(d_min, d_max)`` in s."""
        return (self._config.d_min, self._config.d_max)

    @property
    def state(self) -> PlantState:
        """The hidden state (not for planners)."""
        return PlantState(
            bottle_ml=self._bottle_ml,
            received_ml=self._received_ml,
            spilled_ml=self._spilled_ml,
            true_level_pct=self._true_level(),
            n_pours=self._n_pours,
        )

    @property
    def rng(self) -> np.random.Generator:
        """The plant's random generator."""
        return self._rng

    def restore(self, bottle_ml: float, received_ml: float, spilled_ml: float = 0.0) -> None:
        """Put the plant into a given hidden state (for models built on the plant and for
        tests). The volumes must be non-negative and the total must not exceed the initial
        volume."""
        b = check_real("bottle_ml", bottle_ml, low=0.0)
        r = check_real("received_ml", received_ml, low=0.0)
        sp = check_real("spilled_ml", spilled_ml, low=0.0)
        total = self._config.initial_volume_ml
        if b + r + sp > total + 1e-6:
            raise ValueError(
                f"bottle_ml + received_ml + spilled_ml must be <= the initial volume "
                f"{total:g} ml, got {b + r + sp:g} ml"
            )
        self._bottle_ml, self._received_ml, self._spilled_ml = b, r, sp

    def reset(self, seed: SeedLike = None) -> float:
        """Full bottle, empty receiving container; returns the measured level.

        ``seed`` (if not ``None``) re-seeds the plant's generator first.
        """
        if seed is not None:
            self._rng = make_rng(seed)
        self._bottle_ml = self._config.initial_volume_ml
        self._received_ml = 0.0
        self._spilled_ml = 0.0
        self._n_pours = 0
        return self.measure()

    def measure(self) -> float:
        """A fresh level measurement (% of the max-fill height), clipped to
        ``[0, brim level]``; exact when ``noise=False``."""
        level = self._true_level()
        if self._config.noise and self._config.level_noise_std_pct > 0.0:
            level += self._config.level_noise_std_pct * float(self._rng.standard_normal())
        return float(min(max(level, 0.0), self._config.receiver.brim_level_pct))

    def check_action(self, alpha: Any, d: Any) -> tuple[float, float]:
        """Validate an action and return it as floats; raises :class:`TypeError` or
        :class:`ValueError` naming ``alpha`` or ``d`` for a wrong type, a non-finite value
        or a value outside :attr:`alpha_range` / :attr:`d_range`. Changes nothing."""
        a = check_real("alpha", alpha, low=self._config.alpha_min, high=self._config.alpha_max)
        dd = check_real("d", d, low=self._config.d_min, high=self._config.d_max)
        return a, dd

    def pour(self, alpha: float, d: float) -> PourResult:
        """Execute the action ``(alpha, d)``: tilt to ``alpha`` rad, hold ``d`` s, return.

        The action is validated before anything happens (no state change and no random
        draw for an invalid action: on a real robot a bad command must never reach the arm).
        """
        alpha_cmd, d_cmd = self.check_action(alpha, d)
        cfg = self._config
        if cfg.noise:
            z = self._rng.standard_normal(3)
            u = float(self._rng.uniform(-1.0, 1.0))
            k_cd = cfg.discharge_coefficient * max(0.5, 1.0 + cfg.discharge_rel_std * float(z[0]))
            cap = cfg.glug_cap_ml_s * max(0.5, 1.0 + cfg.glug_cap_rel_std * float(z[1]))
            alpha_exec = min(max(alpha_cmd + cfg.alpha_std_rad * float(z[2]), 0.0), math.pi)
            tau = cfg.onset_delay_s + cfg.onset_delay_jitter_s * u
        else:
            k_cd = cfg.discharge_coefficient
            cap = cfg.glug_cap_ml_s
            alpha_exec = alpha_cmd
            tau = cfg.onset_delay_s
        v_end = self._simulate(self._bottle_ml, alpha_exec, d_cmd, k_cd, cap, tau)
        poured = max(self._bottle_ml - v_end, 0.0)
        self._bottle_ml = self._bottle_ml - poured
        received = self._received_ml + poured
        overflow = max(received - cfg.receiver.capacity_ml, 0.0)
        self._received_ml = received - overflow
        self._spilled_ml += overflow
        self._n_pours += 1
        return PourResult(
            alpha=alpha_cmd,
            d=d_cmd,
            measured_level_pct=self.measure(),
            true_level_pct=self._true_level(),
            poured_ml=poured,
            spilled_ml=overflow,
            duration_s=2.0 * alpha_exec / cfg.angular_speed_rad_s + d_cmd,
        )

    def retained_volume_ml(self, alpha: float) -> float:
        """Tabulated ``V_ret(alpha)`` of the bottle (ml)."""
        return self._retention.retained(check_real("alpha", alpha, low=0.0, high=math.pi))

    def critical_angle(self, volume_ml: float | None = None) -> float:
        """Tabulated critical angle (rad) of a bottle fill (default: the current fill)."""
        v = self._bottle_ml if volume_ml is None else check_real("volume_ml", volume_ml, low=0.0)
        return self._retention.critical_angle(v)

    def can_pour(self, alpha: float) -> bool:
        """Whether the bottle, in its current state, holds more than ``V_ret(alpha)``, i.e.
        whether tilting to ``alpha`` (and holding long enough) would pour anything."""
        return self._bottle_ml > self.retained_volume_ml(alpha) + 1e-9

    # -- internals ----------------------------------------------------------------------------
    def _true_level(self) -> float:
        return float(self._config.receiver.level_pct(self._received_ml))

    def _simulate(
        self, v0: float, alpha_e: float, d: float, k_cd: float, cap: float, tau: float
    ) -> float:
        """Volume left in the bottle after the motion ``0 -> alpha_e -> hold d -> 0``."""
        ret = self._retention.retained
        drain = self._flow.drain
        omega = self._config.angular_speed_rad_s
        dt = self._config.time_step_s
        alpha_c = self._retention.critical_angle(v0)
        if alpha_e <= alpha_c:
            return v0
        t_c = alpha_c / omega
        t_on = t_c + tau  # flow starts here
        t_up = alpha_e / omega
        v = v0
        # Ramp up, on the time grid k * dt (shared by every alpha).
        k = int(t_c // dt)
        t_a = t_c
        while t_a < t_up:
            t_b = min((k + 1) * dt, t_up)
            a = omega * t_b
            eff = t_b - max(t_a, t_on)
            if eff > 0.0:
                v_ret = ret(a)
                e = v - v_ret
                if e > 0.0:
                    v = v_ret + drain(a, e, eff, k_cd, cap)
            t_a = t_b
            k += 1
        # Hold: one exact drain step.
        eff = t_up + d - max(t_up, t_on)
        if eff > 0.0:
            v_ret = ret(alpha_e)
            e = v - v_ret
            if e > 0.0:
                v = v_ret + drain(alpha_e, e, eff, k_cd, cap)
        # Ramp down until the fill is back below its critical angle.
        a = alpha_e
        t_a = t_up + d
        step = omega * dt
        while a > 0.0:
            a_new = max(a - step, 0.0)
            t_b = t_a + (a - a_new) / omega
            v_ret = ret(a_new)
            e = v - v_ret
            if e <= 0.0:
                break
            eff = t_b - max(t_a, t_on)
            if eff > 0.0:
                v = v_ret + drain(a_new, e, min(eff, t_b - t_a), k_cd, cap)
            a = a_new
            t_a = t_b
        return min(v, v0)
