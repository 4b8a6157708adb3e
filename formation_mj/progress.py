"""Progress of a long command: a tqdm bar on a terminal, one plain line every few seconds
otherwise (CI logs, `2> file`), so a long run or batch is never silent until it ends."""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

LINE_INTERVAL_S = 5.0


def _eta(done: float, total: float, elapsed: float) -> str:
    if done <= 0 or elapsed <= 0:
        return "ETA ?"
    left = elapsed * (total - done) / done
    return f"ETA {left:.0f} s" if left < 120 else f"ETA {left / 60:.1f} min"


class ProgressLines:
    """`update_to(done)`; prints `label: done/total unit, ETA` at most every `interval` seconds."""

    def __init__(self, total: float, unit: str, label: str, stream: TextIO, interval: float | None = None,
                 initial: float = 0.0):
        self.total, self.unit, self.label, self.stream = total, unit, label, stream
        self.interval = LINE_INTERVAL_S if interval is None else interval
        self.n, self._start = initial, time.monotonic()
        self._last, self._initial = self._start, initial

    def _line(self) -> str:
        done = f"{self.n:.1f}/{self.total:.1f}" if self.unit == "sim-s" else f"{self.n:g}/{self.total:g}"
        rate_done = self.n - self._initial
        return (f"{self.label}: {done} {self.unit} done, "
                f"{_eta(rate_done, self.total - self._initial, time.monotonic() - self._start)}")

    def update_to(self, n: float) -> None:
        self.n = n
        now = time.monotonic()
        if now - self._last >= self.interval:
            self._last = now
            print(self._line(), file=self.stream, flush=True)

    def update(self, k: float = 1) -> None:
        self.update_to(self.n + k)

    def write(self, text: str, file: TextIO | None = None) -> None:
        print(text, file=file or self.stream, flush=True)

    def close(self) -> None:
        """A last line for a command that ran longer than one interval."""
        if time.monotonic() - self._start >= self.interval:
            print(self._line(), file=self.stream, flush=True)


def progress(total: float, unit: str, label: str, *, enabled: bool | None = None, stream: TextIO | None = None,
             initial: float = 0.0) -> Any:
    """A bar (terminal) or `ProgressLines` (no terminal), or None when `enabled` is False.

    Both have `update_to(n)`, `update(k)`, `write(text)` and `close()`.
    """
    stream = stream or sys.stderr
    if enabled is False:
        return None
    if not (hasattr(stream, "isatty") and stream.isatty()) and enabled is None:
        return ProgressLines(total, unit, label, stream, initial=initial)
    from tqdm import tqdm

    class Bar(tqdm):
        def update_to(self, n: float) -> None:
            self.update(n - self.n)

    fmt = ("{l_bar}{bar}| {n:.1f}/{total:.1f} sim-s [{elapsed}<{remaining}]" if unit == "sim-s" else None)
    return Bar(total=total, initial=initial, unit=unit, file=stream, leave=False, dynamic_ncols=True, desc=label,
               **({"bar_format": fmt} if fmt else {}))
