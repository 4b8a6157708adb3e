"""Batches as worlds (`--worlds N`): a compare run 4 worlds to a loop gives the results of one run
at a time, byte for byte and array for array; a resumed batch computes only the missing runs and
matches; a bad-input spec fails alone in its chunk, and a batched loop that raises costs no run;
chunks keep one scenario text, plant and duration; `--jobs x --threads` beyond the cores is bad
input."""

import argparse
import csv
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from formation_mj.batch.engine import chunks
from formation_mj.batch.plan import plan_runs
from formation_mj.batch.worker import execute_batch
from formation_mj.batch_cli import _jobs
from formation_mj.cli import main
from formation_mj.record.files import read_npz

ROOT = Path(__file__).resolve().parents[2]
JITTER = '\n[start_jitter]\nposition_m = 0.01\nheading_deg = 2.0\nrobots = "followers"\n'  # seeds differ
SEEDS = 4


def compare(scenario: Path, out: Path, worlds: int) -> int:
    return main(["compare", str(scenario), "--controllers", "follower=l_psi_fl,apf", "--seeds", str(SEEDS),
                 "--duration", "1.0", "--jobs", "1", "--worlds", str(worlds), "--out", str(out), "--quiet"])


def read_rows(out: Path) -> list[dict[str, str]]:
    with (out / "results.csv").open(newline="") as f:
        return list(csv.DictReader(f))


def assert_same_trajectories(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    assert a.keys() == b.keys()
    for key in a:
        assert a[key].dtype == b[key].dtype and a[key].shape == b[key].shape, key
        assert np.array_equal(a[key], b[key], equal_nan=a[key].dtype.kind == "f"), key


def assert_same_batches(a: Path, b: Path) -> None:
    assert (a / "results.csv").read_bytes() == (b / "results.csv").read_bytes()  # no wall times in it
    for r in read_rows(a):
        assert_same_trajectories(read_npz(a / "runs" / r["run_id"] / "trajectory.npz"),
                                 read_npz(b / "runs" / r["run_id"] / "trajectory.npz"))


@pytest.fixture(scope="module")
def batches(tmp_path_factory):
    """2 follower laws x 4 jittered seeds, 1 s each: one run at a time, and 4 worlds to a loop."""
    root = tmp_path_factory.mktemp("worlds")
    scenario = root / "jittered_triangle.toml"
    scenario.write_text((ROOT / "scenarios" / "triangle_line.toml").read_text() + JITTER)
    one, four = root / "worlds1", root / "worlds4"
    assert compare(scenario, one, worlds=1) == 0
    assert compare(scenario, four, worlds=4) == 0
    return {"scenario": scenario, "one": one, "four": four}


def test_four_worlds_give_the_results_of_one_run_at_a_time(batches):
    rows = read_rows(batches["four"])
    assert len(rows) == 2 * SEEDS and all(r["status"] == "ok" for r in rows)
    by_law = [[r for r in rows if r["follower_controller"] == law] for law in ("l_psi_fl", "apf")]
    for law_rows in by_law:  # the jitter makes every seed another run
        assert len({r["f1.distance_error_rms_m"] for r in law_rows}) == SEEDS
    log = (batches["four"] / "batch.log").read_text().splitlines()
    assert sum(" start " in line for line in log) == 2 * SEEDS
    assert len({line.split()[-1] for line in log if " start " in line}) == 1  # one worker ran both chunks
    assert_same_batches(batches["one"], batches["four"])


@pytest.mark.slow  # resuming runs one at a time is in the default suite (tests/batch/test_batch_resume.py)
def test_a_resumed_batch_computes_only_the_missing_runs_and_matches(batches, capsys):
    out = batches["four"]
    rows = read_rows(out)
    gone = {rows[1]["run_id"], rows[6]["run_id"]}  # one of each law: one chunk of two worlds
    for run_id in gone:
        shutil.rmtree(out / "runs" / run_id)
    kept = {p: p.stat().st_mtime_ns for p in (out / "runs").glob("*/row.json")}
    logged = len((out / "batch.log").read_text().splitlines())
    assert compare(batches["scenario"], out, worlds=4) == 0
    assert f"skipped {2 * SEEDS - 2} of {2 * SEEDS} runs" in capsys.readouterr().out
    assert {p: p.stat().st_mtime_ns for p in kept} == kept
    again = [line.split() for line in (out / "batch.log").read_text().splitlines()[logged:]]
    assert {words[2] for words in again if words[1] == "start"} == gone
    assert_same_batches(batches["one"], out)


def test_a_bad_input_spec_fails_alone_in_its_chunk(batches):
    specs = plan_runs([str(batches["scenario"])], controllers={"follower": ["l_psi_fl"]}, seeds=3,
                      duration=1.0).specs
    bad = replace(specs[1], overrides=(("robots[1].l_d", -0.1),))  # the plan refuses it; a worker must too
    outcomes = execute_batch([specs[0], bad, specs[2]])
    assert [o.index for o in outcomes] == [s.index for s in specs]
    assert outcomes[1].status == "failed" and outcomes[1].reason.startswith("bad input: ")
    assert "robots[1].l_d" in outcomes[1].reason and not outcomes[1].trajectory
    for k in (0, 2):  # the others are the runs of the compare, array for array
        assert outcomes[k].status == "ok", outcomes[k].reason
        assert_same_trajectories(outcomes[k].trajectory,
                                 read_npz(batches["one"] / "runs" / specs[k].run_id / "trajectory.npz"))
    assert all(o.total_wall_s > 0 for o in outcomes)


def test_a_batched_loop_that_raises_runs_each_spec_alone(batches, monkeypatch):
    from formation_mj.simulation import Simulation

    class Broken(Simulation):
        def run(self):
            if self.worlds > 1:
                raise RuntimeError("a bug in the batched loop")
            return super().run()

    monkeypatch.setattr("formation_mj.runner.Simulation", Broken)
    specs = plan_runs([str(batches["scenario"])], controllers={"follower": ["apf"]}, seeds=2, duration=1.0).specs
    outcomes = execute_batch(specs)
    for spec, o in zip(specs, outcomes, strict=True):  # run alone: still the runs of the compare
        assert o.status == "ok", o.reason
        assert_same_trajectories(o.trajectory, read_npz(batches["one"] / "runs" / spec.run_id / "trajectory.npz"))


def test_chunks_keep_one_scenario_plant_and_duration_and_spread_over_the_jobs():
    scenario = str(ROOT / "scenarios" / "triangle_line.toml")
    specs = plan_runs([scenario], seeds=6, duration=0.5, check_start=False).specs
    other = [replace(s, index=6 + s.index, plant="nominal") for s in specs[:2]]
    longer = [replace(specs[0], index=8, duration=1.0)]
    text = [replace(specs[0], index=9, scenario_text=specs[0].scenario_text + "\n")]
    rerun = [replace(s, index=10 + s.index, rerun=f"/tmp/{s.index}.rrd") for s in specs[:2]]
    every = [*specs, *other, *longer, *text, *rerun]
    # runs that write files share the loop too (their files are written from their results)
    assert [[s.index for s in c] for c in chunks(every, worlds=4)] == [[0, 1, 2, 3], [4, 5], [6, 7], [8], [9], [10, 11]]
    assert [len(c) for c in chunks(specs, worlds=16, jobs=2)] == [3, 3]  # both workers get a share
    assert [len(c) for c in chunks(specs, worlds=1, jobs=2)] == [1] * 6
    assert chunks([], worlds=4) == []


def _namespace(jobs: int | None, threads: int, scheduler: str | None = None) -> argparse.Namespace:
    return argparse.Namespace(jobs=jobs, threads=threads, scheduler=scheduler)


def test_jobs_default_to_the_cores_over_the_threads(monkeypatch):
    monkeypatch.setattr("os.cpu_count", lambda: 8)
    assert _jobs(_namespace(None, 1)) == 8
    assert _jobs(_namespace(None, 3)) == 2
    assert _jobs(_namespace(2, 4)) == 2
    monkeypatch.setattr("os.cpu_count", lambda: 2)
    assert _jobs(_namespace(None, 2)) == 1
    assert _jobs(_namespace(4, 4, "tcp://host:8786")) == 4  # a remote cluster's workers run elsewhere


@pytest.mark.parametrize("args", [["--jobs", "2", "--threads", "2"], ["--threads", "3"]])
def test_more_jobs_x_threads_than_cores_exits_2_before_anything_runs(tmp_path, capsys, monkeypatch, args):
    monkeypatch.setattr("os.cpu_count", lambda: 2)
    out = tmp_path / "out"
    scenario = str(ROOT / "scenarios" / "triangle_line.toml")
    assert main(["compare", scenario, "--duration", "0.1", "--out", str(out), "--quiet", *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error: " in err and "expected jobs x threads <= 2" in err, err
    assert not out.exists()
