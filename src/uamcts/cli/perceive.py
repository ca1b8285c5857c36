"""``uamcts perceive``: the paper's level measurement on an image (``docs/perception.md``)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from uamcts.cli._common import UsageError, add_command, check_input_file, check_output_file

__all__ = ["add_parser", "run"]


def _triple(text: str) -> tuple[int, ...]:
    parts = text.replace(",", " ").split()
    try:
        return tuple(int(p) for p in parts)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected integers like 0,100,40, got {text!r}") from exc


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p = add_command(
        sub, "perceive", "measure the liquid level in an image (the paper's Sec. V-B pipeline)"
    )
    p.add_argument("image", help="BGR image file (PNG, JPEG)")
    p.add_argument("--roi", type=_triple, required=True, help="x,y,w,h of the container")
    p.add_argument("--hsv-low", type=_triple, required=True, help="H,S,V (hue 0-179)")
    p.add_argument(
        "--hsv-high", type=_triple, required=True, help="H,S,V; a lower hue than --hsv-low wraps"
    )
    p.add_argument("--full", help="image of the container filled to 100 %% (calibration)")
    p.add_argument("--ar-full", type=float, help="aspect ratio of the full container")
    p.add_argument(
        "--ar-empty",
        type=float,
        default=0.0,
        help="two-point correction (0: the paper's l = 100 ar / ar_full); see docs/perception.md",
    )
    p.add_argument("--min-area", type=float, default=0.0, help="smallest blob area, pixels")
    p.add_argument("--blur", type=int, default=5, help="Gaussian blur kernel size (odd)")
    p.add_argument("--panel", help="write a PNG panel of the pipeline's stages (Fig. 2)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    from uamcts.pouring.perception import NoLiquidFound, perceive_image, write_stage_panel
    from uamcts.pouring.perception.checks import HUE_MAX, SV_MAX, check_roi, check_triple

    # the numbers first: a bad --roi is refused before the image is read
    check_roi(args.roi)
    check_triple("hsv_low", args.hsv_low, (HUE_MAX, SV_MAX, SV_MAX))
    check_triple("hsv_high", args.hsv_high, (HUE_MAX, SV_MAX, SV_MAX))
    check_input_file(args.image, "IMAGE")
    check_input_file(args.full, "--full")
    check_output_file(args.panel, "--panel")
    if (args.full is None) == (args.ar_full is None):
        raise UsageError(
            "give exactly one of --full IMAGE (the container filled to 100 %) and "
            "--ar-full VALUE (its bounding box's aspect ratio)"
        )
    if args.blur < 1 or args.blur % 2 == 0:
        raise UsageError(f"--blur must be an odd integer >= 1, got {args.blur}")
    try:
        level, debug = perceive_image(
            args.image,
            args.roi,
            args.hsv_low,
            args.hsv_high,
            full_path=args.full,
            ar_full=args.ar_full,
            blur_ksize=args.blur,
            ar_empty=args.ar_empty,
            min_area=args.min_area,
        )
    except NoLiquidFound as exc:
        print(f"uamcts: no liquid found: {exc}", file=sys.stderr)
        return 3
    print(f"level: {level:.2f} %  (bounding box aspect ratio {debug.aspect_ratio:.4f})")
    if args.panel:
        write_stage_panel(debug, args.panel)
        print(f"wrote {args.panel}")
    return 0
