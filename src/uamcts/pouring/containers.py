"""Containers as bodies of revolution: the geometry behind the simulated pouring plant.

The geometry and its physics are described in ``docs/plant.md``.

A container is described by its *inner* radius profile ``r(z)``, piecewise linear in the
axial coordinate ``z`` (``z = 0`` at the inner bottom, ``z = H`` at the mouth). Every
container of the package (the wine bottle, an open cylinder, the receiving container, a
tumbler that widens upwards) is a different profile, never different code.

Units: lengths in mm, volumes in ml (1 ml = 1000 mm^3), angles in rad.

Tilting. The tilt ``alpha`` is the angle between the container's axis and the vertical
(``alpha = 0`` upright, ``pi/2`` horizontal, ``pi`` upside down). In the container frame the
upward vertical is ``u = (-sin alpha, 0, cos alpha)``, so the lowest point of the mouth rim is
the rim point ``(R_m, 0, H)`` (``R_m`` the mouth radius) and a point ``p`` lies at height
``zeta = u . p - u . (R_m, 0, H)`` above that lip. A horizontal plane at height ``s`` above the
lip cuts the axial slice at ``z`` along the chord ``x = x0(z)`` with
``x0(z) = (z cos alpha - h_lip - s) / sin alpha``; the part of the slice below the plane is
the circular segment ``x >= x0`` of area ``r^2 acos(x0 / r) - x0 sqrt(r^2 - x0^2)``.
Integrating these areas over ``z`` (Cavalieri) gives the volume below the plane. The
*retained volume* ``V_ret(alpha)`` is the volume below the plane through the lip (``s = 0``):
the most a container tilted by ``alpha`` can hold. The integral is done exactly up to
Gauss-Legendre quadrature: each linear piece of the profile is split where the plane enters
or leaves the slices, so the integrand is analytic on every sub-interval.
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from uamcts._params import check_fields, setting
from uamcts._validation import check_int, check_real, plain

__all__ = [
    "GRAVITY_MM_S2",
    "Container",
    "ReceivingContainer",
    "RetentionTable",
    "bordeaux_bottle",
    "default_receiver",
    "open_cylinder",
    "receiving_cylinder",
    "tumbler",
]

GRAVITY_MM_S2 = 9810.0
"""Standard gravity in mm/s^2."""

_ML_PER_MM3 = 1e-3
_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(12)
_SIN_EPS = 1e-12


def _segment_area(r: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """Area of the part ``x >= x0`` of a disk of radius ``r`` (vectorised, mm^2)."""
    safe_r = np.where(r > 0.0, r, 1.0)
    c = np.clip(x0 / safe_r, -1.0, 1.0)
    area = r * r * (np.arccos(c) - c * np.sqrt(np.maximum(1.0 - c * c, 0.0)))
    return np.where(r > 0.0, area, 0.0)


@dataclass(frozen=True)
class Container:
    """A container given by its inner radius profile ``r(z)`` (piecewise linear).

    Parameters
    ----------
    z_mm:
        Strictly increasing axial stations, starting at 0 (the inner bottom); the last one is
        the height ``H`` of the mouth.
    r_mm:
        Inner radius at each station, > 0.
    name:
        A label used in messages.
    """

    z_mm: tuple[float, ...]
    r_mm: tuple[float, ...]
    name: str = "container"
    _z: np.ndarray = field(init=False, repr=False, compare=False)
    _r: np.ndarray = field(init=False, repr=False, compare=False)
    _cum_volume: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        z = tuple(float(check_real(f"z_mm[{i}]", v, low=0.0)) for i, v in enumerate(self.z_mm))
        r = tuple(
            float(check_real(f"r_mm[{i}]", v, low=0.0, low_open=True))
            for i, v in enumerate(self.r_mm)
        )
        if len(z) < 2:
            raise ValueError(f"z_mm must have at least 2 stations, got {len(z)}")
        if len(r) != len(z):
            raise ValueError(f"r_mm must have as many entries as z_mm ({len(z)}), got {len(r)}")
        if z[0] != 0.0:
            raise ValueError(f"z_mm[0] must be 0 (the inner bottom), got {plain(z[0])}")
        if any(b <= a for a, b in itertools.pairwise(z)):
            raise ValueError(f"z_mm must be strictly increasing, got {z!r}")
        object.__setattr__(self, "z_mm", z)
        object.__setattr__(self, "r_mm", r)
        za = np.asarray(z)
        ra = np.asarray(r)
        object.__setattr__(self, "_z", za)
        object.__setattr__(self, "_r", ra)
        dz = np.diff(za)
        frustum = math.pi * dz / 3.0 * (ra[:-1] ** 2 + ra[:-1] * ra[1:] + ra[1:] ** 2)
        object.__setattr__(self, "_cum_volume", np.concatenate([[0.0], np.cumsum(frustum)]))

    # -- upright geometry -------------------------------------------------------------------
    @property
    def height_mm(self) -> float:
        """Height ``H`` of the mouth above the inner bottom (mm)."""
        return self.z_mm[-1]

    @property
    def mouth_radius_mm(self) -> float:
        """Inner radius ``R_m`` of the mouth (mm)."""
        return self.r_mm[-1]

    @property
    def brim_volume_ml(self) -> float:
        """Volume of the container filled to the mouth (ml)."""
        return float(self._cum_volume[-1]) * _ML_PER_MM3

    def radius(self, z: float | np.ndarray) -> np.ndarray:
        """Inner radius at axial height ``z`` (mm), clipped to the profile's ends."""
        return np.interp(z, self._z, self._r)

    def volume_below(self, h: float | np.ndarray) -> np.ndarray:
        """Volume (ml) of the upright container below height ``h`` (mm); exact frustums."""
        hh = np.clip(np.asarray(h, dtype=np.float64), 0.0, self.height_mm)
        k = np.clip(np.searchsorted(self._z, hh, side="right") - 1, 0, len(self._z) - 2)
        z0 = self._z[k]
        r0 = self._r[k]
        slope = (self._r[k + 1] - r0) / (self._z[k + 1] - z0)
        t = hh - z0
        # integral of pi (r0 + m t)^2 dt from 0 to t
        part = math.pi * (r0 * r0 * t + r0 * slope * t * t + slope * slope * t**3 / 3.0)
        return (self._cum_volume[k] + part) * _ML_PER_MM3

    def height_for_volume(self, v_ml: float | np.ndarray) -> np.ndarray:
        """Liquid height (mm) of volume ``v_ml`` in the upright container (inverse of
        :meth:`volume_below`); volumes beyond the brim give ``H``."""
        vv = np.clip(np.asarray(v_ml, dtype=np.float64), 0.0, self.brim_volume_ml) / _ML_PER_MM3
        k = np.clip(np.searchsorted(self._cum_volume, vv, side="right") - 1, 0, len(self._z) - 2)
        z0 = self._z[k]
        r0 = self._r[k]
        slope = (self._r[k + 1] - r0) / (self._z[k + 1] - z0)
        rest = vv - self._cum_volume[k]
        # Solve pi/(3m) ((r0 + m t)^3 - r0^3) = rest for t (or pi r0^2 t = rest if m == 0).
        with np.errstate(divide="ignore", invalid="ignore"):
            cyl = rest / (math.pi * r0 * r0)
            cube = r0**3 + 3.0 * slope * rest / math.pi
            cone = (np.cbrt(cube) - r0) / slope
        t = np.where(np.abs(slope) < 1e-12, cyl, cone)
        return np.clip(z0 + t, 0.0, self.height_mm)

    # -- tilted geometry --------------------------------------------------------------------
    def lip_height_mm(self, alpha: float) -> float:
        """Height of the lowest point of the mouth rim, ``H cos alpha - R_m sin alpha``,
        relative to the frame origin (the centre of the inner bottom)."""
        return self.height_mm * math.cos(alpha) - self.mouth_radius_mm * math.sin(alpha)

    def volume_below_plane(
        self, alpha: float | np.ndarray, s_mm: float | np.ndarray = 0.0
    ) -> np.ndarray:
        """Volume (ml) inside the container tilted by ``alpha`` below the horizontal plane at
        height ``s_mm`` above the lowest point of the mouth rim (broadcast over both)."""
        a, s = np.broadcast_arrays(
            np.asarray(alpha, dtype=np.float64), np.asarray(s_mm, dtype=np.float64)
        )
        shape = a.shape
        a = a.ravel()
        s = s.ravel()
        sin_a = np.sin(a)
        cos_a = np.cos(a)
        h_plane = self.height_mm * cos_a - self.mouth_radius_mm * sin_a + s
        out = np.empty(a.shape)
        tilted = sin_a > _SIN_EPS
        if np.any(~tilted):
            # Upright (cos = 1: below z = h_plane) or upside down (cos = -1: above z = -h_plane).
            hp = h_plane[~tilted]
            up = cos_a[~tilted] > 0
            below = np.where(
                up,
                self.volume_below(hp),
                self.brim_volume_ml - self.volume_below(-hp),
            )
            out[~tilted] = below
        if np.any(tilted):
            idx = np.flatnonzero(tilted)
            for start in range(0, idx.size, 2048):  # bounded memory for big tables
                part = idx[start : start + 2048]
                out[part] = self._tilted_volume(sin_a[part], cos_a[part], h_plane[part])
        return out.reshape(shape)

    def _tilted_volume(
        self, sin_a: np.ndarray, cos_a: np.ndarray, h_plane: np.ndarray
    ) -> np.ndarray:
        """Slice integral for ``sin alpha > 0``; arrays of shape (n,)."""
        slope_x = (cos_a / sin_a)[:, None]  # x0(z) = slope_x z + icpt
        icpt = (-h_plane / sin_a)[:, None]
        z0 = self._z[:-1][None, :]
        z1 = self._z[1:][None, :]
        r0 = self._r[:-1][None, :]
        m = ((self._r[1:] - self._r[:-1]) / (self._z[1:] - self._z[:-1]))[None, :]
        # Breakpoints: x0(z) = +r(z) and x0(z) = -r(z); r(z) = r0 + m (z - z0).
        with np.errstate(divide="ignore", invalid="ignore"):
            zb1 = (r0 - m * z0 - icpt) / (slope_x - m)
            zb2 = (-r0 + m * z0 - icpt) / (slope_x + m)
        zb1 = np.where(np.isfinite(zb1), np.clip(zb1, z0, z1), z0)
        zb2 = np.where(np.isfinite(zb2), np.clip(zb2, z0, z1), z0)
        edges = np.sort(
            np.stack(
                [np.broadcast_to(z0, zb1.shape), zb1, zb2, np.broadcast_to(z1, zb1.shape)], axis=-1
            ),
            axis=-1,
        )
        lo = edges[..., :-1, None]
        hi = edges[..., 1:, None]
        half = 0.5 * (hi - lo)
        zq = lo + half * (_GL_NODES + 1.0)  # (n, seg, 3, q)
        rq = r0[..., None, None] + m[..., None, None] * (zq - z0[..., None, None])
        x0 = slope_x[..., None, None] * zq + icpt[..., None, None]
        area = _segment_area(rq, x0)
        vol = np.sum(area * _GL_WEIGHTS * half, axis=(1, 2, 3))
        return vol * _ML_PER_MM3

    def retained_volume(self, alpha: float | np.ndarray) -> np.ndarray:
        """``V_ret(alpha)`` (ml): liquid below the horizontal plane through the lowest point of
        the mouth rim when the container is tilted by ``alpha`` (exact quadrature)."""
        return self.volume_below_plane(alpha, 0.0)

    def critical_angle(self, volume_ml: float, *, xtol: float = 1e-13) -> float:
        """Smallest tilt (rad) at which a fill of ``volume_ml`` starts to flow out, by root
        finding on the exact :meth:`retained_volume` (see :class:`RetentionTable` for the fast
        tabulated version). A fill at or above the brim flows at once (0); an empty container
        never flows (``pi``)."""
        v = check_real("volume_ml", volume_ml, low=0.0)
        if v >= self.brim_volume_ml:
            return 0.0
        if v <= 0.0:
            return math.pi
        table = retention_table(self)
        a_hi = table.critical_angle(v)
        # Bracket on the exact curve around the tabulated guess.
        step = table.alpha_step
        lo = max(a_hi - 2 * step, 0.0)
        hi = min(a_hi + 2 * step, math.pi)

        def f(a: float) -> float:
            return float(self.retained_volume(a)) - v

        if f(lo) < 0.0 or f(hi) > 0.0:  # table and exact curve disagree: widen
            lo, hi = 0.0, math.pi
        return float(brentq(f, lo, hi, xtol=xtol, rtol=4 * np.finfo(float).eps))

    def lip_width_mm(self, alpha: float, zeta_mm: float | np.ndarray) -> np.ndarray:
        """Wetted lip width ``w(zeta)`` (mm): the chord of the mouth opening at height
        ``zeta`` above its lowest rim point when tilted by ``alpha`` (0 outside the mouth).

        A mouth-plane point at distance ``u`` from the lowest rim point along the tilt
        direction lies ``zeta = u sin alpha`` above it; the chord there is
        ``2 sqrt(u (2 R_m - u))``.
        """
        sin_a = math.sin(alpha)
        zeta = np.asarray(zeta_mm, dtype=np.float64)
        if sin_a <= _SIN_EPS:
            return np.where(zeta == 0.0, 2.0 * self.mouth_radius_mm, 0.0)
        u = zeta / sin_a
        rm = self.mouth_radius_mm
        inside = (u >= 0.0) & (u <= 2.0 * rm)
        return np.where(inside, 2.0 * np.sqrt(np.clip(u * (2.0 * rm - u), 0.0, None)), 0.0)

    def weir_flow_ml_s(
        self,
        alpha: float | np.ndarray,
        head_mm: float | np.ndarray,
        discharge_coefficient: float = 1.0,
    ) -> np.ndarray:
        """Flow (ml/s) out of the mouth with the free surface ``head_mm`` above the lip.

        Weir flow ``q = C_d * integral_0^min(h, zeta_top) w(zeta) sqrt(2 g (h - zeta)) dzeta``
        with ``w`` the wetted lip width (:meth:`lip_width_mm`) and ``zeta_top = 2 R_m sin alpha``
        (the highest point of the mouth). This is the spec's formula for ``alpha <= pi/2``.
        Past horizontal the mouth faces down and the vertical projection of the opening
        shrinks to nothing, so there the flux is taken through the mouth plane itself
        (the weir integral divided by ``sin alpha``), which becomes Torricelli's
        ``C_d A_m sqrt(2 g h)`` upside down; both readings agree at ``alpha = pi/2``.
        The glug limit of a flooded neck is applied by the plant, not here.
        """
        a, h = np.broadcast_arrays(
            np.asarray(alpha, dtype=np.float64), np.asarray(head_mm, dtype=np.float64)
        )
        rm = self.mouth_radius_mm
        sin_a = np.sin(a)
        factor = np.where(a <= 0.5 * math.pi, sin_a, 1.0)
        hh = np.maximum(h, 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            u_wet = np.where(sin_a > _SIN_EPS, hh / sin_a, np.inf)
        u_max = np.minimum(2.0 * rm, u_wet)[..., None]
        # u = u_max (1 - cos theta) / 2 removes the square-root end singularities.
        n = 48
        theta = (np.arange(n) + 0.5) * math.pi / n
        u = u_max * (1.0 - np.cos(theta)) / 2.0
        du = u_max * np.sin(theta) / 2.0 * (math.pi / n)
        w = 2.0 * np.sqrt(np.clip(u * (2.0 * rm - u), 0.0, None))
        head_local = np.clip(hh[..., None] - u * sin_a[..., None], 0.0, None)
        integral = np.sum(w * np.sqrt(2.0 * GRAVITY_MM_S2 * head_local) * du, axis=-1)
        return discharge_coefficient * factor * integral * _ML_PER_MM3


@dataclass(frozen=True)
class RetentionTable:
    """``V_ret(alpha)`` tabulated on a uniform grid over ``[0, pi]`` for fast look-ups.

    The tabulated curve is made non-increasing (running minimum): liquid that has left
    through the mouth does not come back, so along a monotone tilt the bottle holds at most
    the smallest retained volume met so far. For the convex profiles of this package the
    exact curve is already monotone and the running minimum changes nothing.
    """

    container: Container
    n: int = 4097
    alphas: np.ndarray = field(init=False, repr=False, compare=False)
    volumes_ml: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        n = check_int("n", self.n, low=16)
        alphas = np.linspace(0.0, math.pi, n)
        vols = np.minimum.accumulate(self.container.retained_volume(alphas))
        vols[-1] = 0.0
        object.__setattr__(self, "alphas", alphas)
        object.__setattr__(self, "volumes_ml", vols)

    @property
    def alpha_step(self) -> float:
        """Grid spacing (rad)."""
        return math.pi / (self.n - 1)

    def retained(self, alpha: float) -> float:
        """Tabulated ``V_ret(alpha)`` (ml), linear interpolation."""
        return float(np.interp(alpha, self.alphas, self.volumes_ml))

    def critical_angle(self, volume_ml: float) -> float:
        """Tabulated critical angle (rad) for a fill of ``volume_ml``: the tilt at which
        ``V_ret`` drops to the fill (0 for a brimful container, ``pi`` for an empty one)."""
        # volumes_ml is non-increasing: interpolate on the reversed arrays.
        return float(np.interp(volume_ml, self.volumes_ml[::-1], self.alphas[::-1]))


@functools.lru_cache(maxsize=32)
def retention_table(container: Container) -> RetentionTable:
    """The cached :class:`RetentionTable` of ``container``."""
    return RetentionTable(container)


@dataclass(frozen=True)
class ReceivingContainer:
    """The receiving container: a profile plus the height that counts as 100 % level.

    The level is by HEIGHT, as the paper's camera measures it (bounding-box aspect ratio):
    ``level = 100 * liquid height / max_fill_height_mm``. For a cylinder this is also
    100 * volume / max-fill volume; for a tumbler that widens upwards it is not. The
    container can hold liquid above the 100 % mark up to its brim; anything beyond the brim
    overflows (the plant counts it as spilled).
    """

    container: Container
    max_fill_height_mm: float = setting(
        low=0.0, high=lambda r: r.container.height_mm, low_open=True
    )

    def __post_init__(self) -> None:
        check_fields(self, store=True)

    @property
    def max_fill_volume_ml(self) -> float:
        """Volume at the 100 % mark (ml)."""
        return float(self.container.volume_below(self.max_fill_height_mm))

    @property
    def capacity_ml(self) -> float:
        """Volume at the brim (ml); more overflows."""
        return self.container.brim_volume_ml

    @property
    def brim_level_pct(self) -> float:
        """Level (%) of a brimful container."""
        return 100.0 * self.container.height_mm / self.max_fill_height_mm

    def level_pct(self, volume_ml: float | np.ndarray) -> np.ndarray:
        """Level (% of the max-fill height) of ``volume_ml`` of liquid."""
        return 100.0 * self.container.height_for_volume(volume_ml) / self.max_fill_height_mm

    def volume_for_level(self, level_pct: float | np.ndarray) -> np.ndarray:
        """Volume (ml) that fills the container to ``level_pct``."""
        h = np.asarray(level_pct, dtype=np.float64) * self.max_fill_height_mm / 100.0
        return self.container.volume_below(h)


# -- factories -------------------------------------------------------------------------------
def bordeaux_bottle() -> Container:
    """A 750 ml Bordeaux wine bottle (inner profile).

    About 300 mm tall outside: the inner bottom sits 11 mm above the base (glass and punt;
    the punt's dome is not modelled, its volume is folded into the body length) and the
    mouth 289 mm above the inner bottom. Body inner radius 34 mm (outer diameter 76 mm,
    4 mm glass) up to z = 176 mm, a rounded shoulder up to z ~ 232 mm, a neck of 21 mm bore
    narrowing to 18.5 mm at the mouth. Brimful it holds 775.8 ml; 750 ml reaches
    z = 219 mm, where the shoulder meets the neck, as in a real bottle.
    """
    z = (0.0, 176.0, 186.0, 196.0, 205.0, 213.0, 220.0, 226.0, 232.0, 278.0, 283.0, 289.0)
    r = (34.0, 34.0, 33.0, 30.5, 26.5, 21.0, 15.5, 12.0, 10.5, 10.5, 9.25, 9.25)
    return Container(z, r, name="bordeaux bottle")


def open_cylinder(radius_mm: float, height_mm: float, name: str = "open cylinder") -> Container:
    """An open cylinder of inner radius ``radius_mm`` and height ``height_mm``."""
    r = check_real("radius_mm", radius_mm, low=0.0, low_open=True)
    h = check_real("height_mm", height_mm, low=0.0, low_open=True)
    return Container((0.0, h), (r, r), name=name)


def tumbler(
    bottom_radius_mm: float, top_radius_mm: float, height_mm: float, name: str = "tumbler"
) -> Container:
    """A conical tumbler: radius growing linearly from ``bottom_radius_mm`` to
    ``top_radius_mm`` over ``height_mm``."""
    r0 = check_real("bottom_radius_mm", bottom_radius_mm, low=0.0, low_open=True)
    r1 = check_real("top_radius_mm", top_radius_mm, low=0.0, low_open=True)
    h = check_real("height_mm", height_mm, low=0.0, low_open=True)
    return Container((0.0, h), (r0, r1), name=name)


def receiving_cylinder(
    radius_mm: float = 40.0, max_fill_height_mm: float = 100.0, height_mm: float = 115.0
) -> ReceivingContainer:
    """A transparent cylinder as receiving container (defaults: 80 mm bore, 100 % mark at
    100 mm, i.e. 502.7 ml, brim at 115 mm, i.e. 578 ml or 115 %)."""
    cyl = open_cylinder(radius_mm, height_mm, name="receiving cylinder")
    return ReceivingContainer(cyl, max_fill_height_mm)


def default_receiver() -> ReceivingContainer:
    """The plant's default receiving container, :func:`receiving_cylinder` with defaults."""
    return receiving_cylinder()
