"""``uamcts sweep``: the reproduction over planning budgets (``docs/performance.md``)."""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["add_parser"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    from uamcts.experiments.sweep import add_sweep_parser

    return add_sweep_parser(sub)
