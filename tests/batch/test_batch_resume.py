"""An interrupted compare keeps every finished run and the same command resumes it: start 8 runs
(in chunks of 2 worlds), SIGKILL a busy worker (its chunk is lost), SIGTERM the batch, rerun;
nothing finished is computed again."""

import contextlib
import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

SCENARIO = str(Path(__file__).resolve().parents[2] / "scenarios" / "triangle_line.toml")
RUNS = 12  # enough that the batch is still running when the test interrupts it


def _command(out: Path) -> list[str]:
    return [sys.executable, "-m", "formation_mj.cli", "compare", SCENARIO, "--seeds", str(RUNS), "--jobs", "2",
            "--worlds", "2", "--duration", "2.0", "--out", str(out), "--quiet"]


def _records(out: Path) -> dict[Path, dict]:
    found = {}
    for p in (out / "runs").glob("*/row.json"):
        with contextlib.suppress(OSError, ValueError):  # only guards a rename race; files are atomic
            found[p] = json.loads(p.read_text())
    return found


def _wait(predicate, timeout: float, proc: subprocess.Popen) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        if proc.poll() is not None:
            return predicate()
        time.sleep(0.05)
    return False


def _busy_worker(out: Path) -> int | None:
    """A worker pid with a run started and not done, from batch.log."""
    busy: dict[str, int] = {}
    for line in (out / "batch.log").read_text().splitlines():
        _, event, run_id, *rest = line.split()
        if event == "start":
            busy[run_id] = int(rest[0].removeprefix("pid="))
        elif event == "done":
            busy.pop(run_id, None)
    return next(iter(busy.values()), None)


def test_killed_compare_keeps_finished_runs_and_resumes(tmp_path):
    out = tmp_path / "out"
    env = {**os.environ, "MUJOCO_GL": "disable"}
    proc = subprocess.Popen(_command(out), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        assert _wait(lambda: len(_records(out)) >= 3, 120, proc), proc.communicate()
        pid = _busy_worker(out)
        lost = False
        if pid is not None:
            os.kill(pid, signal.SIGKILL)
            lost = _wait(lambda: any(not r["final"] for r in _records(out).values()), 20, proc)
        proc.send_signal(signal.SIGTERM)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    first = _records(out)
    assert proc.returncode == 130, stderr
    assert "run the same command to resume" in stdout
    finished = {p: p.stat().st_mtime_ns for p, r in first.items() if r["final"]}
    assert len(finished) >= 3
    with (out / "results.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(first)  # the tables hold every saved run
    if lost:  # the run of the killed worker is a failed row naming the cause
        crashed = [r for r in rows if r["status"] == "failed"]
        assert crashed and all("worker process died (killed by SIGKILL)" in r["reason"] for r in crashed)

    logged = len((out / "batch.log").read_text().splitlines())
    again = subprocess.run(_command(out), capture_output=True, text=True, env=env, timeout=300)
    assert again.returncode == 0, again.stderr
    assert f"skipped {len(finished)} of {RUNS} runs" in again.stdout
    with (out / "results.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == RUNS and all(r["status"] == "ok" for r in rows)
    assert [int(r["seed"]) for r in rows] == list(range(RUNS))
    for p, mtime in finished.items():
        assert p.stat().st_mtime_ns == mtime, f"{p.parent.name} was computed again"
    second = [line.split() for line in (out / "batch.log").read_text().splitlines()[logged:]]
    started = {words[2] for words in second if words[1] == "start"}
    assert len(started) == RUNS - len(finished)
    assert not started & {p.parent.name for p in finished}
