"""A small text progress bar on stderr (no dependency: ``agents.evaluate`` runs without the
``[rl]`` extra, which brings tqdm)."""

from __future__ import annotations

import sys
import time
from typing import TextIO

REDRAW_S = 0.25  # at most four redraws a second


class Progress:
    """``desc [#####.....] done/total unit, elapsed``, redrawn in place on a terminal; one
    summary line at :meth:`close` elsewhere (a log file gets no carriage returns)."""

    def __init__(self, total: float, desc: str, unit: str = "episodes", enabled: bool = True,
                 stream: TextIO | None = None, width: int = 30) -> None:
        if not total > 0:
            raise ValueError(f"total = {total!r} must be > 0")
        self.total, self.desc, self.unit, self.width = float(total), desc, unit, int(width)
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled
        self.tty = enabled and bool(getattr(self.stream, "isatty", lambda: False)())
        self.done = 0.0
        self.t0 = time.perf_counter()
        self._last = -1.0

    def update(self, n: float) -> None:
        self.done = min(self.total, self.done + float(n))
        now = time.perf_counter()
        if self.tty and (now - self._last >= REDRAW_S or self.done >= self.total):
            self._last = now
            self.stream.write("\r" + self._line(now))
            self.stream.flush()

    def _line(self, now: float) -> str:
        k = round(self.width * self.done / self.total)
        return (f"{self.desc} [{'#' * k}{'.' * (self.width - k)}] {self.done:.0f}/"
                f"{self.total:.0f} {self.unit}, {now - self.t0:.0f} s")

    def close(self) -> None:
        if not self.enabled:
            return
        self.stream.write(("\r" if self.tty else "") + self._line(time.perf_counter()) + "\n")
        self.stream.flush()
