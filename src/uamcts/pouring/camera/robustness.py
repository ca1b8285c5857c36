"""Robustness and accuracy of the camera level measurement on the simulated camera.

:func:`robustness_study` measures the error distribution of the nominal meter under the
conditions of :func:`robustness_conditions` (dim light, noise, clutter, occlusion,
highlights); :func:`accuracy_by_level` gives the raw error per true level;
:func:`format_robustness_table` prints the study as Markdown. The results and their
discussion are in ``docs/perception.md``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from uamcts._validation import check_int, check_real
from uamcts.pouring.camera.config import CameraConfig
from uamcts.pouring.camera.render import CameraSimulator
from uamcts.pouring.camera.sensor import CameraLevelSensor, Formula, nominal_meter
from uamcts.pouring.perception import LevelMeter, NoLiquidFound

__all__ = [
    "RobustnessRow",
    "accuracy_by_level",
    "format_robustness_table",
    "robustness_conditions",
    "robustness_study",
]


def robustness_conditions() -> dict[str, CameraConfig]:
    """The conditions of :func:`robustness_study`, each a change of the nominal camera."""
    nominal = CameraConfig()
    dim: dict[str, Any] = {"light_level": 0.35}
    noisy: dict[str, Any] = {"noise_std": 12.0}
    clutter: dict[str, Any] = {
        "clutter_count": 45,
        "clutter_near_fraction": 0.7,
        "clutter_hue_gap": 12,
    }
    occl: dict[str, Any] = {"occlusion_prob": 1.0, "occlusion_size": 0.3}
    return {
        "nominal": nominal,
        "dim light (gain 0.35)": replace(nominal, **dim),
        "very dim light (gain 0.2)": replace(nominal, light_level=0.2),
        "strong noise (std 12 DN)": replace(nominal, **noisy),
        "very strong noise (std 30 DN)": replace(nominal, noise_std=30.0),
        "heavy clutter (45 shapes, 70 % near hue, gap 12)": replace(nominal, **clutter),
        "occlusion (neck 0.3 wide, every image)": replace(nominal, **occl),
        "large occlusion (neck 0.8 wide, every image)": replace(
            nominal, occlusion_prob=1.0, occlusion_size=0.8
        ),
        "strong highlights (160 DN)": replace(nominal, highlight_strength=160.0),
        "combined (dim 0.35, noise 12, heavy clutter, occlusion 0.3)": replace(
            nominal, **dim, **noisy, **clutter, **occl
        ),
    }


@dataclass(frozen=True)
class RobustnessRow:
    """Error statistics of one condition (levels in %; errors in % level). ``mean_abs``,
    ``p95_abs``, ``max_abs`` and ``bias`` are over the images where a blob was found;
    ``failure_rate`` counts :class:`NoLiquidFound` or an absolute error > 5 %."""

    condition: str
    formula: str
    n: int
    mean_abs: float
    p95_abs: float
    max_abs: float
    bias: float
    n_no_liquid: int
    failure_rate: float


def robustness_study(
    n_per_level: int = 5,
    seed: int = 0,
    levels: Sequence[float] | None = None,
    conditions: dict[str, CameraConfig] | None = None,
    include_paper_formula: bool = True,
) -> list[RobustnessRow]:
    """Measure the error distribution of the camera level under each condition.

    The meter is :func:`nominal_meter` of the *nominal* camera (calibrated once, as in a lab),
    then applied unchanged to every condition. For each condition a simulator seeded from
    ``(seed, condition index)`` renders ``n_per_level`` images per level (default levels
    5, 10, ..., 95 %), read through :class:`CameraLevelSensor` (so clipped to
    ``[0, brim level]``, as the experiments see it). With ``include_paper_formula`` a first
    row gives the nominal camera measured with the paper's uncorrected
    ``l = 100 ar / ar_full``.
    """
    n_per_level = check_int("n_per_level", n_per_level, low=1, high=10_000)
    seed = check_int("seed", seed, low=0)
    lv = np.arange(5.0, 96.0, 5.0) if levels is None else np.asarray(levels, dtype=np.float64)
    conds = robustness_conditions() if conditions is None else dict(conditions)
    meters: dict[str, LevelMeter] = {"affine": nominal_meter(formula="affine")}
    jobs: list[tuple[str, str, CameraConfig, int]] = []
    if include_paper_formula:
        meters["paper"] = nominal_meter(formula="paper")
        jobs.append(("nominal", "paper", CameraConfig(), 0))
    for i, (name, cfg) in enumerate(conds.items()):
        jobs.append((name, "affine", cfg, i))
    rows: list[RobustnessRow] = []
    for name, formula, cfg, idx in jobs:
        sensor = CameraLevelSensor(
            CameraSimulator(cfg, np.random.SeedSequence([seed, idx])), meters[formula]
        )
        errors: list[float] = []
        n_none = 0
        for level in lv:
            for _ in range(n_per_level):
                try:
                    errors.append(sensor.read(float(level)) - float(level))
                except NoLiquidFound:
                    n_none += 1
        err = np.asarray(errors)
        ab = np.abs(err)
        n = len(lv) * n_per_level
        nan = float("nan")
        rows.append(
            RobustnessRow(
                condition=name,
                formula=formula,
                n=n,
                mean_abs=float(ab.mean()) if ab.size else nan,
                p95_abs=float(np.percentile(ab, 95)) if ab.size else nan,
                max_abs=float(ab.max()) if ab.size else nan,
                bias=float(err.mean()) if err.size else nan,
                n_no_liquid=n_none,
                failure_rate=(n_none + int(np.sum(ab > 5.0))) / n,
            )
        )
    return rows


def accuracy_by_level(
    levels: Sequence[float] = (
        0.5,
        1.0,
        2.0,
        5.0,
        25.0,
        50.0,
        75.0,
        95.0,
        100.0,
        105.0,
        110.0,
        115.0,
    ),
    n_per_level: int = 10,
    seed: int = 0,
    formula: Formula = "affine",
    config: CameraConfig | None = None,
) -> list[tuple[float, float, float, int]]:
    """Per true level: ``(level, mean error, max abs error, images without a blob)`` of the
    raw (unclipped) :func:`nominal_meter` reading, ``n_per_level`` images each."""
    n_per_level = check_int("n_per_level", n_per_level, low=1, high=10_000)
    sim = CameraSimulator(config, check_int("seed", seed, low=0))
    meter = nominal_meter(sim, formula=formula)
    out: list[tuple[float, float, float, int]] = []
    for level in levels:
        lv = check_real("level", level, low=0.0, high=sim.config.brim_level_pct)
        errs: list[float] = []
        n_none = 0
        for _ in range(n_per_level):
            try:
                errs.append(meter.measure(sim.render(lv)) - lv)
            except NoLiquidFound:
                n_none += 1
        e = np.asarray(errs)
        nan = float("nan")
        out.append(
            (
                lv,
                float(e.mean()) if e.size else nan,
                float(np.abs(e).max()) if e.size else nan,
                n_none,
            )
        )
    return out


def format_robustness_table(rows: Sequence[RobustnessRow]) -> str:
    """The rows as a Markdown table."""
    head = [
        "| condition | formula | n | mean abs err | 95th pct | max | bias | no blob | failures |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    body = [
        f"| {r.condition} | {r.formula} | {r.n} | {r.mean_abs:.2f} | {r.p95_abs:.2f} | "
        f"{r.max_abs:.2f} | {r.bias:+.2f} | {r.n_no_liquid} | {100 * r.failure_rate:.1f} % |"
        for r in rows
    ]
    return "\n".join(head + body)
