"""Progress of a long command: a tqdm bar on a terminal, one plain line every few seconds
otherwise (CI logs, `2> file`), so a long run or batch is never silent until it ends."""

from __future__ import annotations

import sys
import threading
import time
from typing import Any, TextIO

LINE_INTERVAL_S = 5.0


def _eta(done: float, total: float, elapsed: float) -> str:
    if done <= 0 or elapsed <= 0:
        return "ETA ?"
    left = elapsed * (total - done) / done
    return f"ETA {left:.0f} s" if left < 120 else f"ETA {left / 60:.1f} min"


class ProgressLines:
    """`update_to(done)`; prints `label: done/total unit, ETA` every `interval` seconds from its
    creation, from a timer thread: updates come when a control step or a chunk of runs finishes,
    which can be tens of seconds apart (a batch of 16 worlds finishes its runs together), so
    printing on updates alone left the log silent that long. `interval` 0 prints on every update."""

    def __init__(self, total: float, unit: str, label: str, stream: TextIO, interval: float | None = None,
                 initial: float = 0.0):
        self.total, self.unit, self.label, self.stream = total, unit, label, stream
        self.interval = LINE_INTERVAL_S if interval is None else interval
        self.n, self._start = initial, time.monotonic()
        self._initial = initial
        self._stop = threading.Event()
        self._timer: threading.Thread | None = None
        if self.interval > 0:
            self._timer = threading.Thread(target=self._tick, name="formation-mj-progress", daemon=True)
            self._timer.start()

    def _tick(self) -> None:
        while not self._stop.wait(self.interval):
            print(self._line(), file=self.stream, flush=True)

    def _line(self) -> str:
        done = f"{self.n:.1f}/{self.total:.1f}" if self.unit == "sim-s" else f"{self.n:g}/{self.total:g}"
        rate_done = self.n - self._initial
        return (f"{self.label}: {done} {self.unit} done, "
                f"{_eta(rate_done, self.total - self._initial, time.monotonic() - self._start)}")

    def update_to(self, n: float) -> None:
        self.n = n
        if self._timer is None:
            print(self._line(), file=self.stream, flush=True)

    def update(self, k: float = 1) -> None:
        self.update_to(self.n + k)

    def write(self, text: str, file: TextIO | None = None) -> None:
        print(text, file=file or self.stream, flush=True)

    def close(self) -> None:
        """Stop the timer; a last line for a command that ran longer than one interval."""
        self._stop.set()
        if self._timer is not None:
            self._timer.join()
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
