"""What the filter did, in the reports: the recording plots its per-step arrays when the run was
filtered (and not otherwise), results.md has a line per filtered run with its numbers, and a
world's deadlock time is the time during which any of its robots was deadlocked."""

from __future__ import annotations

import numpy as np
import pytest

from formation_mj.batch.report import VariantRuns, filter_markdown, results_markdown
from formation_mj.cbf.report import world_deadlock
from formation_mj.outcome import write_rerun
from tests.cbf.test_filter import drive, head_on
from tests.record.test_rerun_recording import read, series


@pytest.fixture(scope="module")
def runs():
    """The head-on pair, filtered and not (it touches then)."""
    [on] = drive(head_on("velocity", filtered=True), "mujoco")
    [off] = drive(head_on("velocity", filtered=False), "mujoco")
    return on, off


def test_a_filtered_run_s_recording_plots_the_filter_s_arrays(runs, tmp_path) -> None:
    on, off = runs
    assert on.trajectory["filter_changed"].any()
    got = read(write_rerun(on, tmp_path / "on.rrd"))
    for name in ("a", "b"):
        i = ["a", "b"].index(name)
        t, dev = series(got[f"/plots/{name}/filter_deviation_acc"], "Scalars:scalars")
        assert np.allclose([v[0] for v in dev], on.trajectory["filter_deviation_acc"][:, i])
        t, flag = series(got[f"/plots/{name}/filter_changed"], "Scalars:scalars")
        changed = on.trajectory["filter_changed"][:, i]
        # a 0/1 step series sampled where the flag changes: at each sample time, the flag there
        at = np.rint(t / (on.trajectory["t"][1] - on.trajectory["t"][0])).astype(int)
        assert np.array_equal(np.array([v[0] for v in flag]) > 0.5, changed[at]) and len(at) > 2
        assert f"/plots/{name}/filter_fallback" in got and f"/plots/{name}/filter_deviation" in got
    plain = read(write_rerun(off, tmp_path / "off.rrd"))
    assert not [p for p in plain if "filter" in p]  # unfiltered: no filter plots


def _group(rows: list[dict]) -> VariantRuns:
    return VariantRuns("head_on.toml", "head_on", "safety.filter.type=cbf", [], rows)


def test_results_md_has_a_line_per_filtered_run_and_none_without_the_filter(runs) -> None:
    on, _ = runs
    f = on.metrics["safety_filter"]
    row = {"run_id": "head_on_cbf_s0", "seed": 0, "status": "ok", "min_clearance_m": on.metrics["min_clearance_m"],
           **{f"safety_filter.{k}": v for k, v in f.items() if isinstance(v, int | float)}}
    lines = filter_markdown([_group([row]), _group([{"run_id": "head_on_none_s0", "seed": 0, "status": "ok"}])])
    assert lines[0] == "## Safety filter"
    [line] = [s for s in lines if "head_on_" in s]
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[3] == "`head_on_cbf_s0`"
    assert int(cells[4]) == f["steps_changed"] > 0
    assert np.isclose(float(cells[5]), f["deviation_cost"], rtol=1e-3)
    assert np.isclose(float(cells[7]), on.metrics["min_clearance_m"], rtol=1e-3) and float(cells[7]) > 0
    assert cells[8:10] == ["0", "0"]  # no failed program, no braking
    assert filter_markdown([_group([{"run_id": "x", "seed": 0, "status": "ok"}])]) == []
    assert "## Safety filter" in results_markdown([_group([row])], "t")


def test_a_world_s_deadlock_is_the_union_of_its_robots_spells() -> None:
    n, period = 600, 0.01
    vel = np.zeros((n, 2, 3))
    vel[:, :, 0] = 0.2
    vel[100:300, 0, 0] = 0.0  # a: 2 s still
    vel[200:400, 1, 0] = 0.0  # b: 2 s still, 1 s of it with a
    vel[500:550, 1, 0] = 0.0  # b: 0.5 s: too short to count
    traj = {"vel": vel, "position_error": np.full((n, 2), 0.3), "pose": np.zeros((n, 2, 3)),
            "robot_reference": np.zeros((n, 2, 3))}
    assert np.isclose(world_deadlock(traj, period), 3.0)
    traj["position_error"] = np.full((n, 2), 0.01)  # at their goals: not deadlocked
    assert world_deadlock(traj, period) == 0.0


def test_a_trajectory_without_metrics_counts_as_filtered_where_the_filter_acted() -> None:
    from formation_mj.record.rerun_log import filtered

    quiet = {"filter_changed": np.zeros((5, 2), bool), "filter_fallback": np.zeros((5, 2), bool)}
    assert not filtered(quiet, None) and not filtered(quiet, {"collision": False})
    assert filtered(quiet, {"safety_filter": {"steps_changed": 0}})  # on, and never needed
    braked = {**quiet, "filter_fallback": np.eye(5, 2, dtype=bool)}
    assert filtered(braked, None)
