"""``uamcts bench``: planner speed beside the naive reference and the ``mcts`` package
(``docs/performance.md``)."""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["add_parser"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    from uamcts.bench import add_bench_parser

    return add_bench_parser(sub)
