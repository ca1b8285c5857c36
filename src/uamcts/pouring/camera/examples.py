"""Example images of the simulated camera, to try the perception command on.

:func:`render_example_images` writes rendered images and the parameters of the nominal
meter. See ``docs/perception.md`` ("Command support").
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

from uamcts._validation import check_real
from uamcts.pouring.camera.config import CameraConfig
from uamcts.pouring.camera.render import CameraSimulator
from uamcts.pouring.camera.sensor import nominal_meter
from uamcts.pouring.perception import imwrite
from uamcts.pouring.plant import SeedLike

__all__ = ["render_example_images"]


def render_example_images(
    out_dir: str | os.PathLike[str],
    levels: Sequence[float] = (15.0, 40.0, 65.0, 90.0),
    seed: SeedLike = 0,
    config: CameraConfig | None = None,
) -> dict[str, str]:
    """Write rendered images to ``out_dir`` (created if missing) so that ``uamcts perceive``
    can be tried on them: ``full.png`` (100 %), ``level_<L>.png`` per level and
    ``params.txt`` with the ROI, HSV range, ``ar_full``, ``ar_empty`` and ``min_area`` of
    :func:`nominal_meter` (whose calibration images are not written). Returns
    ``{name: path}``."""
    sim = CameraSimulator(config, seed)
    top = sim.config.brim_level_pct
    lv = [check_real(f"levels[{i}]", v, low=0.0, high=top) for i, v in enumerate(levels)]
    out = os.fspath(out_dir)
    os.makedirs(out, exist_ok=True)
    meter = nominal_meter(sim)
    paths: dict[str, str] = {}

    def write(name: str, img: np.ndarray) -> None:
        paths[name] = imwrite(os.path.join(out, name), img)

    write("full.png", sim.render(100.0, occlusion=False))
    for v in lv:
        write(f"level_{v:05.1f}.png", sim.render(v))
    x, y, w, h = meter.roi
    lines = [
        "# rendered by uamcts.pouring.camera.render_example_images",
        f"roi = {x},{y},{w},{h}",
        "hsv_low = {},{},{}".format(*meter.hsv_low),
        "hsv_high = {},{},{}".format(*meter.hsv_high),
        f"blur_ksize = {meter.blur_ksize}",
        f"ar_full = {meter.ar_full:.6f}",
        "# ar_empty: the two-point correction; 0 gives the paper's l = 100 ar / ar_full",
        f"ar_empty = {meter.ar_empty:.6f}",
        f"min_area = {meter.min_area:.1f}",
        "# true levels (%) of the images",
        *(f"level_{v:05.1f}.png = {v:g}" for v in lv),
    ]
    p = os.path.join(out, "params.txt")
    with open(p, "w", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n")
    paths["params.txt"] = p
    return paths
