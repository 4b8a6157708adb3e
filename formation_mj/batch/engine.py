"""Engines run specs and yield outcomes as they finish: local worker processes (spawned, so each
rebuilds its models from the scenario text) or a Dask cluster, behind one interface.

    with make_engine("local", jobs=4) as engine:
        for outcome in engine.run(specs, worlds=16, threads=1):
            ...

Specs go to workers in chunks (`chunks`): consecutive specs of one scenario text, plant and
duration, run by the worker as the worlds of one loop (`worker.execute_batch`). A worker that
dies (a segfault, SIGKILL, out of memory) costs only its current chunk: each of its runs comes
back as a `lost` outcome naming the cause, and a fresh worker takes its place.
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing as mp
import os
import signal
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any

from formation_mj.batch.specs import RunSpec
from formation_mj.batch.worker import Outcome, execute_batch, lost

OnStart = Callable[[RunSpec, int | None], None]
DASK_HINT = "the dask engine needs dask.distributed: pip install formation-mj[dask]"
SCHEDULER_TIMEOUT_S = 3.0  # connecting to --scheduler; bad input is reported well within 10 s


class EngineUnavailable(RuntimeError):
    """The engine cannot be used here (e.g. dask is not installed); bad input, exit status 2."""


class Engine:
    """Runs specs; `run` yields one `Outcome` per spec, in completion order."""

    name = ""

    def __enter__(self) -> Engine:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def run(self, specs: Sequence[RunSpec], on_start: OnStart | None = None, *, worlds: int = 1,
            threads: int = 1) -> Iterator[Outcome]:
        """Yield one outcome per spec as runs finish; `on_start(spec, worker pid or None)` as each is sent.
        `worlds`: runs per chunk (the worlds of one loop); `threads`: physics threads per chunk."""
        raise NotImplementedError

    def close(self) -> None:
        """Release workers (idempotent)."""


def chunks(specs: Sequence[RunSpec], worlds: int, jobs: int = 1) -> list[list[RunSpec]]:
    """The specs in order, cut into chunks of consecutive specs that share scenario text, plant and
    duration, at most `worlds` each and no larger than spreads them over `jobs` workers."""
    size = max(1, min(int(worlds), math.ceil(len(specs) / max(1, int(jobs)))))
    out: list[list[RunSpec]] = []
    for s in specs:
        last = out[-1] if out else []
        if last and len(last) < size and _one_loop(last[0], s):
            last.append(s)
        else:
            out.append([s])
    return out


def _one_loop(a: RunSpec, b: RunSpec) -> bool:
    """Whether two specs go into one chunk: the same scenario text, plant and duration (the runner
    then puts the runs that can share a loop into one, `sim.loop.loop_key`)."""
    return (a.scenario_text, a.plant, a.duration) == (b.scenario_text, b.plant, b.duration)


def _serve(conn: Connection) -> None:
    """A local worker: run the chunks `(specs, threads)` that arrive on `conn` until None or the
    parent goes away; answer each with the list of its outcomes."""
    # Ctrl-C reaches the whole process group: the parent decides, the worker must not die mid-write.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    import formation_mj.runner  # noqa: F401  (import once, before the first run is timed)

    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        outcomes = execute_batch(*task)
        try:
            conn.send(outcomes)
        except (BrokenPipeError, OSError):
            return


@dataclass
class _Worker:
    process: Any
    conn: Connection
    chunk: list[RunSpec] | None = None


def _death(exitcode: int | None) -> str:
    if exitcode is not None and exitcode < 0:
        try:
            return f"killed by {signal.Signals(-exitcode).name}"
        except ValueError:
            return f"killed by signal {-exitcode}"
    return f"exit code {exitcode}"


class LocalEngine(Engine):
    """`jobs` worker processes started with `spawn`, each running one chunk at a time."""

    name = "local"

    def __init__(self, jobs: int):
        self.jobs = max(1, int(jobs))
        self._ctx = mp.get_context("spawn")
        self._workers: list[_Worker] = []

    def _start(self) -> _Worker:
        parent, child = self._ctx.Pipe()
        proc = self._ctx.Process(target=_serve, args=(child,), daemon=True, name="formation-mj-worker")
        proc.start()
        child.close()
        w = _Worker(proc, parent)
        self._workers.append(w)
        return w

    def _retire(self, w: _Worker) -> None:
        self._workers.remove(w)
        w.conn.close()
        w.process.join(timeout=1)

    def run(self, specs: Sequence[RunSpec], on_start: OnStart | None = None, *, worlds: int = 1,
            threads: int = 1) -> Iterator[Outcome]:
        pending = deque(chunks(specs, worlds, self.jobs))
        while len(self._workers) < min(self.jobs, len(pending)):
            self._start()

        def feed(w: _Worker) -> None:
            if pending and w.chunk is None:
                w.chunk = pending.popleft()
                # a worker that died idle: the wait below sees it gone and reports these runs as lost
                with contextlib.suppress(BrokenPipeError, OSError):
                    w.conn.send((w.chunk, threads))
                if on_start is not None:
                    for spec in w.chunk:
                        on_start(spec, w.process.pid)

        for w in list(self._workers):
            feed(w)
        while any(w.chunk is not None for w in self._workers):
            busy = [w for w in self._workers if w.chunk is not None]
            wait([w.conn for w in busy] + [w.process.sentinel for w in busy])
            for w in busy:
                outcomes, broken = None, False
                if w.conn.poll():
                    try:
                        outcomes = w.conn.recv()
                    except (EOFError, OSError):
                        broken = True
                if outcomes is not None:
                    w.chunk = None
                    feed(w)
                    yield from outcomes
                elif broken or not w.process.is_alive():
                    w.process.join(timeout=5)
                    chunk = w.chunk or []
                    self._retire(w)
                    if pending:
                        feed(self._start())
                    why = f"worker process died ({_death(w.process.exitcode)}) during the run"
                    yield from (lost(spec, why) for spec in chunk)

    def close(self) -> None:
        for w in self._workers:
            if w.chunk is None:
                with contextlib.suppress(BrokenPipeError, OSError):
                    w.conn.send(None)
        for w in self._workers:
            if w.chunk is not None:  # interrupted mid-run: its result is not wanted any more
                w.process.terminate()
            w.process.join(timeout=5)
            if w.process.is_alive():
                w.process.kill()
                w.process.join(timeout=5)
            w.conn.close()
        self._workers.clear()


class DaskEngine(Engine):
    """`dask.distributed`: a LocalCluster of `jobs` single-threaded worker processes, or the
    scheduler at `address`. Workers receive chunks of specs (scenario text included) and run
    `execute_batch`."""

    name = "dask"

    def __init__(self, jobs: int, address: str | None = None):
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise EngineUnavailable(DASK_HINT) from None
        self.jobs = max(1, int(jobs))
        self._cluster: Any = None
        self._client: Any = None
        if address:
            try:
                self._client = Client(address, timeout=SCHEDULER_TIMEOUT_S)
            except (OSError, TimeoutError, ValueError) as exc:  # refused, unresolvable, silent, malformed
                raise EngineUnavailable(f"--scheduler: no Dask scheduler answered at {address} within "
                                        f"{SCHEDULER_TIMEOUT_S:g} s ({type(exc).__name__}): expected a running "
                                        f"scheduler's address, e.g. tcp://host:8786") from None
        else:
            self._cluster = LocalCluster(n_workers=self.jobs, threads_per_worker=1, processes=True,
                                         dashboard_address=None)
            self._client = Client(self._cluster)

    def run(self, specs: Sequence[RunSpec], on_start: OnStart | None = None, *, worlds: int = 1,
            threads: int = 1) -> Iterator[Outcome]:
        from dask.distributed import as_completed

        futures = {}
        for chunk in chunks(specs, worlds, self.jobs):
            first = chunk[0]
            fut = self._client.submit(execute_batch, chunk, threads, pure=False,
                                      key=f"formation-mj-{first.run_id}-{os.getpid()}-{first.index}")
            futures[fut.key] = (fut, chunk)
            if on_start is not None:
                for s in chunk:
                    on_start(s, None)
        try:
            for fut in as_completed([f for f, _ in futures.values()]):
                chunk = futures[fut.key][1]
                try:
                    outcomes = fut.result()
                except Exception as exc:  # KilledWorker and friends: the chunk is lost, the batch goes on
                    outcomes = [lost(s, f"dask lost the run: {type(exc).__name__}: {exc}") for s in chunk]
                yield from outcomes
        finally:
            for fut, _ in futures.values():
                if not fut.done():
                    fut.cancel()

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None


def check_scheduler(address: str) -> None:
    """Refuse a `--scheduler` address where nothing accepts a connection, before any planning:
    a plain TCP connect with a short timeout (Dask's own client waits 30 s, then raises OSError).

    Raises:
        EngineUnavailable: the address is malformed or nothing answers there.
    """
    import socket
    from urllib.parse import urlsplit

    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    try:
        host, port = parts.hostname, parts.port
    except ValueError:
        host = port = None
    if parts.scheme not in ("tcp", "tls") or not host or port is None:
        raise EngineUnavailable(f"--scheduler: {address!r} is not a scheduler address: expected tcp://HOST:PORT")
    try:
        with socket.create_connection((host, port), timeout=SCHEDULER_TIMEOUT_S):
            pass
    except OSError as exc:
        raise EngineUnavailable(f"--scheduler: no Dask scheduler answered at {address} within {SCHEDULER_TIMEOUT_S:g} s "
                                f"({exc.strerror or type(exc).__name__}): expected a running scheduler's address") from None


def make_engine(name: str, jobs: int, scheduler: str | None = None) -> Engine:
    """`local` or `dask` (`scheduler`: a Dask scheduler address; None starts a LocalCluster)."""
    if name == "local":
        if scheduler:
            raise EngineUnavailable("--scheduler needs --engine dask")
        return LocalEngine(jobs)
    if name == "dask":
        return DaskEngine(jobs, scheduler)
    raise EngineUnavailable(f"unknown engine {name!r}; expected local or dask")
