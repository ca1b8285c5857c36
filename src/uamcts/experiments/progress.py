"""The progress line of a long run on stderr: episodes done, rate and ETA.

On a terminal the line is redrawn in place; otherwise (a log file) a line is written
at most every 10 s and at the end.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any

__all__ = ["Progress"]


#: Episodes a run finishes before its progress line estimates the time left: the first
#: ones include the start of the workers and say little about the rate.
ETA_AFTER = 5


class Progress:
    """A small progress line on stderr: counts, rate and ETA (from the :data:`ETA_AFTER`-th
    episode of this run on; before that it says it is still estimating)."""

    def __init__(self, total: int, done: int = 0, stream: Any = None) -> None:
        self.total = total
        self.done = done
        self.start_done = done
        self.t0 = time.perf_counter()
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last_print = -1.0

    def update(self, n: int = 1, note: str = "") -> None:
        self.done += n
        now = time.perf_counter()
        final = self.done >= self.total
        if not self.tty and not final and now - self._last_print < 10.0:
            return
        self._last_print = now
        ran = self.done - self.start_done
        el = now - self.t0
        rate = ran / el if el > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else float("inf")
        width = 30
        fill = int(width * self.done / max(self.total, 1))
        bar = "#" * fill + "." * (width - fill)
        if ran < min(ETA_AFTER, self.total - self.start_done):
            eta_txt = "estimating"
        else:
            eta_txt = _fmt_s(eta) if math.isfinite(eta) else "?"
        line = (
            f"[{bar}] {self.done}/{self.total} episodes  {rate:.2f}/s  "
            f"elapsed {_fmt_s(el)}  ETA {eta_txt}  {note}"
        )
        if self.tty:
            self.stream.write("\r" + line[:150].ljust(150))
            if final:
                self.stream.write("\n")
        else:
            self.stream.write(line + "\n")
        self.stream.flush()


def _fmt_s(s: float) -> str:
    whole = round(s)
    h, rem = divmod(whole, 3600)
    m, sec = divmod(rem, 60)
    return f"{h}h{m:02d}m{sec:02d}s" if h else f"{m}m{sec:02d}s"
