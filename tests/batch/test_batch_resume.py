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

import pytest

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


def _compare(out: Path, *extra: str) -> list[str]:
    return ["compare", SCENARIO, "--seeds", "3", "--jobs", "1", "--worlds", "1", "--duration", "0.2", "--out", str(out),
            "--quiet", *extra]


@pytest.mark.slow  # the default suite resumes a killed compare (above)
def test_resume_reruns_a_finished_run_whose_files_were_damaged(tmp_path, capsys):
    """row.json records each file's SHA-256: a truncated trajectory.npz, an emptied metrics.json or
    an edited scenario.toml is run again; the untouched run is skipped."""
    from formation_mj.cli import main

    out = tmp_path / "out"
    assert main(_compare(out)) == 0
    folders = sorted(p.parent for p in (out / "runs").glob("*/row.json"))
    assert len(folders) == 3
    npz = folders[0] / "trajectory.npz"
    npz.write_bytes(npz.read_bytes()[: npz.stat().st_size // 2])
    (folders[1] / "metrics.json").write_text("")
    capsys.readouterr()
    assert main(_compare(out)) == 0
    assert "(2 run now, 1 skipped as already done)" in capsys.readouterr().out
    for f in folders:
        assert json.loads((f / "metrics.json").read_text())["sim_time_s"] > 0
    with np_load(folders[0] / "trajectory.npz") as z:
        assert len(z["t"]) == 21  # 0.2 s at 10 ms, both ends


def np_load(path: Path):
    import numpy as np

    return np.load(path)


def test_a_failed_write_mid_batch_is_one_line_exit_3_and_the_rerun_continues(tmp_path, capsys, monkeypatch):
    """The disk fills after the first run (ENOSPC from the second trajectory.npz): one line naming
    the file, exit 3, the first run kept; the same command then runs only the other two."""
    import errno

    import formation_mj.record.files as files
    from formation_mj.cli import main

    real, calls = files.atomic_write, []

    def full_disk(path, write):
        if Path(path).name == "trajectory.npz":
            calls.append(path)
            if len(calls) == 2:
                real(path, lambda f: (_ for _ in ()).throw(OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))))
        return real(path, write)

    monkeypatch.setattr(files, "atomic_write", full_disk)
    out = tmp_path / "out"
    assert main(_compare(out)) == 3
    err = [line for line in capsys.readouterr().err.strip().splitlines() if not line.startswith("warning: ")]
    assert len(err) == 1 and "Traceback" not in err[0], err
    assert err[0].startswith(f"error: cannot write {out}/runs/") and "trajectory.npz: No space left on device" in err[0]
    assert len(list((out / "runs").glob("*/row.json"))) == 1
    assert not list(out.rglob("*.tmp"))  # the half-written temporary file is gone
    monkeypatch.setattr(files, "atomic_write", real)
    assert main(_compare(out)) == 0
    assert "(2 run now, 1 skipped as already done)" in capsys.readouterr().out


def test_a_file_size_limit_is_one_line_naming_the_file(tmp_path):
    """`ulimit -f` (RLIMIT_FSIZE): Python ignores SIGXFSZ, so the write fails with EFBIG; the run
    exits 3 with one line naming the file, not a traceback."""
    import resource

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (20 * 1024, 20 * 1024))

    out = tmp_path / "r"
    proc = subprocess.run([sys.executable, "-m", "formation_mj.cli", "run", SCENARIO, "--duration", "1", "--out", str(out),
                           "--quiet"], capture_output=True, text=True, timeout=120, preexec_fn=limit,
                          env={**os.environ, "MUJOCO_GL": "disable"})
    assert proc.returncode == 3, proc.stderr
    assert proc.stderr.strip() == f"error: cannot write {out / 'trajectory.npz'}: File too large"
    assert not list(out.glob(".*.tmp"))


def test_batch_log_on_a_full_device_is_a_write_error_naming_it():
    """batch.log is appended, not renamed into place: on a full disk (/dev/full: ENOSPC) it fails
    as every other output does, a WriteError naming the file, not a bare OSError."""
    import pytest

    from formation_mj.batch.execute import _Log
    from formation_mj.batch.specs import RunSpec
    from formation_mj.record.files import WriteError

    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full here")
    log = _Log(Path("/dev/full"))
    spec = RunSpec(0, "s.toml", "", (), (), 0, "nominal", 1.0, (), None, "s", "0" * 64, "a", "b", ())
    with pytest.raises(WriteError, match=r"^cannot write /dev/full: No space left on device$"):
        log("start", spec)
    log.close()
