"""Progress without a terminal: one line every few seconds with the simulated time or the runs
done and an ETA; a bar on a terminal; nothing under --quiet."""

from __future__ import annotations

import io
from pathlib import Path

from formation_mj import progress as progress_mod
from formation_mj.cli import main
from formation_mj.progress import ProgressLines, progress

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "triangle_line.toml"


def test_lines_are_rate_limited_and_carry_an_eta():
    stream = io.StringIO()
    lines = ProgressLines(10.0, "sim-s", "demo", stream, interval=3600.0)
    for t in range(1, 11):
        lines.update_to(float(t))
    assert stream.getvalue() == ""  # within one interval: silent
    lines = ProgressLines(10.0, "sim-s", "demo", stream, interval=0.0)
    lines.update_to(5.0)
    assert stream.getvalue().startswith("demo: 5.0/10.0 sim-s done, ETA ")


def test_choice_of_display():
    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    assert isinstance(progress(1.0, "runs", "x", stream=io.StringIO()), ProgressLines)
    assert progress(1.0, "runs", "x", enabled=False, stream=io.StringIO()) is None
    bar = progress(1.0, "runs", "x", stream=Tty())
    assert not isinstance(bar, ProgressLines)
    bar.close()


def test_run_without_a_terminal_prints_progress_lines(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(progress_mod, "LINE_INTERVAL_S", 0.0)
    assert main(["run", str(SCENARIO), "--duration", "0.2", "--plant", "nominal", "--out", str(tmp_path / "o")]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err and all(" sim-s done, ETA " in line for line in err)
    assert err[-1].startswith("triangle_line: 0.2/0.2 sim-s")
    assert main(["run", str(SCENARIO), "--duration", "0.2", "--plant", "nominal", "--out", str(tmp_path / "q"),
                 "--quiet"]) == 0
    assert capsys.readouterr().err == ""


def test_batch_without_a_terminal_prints_runs_done(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(progress_mod, "LINE_INTERVAL_S", 0.0)
    assert main(["compare", str(SCENARIO), "--duration", "0.05", "--plant", "nominal", "--seeds", "2", "--jobs", "1",
                 "--out", str(tmp_path / "c")]) == 0
    err = capsys.readouterr().err
    assert "batch: 1/2 runs done, ETA " in err and "batch: 2/2 runs done" in err


def test_lines_come_every_interval_even_while_no_update_arrives():
    """A batch of 16 worlds reports its runs when the chunk ends: 2 lines in 41 s, the first at
    36 s, when lines were printed on updates only. Now one line per interval from the start."""
    import time

    class Stamped(io.StringIO):
        def __init__(self) -> None:
            super().__init__()
            self.times: list[float] = []

        def write(self, text: str) -> int:
            if text.strip():
                self.times.append(time.monotonic())
            return super().write(text)

    stream = Stamped()
    start = time.monotonic()
    lines = ProgressLines(12, "runs", "batch", stream, interval=0.1)
    time.sleep(1.05)  # no update at all
    lines.update_to(12)
    lines.close()
    gaps = [b - a for a, b in zip([start, *stream.times[:-1]], stream.times, strict=True)]
    assert 10 <= len(stream.times) <= 12, stream.getvalue()  # ten ticks and the closing line
    assert gaps[0] < 0.2 and max(gaps[:-1]) < 0.2
    assert stream.getvalue().splitlines()[0] == "batch: 0/12 runs done, ETA ?"
    assert stream.getvalue().splitlines()[-1].startswith("batch: 12/12 runs done")
    n = len(stream.times)
    time.sleep(0.3)
    assert len(stream.times) == n  # closed: silent


def test_the_figures_phase_of_a_batch_prints_progress_lines_too(monkeypatch, capsys):
    """After the runs, a batch's figures and reports took about 25 s without a line; now the
    progress lines go on while they are written."""
    import contextlib
    import time
    from types import SimpleNamespace

    from formation_mj import progress as progress_module
    from formation_mj.batch import compare

    monkeypatch.setattr(progress_module, "LINE_INTERVAL_S", 0.05)
    monkeypatch.setattr(compare, "make_engine", lambda *a: contextlib.nullcontext())
    monkeypatch.setattr(compare, "run_batch", lambda *a, **k: "result")
    monkeypatch.setattr(compare, "write_reports", lambda *a, **k: time.sleep(0.3))
    plan = SimpleNamespace(seedless=[], not_applicable=[], specs=[], provenance={})
    assert compare.run_plan(plan, "unused", title="t") == "result"
    lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("figures and reports:")]
    assert len(lines) >= 4, lines  # one every 0.05 s over the 0.3 s of figures
    assert lines[-1] == "figures and reports: 1/1 reports done, ETA 0 s"
