"""The progress line of a long run on stderr: episodes done, rate and ETA.

On a terminal the line is redrawn in place; otherwise (a log file) a line is written
at most every 10 s and at the end.

The ETA leaves out the start of the run (fitting models, starting workers: the time
before the first episode came back) and weighs the episodes still to run by what the
finished ones cost: an episode's ``cost`` (its seconds in the worker) is averaged per
``key`` (say, planner and data size), so that a slow planner's episodes still to run
count for more than a fast one's. The throughput in those seconds, measured since the
first episode came back, covers the number of workers.
"""

from __future__ import annotations

import math
import sys
import time
from collections import Counter
from collections.abc import Callable, Hashable, Iterable
from typing import Any

__all__ = ["ETA_AFTER", "Progress"]


#: Episodes a run finishes before its progress line estimates the time left: the first
#: ones include the start of the workers and say little about the rate.
ETA_AFTER = 5


class Progress:
    """A small progress line on stderr: counts, rate and ETA (from the :data:`ETA_AFTER`-th
    episode of this run on; before that it says it is still estimating).

    ``pending``: the keys of the episodes still to run (one per episode, any order), so
    that the ETA can weigh them by their key's cost; without it every episode counts
    the same. ``clock``: seconds (default :func:`time.perf_counter`)."""

    def __init__(
        self,
        total: int,
        done: int = 0,
        stream: Any = None,
        *,
        pending: Iterable[Hashable] | None = None,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        self.total = total
        self.done = done
        self.start_done = done
        self.clock = clock
        self.t0 = clock()
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last_print = -math.inf
        self._pending: Counter[Hashable] | None = None if pending is None else Counter(pending)
        self._costs: dict[Hashable, list[float]] = {}
        self._t_first: float | None = None  # when the first episode of this run came back
        self._work_since_first = 0.0  # cost of the episodes that came back after it

    def update(
        self, n: int = 1, note: str = "", *, key: Hashable = None, cost: float | None = None
    ) -> None:
        """``n`` more episodes done; ``key`` and ``cost`` (seconds) are those of the one
        just done (see the class)."""
        now = self.clock()
        self._account(n, key, cost, now)
        self.done += n
        final = self.done >= self.total
        if not self.tty and not final and now - self._last_print < 10.0:
            return
        self._last_print = now
        ran = self.done - self.start_done
        el = now - self.t0
        rate = ran / el if el > 0 else 0.0
        width = 30
        fill = int(width * self.done / max(self.total, 1))
        bar = "#" * fill + "." * (width - fill)
        eta = self.eta()
        if ran < min(ETA_AFTER, self.total - self.start_done) or eta is None:
            eta_txt = "estimating"
        else:
            eta_txt = _fmt_s(eta)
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

    def _account(self, n: int, key: Hashable, cost: float | None, now: float) -> None:
        """Book ``n`` episodes of ``key`` that cost ``cost`` seconds each."""
        unit = float(cost) if cost is not None and math.isfinite(cost) and cost >= 0 else None
        if self._pending is not None and key in self._pending:
            self._pending[key] = max(self._pending[key] - n, 0)
        if unit is not None:
            self._costs.setdefault(key, []).extend([unit] * n)
        if self._t_first is None:
            self._t_first = now  # the work before it is the run's start, not its rate
        else:
            self._work_since_first += n * (unit if unit is not None else 1.0)

    def eta(self) -> float | None:
        """Seconds left by the measured throughput, or ``None`` while nothing measures it
        (fewer than two episodes back, or no time between them)."""
        if self._t_first is None:
            return None
        span = self.clock() - self._t_first
        if span <= 0 or self._work_since_first <= 0:
            return None
        return self._work_left() / (self._work_since_first / span)

    def _work_left(self) -> float:
        """The cost of the episodes still to run: each at its key's mean cost (the mean
        of every key where its own is unknown); one each if no cost was given."""
        left = max(self.total - self.done, 0)
        costs = [c for cs in self._costs.values() for c in cs]
        if not costs:
            return float(left)
        overall = sum(costs) / len(costs)
        if self._pending is None:
            return left * overall
        known = {k: sum(cs) / len(cs) for k, cs in self._costs.items() if cs}
        keyed = sum(self._pending.values())
        work = sum(known.get(k, overall) * m for k, m in self._pending.items())
        return work + max(left - keyed, 0) * overall


def _fmt_s(s: float) -> str:
    whole = round(s)
    h, rem = divmod(whole, 3600)
    m, sec = divmod(rem, 60)
    return f"{h}h{m:02d}m{sec:02d}s" if h else f"{m}m{sec:02d}s"
