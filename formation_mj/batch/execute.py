"""Run a batch of specs on an engine into a results folder, resumably.

Finished runs (same resume key in their `row.json`) are skipped; every other run goes to the
engine (in chunks of up to `worlds` runs, the worlds of one loop); each outcome is saved as it
arrives; the tables are rewritten as runs finish (at most every `TABLE_INTERVAL_S`) and once more
at the end, also when interrupted (Ctrl-C, SIGTERM).
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from formation_mj.batch.engine import Engine
from formation_mj.batch.results import ResultStore
from formation_mj.batch.specs import RunSpec
from formation_mj.progress import progress as make_progress
from formation_mj.record.files import WriteError

TABLE_INTERVAL_S = 2.0
LOG = "batch.log"


@dataclass
class BatchResult:
    """What a batch produced: one record per spec (row and timing), in matrix order."""

    specs: list[RunSpec]
    records: list[dict[str, Any]]
    skipped: int
    ran: int
    failed: list[dict[str, Any]] = field(default_factory=list)


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Turn SIGTERM into KeyboardInterrupt while the batch runs, so it stops as on Ctrl-C."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


class _Log:
    """batch.log: one line per event (start / done / skip), appended and flushed as it happens."""

    def __init__(self, path: Path):
        self.path = path
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            self._f = path.open("a", encoding="utf-8")
        except OSError as exc:
            raise WriteError(path, exc) from None

    def __call__(self, event: str, spec: RunSpec, extra: str = "") -> None:
        try:
            self._f.write(f"{time.time():.3f} {event} {spec.run_id}{' ' + extra if extra else ''}\n")
            self._f.flush()
        except OSError as exc:  # a full disk: one line naming the file, as for every other output
            raise WriteError(self.path, exc) from None

    def close(self) -> None:
        with contextlib.suppress(OSError):  # what a failed write left buffered: reported already
            self._f.close()


def run_batch(specs: Sequence[RunSpec], out: str | Path, engine: Engine, *, provenance: Mapping[str, str],
              force: bool = False, progress: bool | None = None, echo: Callable[[str], None] | None = None,
              stream: TextIO | None = None, worlds: int = 1, threads: int = 1) -> BatchResult:
    """Run every spec not already finished in `out`; save each as it finishes.

    Args:
        specs: the batch's matrix, in row order.
        out: the results folder.
        engine: where runs execute (closed by the caller).
        provenance: versions for rows of runs that produced no metrics (a dead worker).
        force: recompute every run, even those with stored results.
        progress: True: a bar on `stream`; False: nothing; None: a bar on a terminal, else a line
            every few seconds (runs done, ETA).
        echo: where to print one-line messages (default: print to stdout).
        worlds, threads: runs per chunk, the worlds of one loop (results do not depend on it); its physics threads.

    Raises:
        KeyboardInterrupt: interrupted; everything finished so far is saved and in the tables.
    """
    echo = echo or print
    stream = stream or sys.stderr
    store = ResultStore(out)
    records: list[dict[str, Any] | None] = [None if force else store.stored(s) for s in specs]
    todo = [s for s, r in zip(specs, records, strict=True) if r is None]
    skipped = len(specs) - len(todo)
    log = _Log(Path(out) / LOG)
    _note_skipped(specs, records, log, echo)
    bar = make_progress(len(specs), "runs", "batch", enabled=progress, stream=stream, initial=skipped)
    by_index = {s.index: k for k, s in enumerate(specs)}
    ran, last_tables, interrupted, failing = 0, 0.0, False, False
    try:
        with sigterm_as_interrupt():
            store.write_tables(records)
            for outcome in engine.run(todo, on_start=lambda s, pid: log("start", s, f"pid={pid}"), worlds=worlds,
                                      threads=threads):
                k = by_index[outcome.index]
                records[k] = store.save(specs[k], outcome, provenance)
                log("done", specs[k], f"{outcome.status}{' lost' if outcome.lost else ''}")
                ran += 1
                if bar is not None:
                    bar.update(1)
                if outcome.status != "ok":
                    _print_failure(f"{specs[k].run_id}: failed: {outcome.reason}", bar, stream)
                if time.monotonic() - last_tables > TABLE_INTERVAL_S:
                    store.write_tables(records)
                    last_tables = time.monotonic()
    except BaseException as exc:
        failing, interrupted = True, isinstance(exc, KeyboardInterrupt)
        raise
    finally:
        if bar is not None:
            bar.close()
        _last_tables(store, records, failing)
        log.close()
        if interrupted:
            done = sum(r is not None for r in records)
            echo(f"interrupted: {done} of {len(specs)} runs are saved in {out}; run the same command to resume")
    final = [r for r in records if r is not None]
    failed = [r["row"] for r in final if r["row"]["status"] != "ok"]
    return BatchResult(list(specs), final, skipped, ran, failed)


def _last_tables(store: ResultStore, records: Sequence[dict[str, Any] | None], failing: bool) -> None:
    """The tables once more; when the batch is failing already, a write error here is not reported
    over the first one (a full disk, most likely the same)."""
    try:
        store.write_tables(records)
    except WriteError:
        if not failing:
            raise


def _note_skipped(specs: Sequence[RunSpec], records: Sequence[dict[str, Any] | None], log: _Log,
                  echo: Callable[[str], None]) -> None:
    """Log each run whose stored result is reused, and say how many there are."""
    for s, r in zip(specs, records, strict=True):
        if r is not None:
            log("skip", s)
    skipped = sum(r is not None for r in records)
    if skipped:
        echo(f"skipped {skipped} of {len(specs)} runs: results exist for the same scenario, controllers, seed "
             f"and code version")


def _print_failure(msg: str, bar: Any, stream: TextIO) -> None:
    if bar is not None:  # above the bar, not through it
        bar.write(msg, file=stream)
    else:
        print(msg, file=stream, flush=True)
