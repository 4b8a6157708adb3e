"""`formation-mj compare`: one row per run with every metric, failed runs as rows, figures with
one line per compared controller, bit-identical results with --jobs 1 and --jobs 2, bad input."""

import csv
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from formation_mj.batch import figures
from formation_mj.batch.results import cell, flatten_metrics
from formation_mj.cli import main
from formation_mj.record.files import read_npz

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = [str(ROOT / "scenarios" / "triangle_line.toml"), str(ROOT / "scenarios" / "omni_wedge_line.toml")]
LAWS = ["l_psi_fl", "batch_test_soft", "batch_test_boom"]
DURATION = "0.3"

PLUGIN = '''
import numpy as np

from formation_mj.control.base import Command, Controller
from formation_mj.control.controllers import register_controller
from formation_mj.control.laws.l_psi_fl import LPsiFL


@register_controller("batch_test_boom")
class Boom(Controller):
    role = "follower"
    defaults = {}

    def reset(self, obs):
        self.k = 0

    def step(self, obs):
        self.k += 1
        if self.k > 3:
            raise RuntimeError("boom from the test plugin")
        return Command("velocity", np.zeros(2))


@register_controller("batch_test_soft")
class Soft(LPsiFL):  # the same law with slower rates than either scenario's: a second healthy law
    defaults = {"alpha1": 0.5, "alpha2": 0.5}
'''


def write_plugin(folder: Path) -> Path:
    path = folder / "batch_test_laws.py"
    path.write_text(PLUGIN)
    return path


def compare(out: Path, plugin: Path, jobs: int, *extra: str) -> int:
    return main(["compare", *SCENARIOS, "--controllers", f"follower={','.join(LAWS)}", "--plugin", str(plugin),
                 "--duration", DURATION, "--jobs", str(jobs), "--out", str(out), "--quiet", *extra])


def read_rows(out: Path, name: str = "results.csv") -> list[dict[str, str]]:
    with (out / name).open(newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    """2 scenarios x 3 follower laws (one raises) x 1 seed, on 2 workers."""
    root = tmp_path_factory.mktemp("compare")
    plugin = write_plugin(root)
    out = root / "jobs2"
    status = compare(out, plugin, 2, "--rerun-dir", str(root / "recordings"))
    return {"out": out, "status": status, "plugin": plugin, "root": root}


def test_one_row_per_run_with_every_metric(batch):
    rows = read_rows(batch["out"])
    assert len(rows) == len(SCENARIOS) * len(LAWS)
    assert len({r["run_id"] for r in rows}) == len(rows)
    assert [(r["scenario"], r["follower_controller"]) for r in rows] == [
        (Path(s).stem, law) for s in SCENARIOS for law in LAWS]  # matrix order, not completion order
    header = list(rows[0])
    assert not any("wall_time" in h or "total_wall" in h or "real_time" in h for h in header)  # contacts.robot_wall.* is a metric
    for r in rows:
        metrics = json.loads((batch["out"] / "runs" / r["run_id"] / "metrics.json").read_text())
        flat = flatten_metrics(metrics)
        for key, value in flat.items():  # every metric is a column, with the value of metrics.json
            assert key in r, key
            assert r[key] == cell(value), key
        assert r["scenario_sha256"] == metrics["provenance"]["scenario_sha256"]
        assert r["git"] and r["mujoco_version"] and r["formation_mj_version"]
        if r["status"] != "ok":
            continue
        for robot in ("leader", "f1", "f2"):
            for name in ("control_effort_n2m2s", "torque_tv_per_s", "command0_tv_per_s",
                         "command1_sign_changes_per_s", "wheel0_saturation_fraction"):
                assert r[f"{robot}.{name}"] != "", (r["run_id"], robot, name)
        undefined = [k for k, v in flat.items() if v is None]
        # in 0.3 s nobody settles, the shipped scenarios have no obstacles, and nothing touches (no
        # penetration depth, no expected contact): nothing else may be missing
        assert all(k.endswith(("settling_time_s", "min_obstacle_clearance_m", "max_penetration_m", "expected_contact"))
                   for k in undefined), undefined
        assert float(r["formation.min_interrobot_distance_m"]) > 0.0  # the shipped starts leave gaps
        assert r["formation.robot_contacts"] == "0"


def test_a_raising_law_is_a_failed_row_and_the_others_complete(batch):
    assert batch["status"] == 3
    rows = read_rows(batch["out"])
    for r in rows:
        if r["follower_controller"] == "batch_test_boom":
            assert r["status"] == "failed"
            assert "raised RuntimeError" in r["reason"] and "boom from the test plugin" in r["reason"]
            assert "step 3" in r["reason"]
        else:
            assert r["status"] == "ok", r["reason"]


def test_reports_and_timings_are_written(batch):
    out = batch["out"]
    timings = read_rows(out, "timings.csv")
    assert [t["run_id"] for t in timings] == [r["run_id"] for r in read_rows(out)]
    assert all(float(t["wall_time_s"]) > 0 and float(t["real_time_factor"]) > 0 for t in timings)
    md = (out / "results.md").read_text()
    assert "± " in md or "| 1/1 |" in md
    report = (out / "report.md").read_text()
    for png in sorted((out / "figures").glob("*.png")):
        assert f"figures/{png.name}" in report


def test_figures_have_one_line_per_compared_controller(batch):
    out = batch["out"]
    pngs = sorted((out / "figures").glob("*.png"))
    for s in SCENARIOS:
        for kind in ("paths", "errors", "inputs", "diagnostics"):
            png = out / "figures" / f"{Path(s).stem}_{kind}.png"
            assert png in pngs and png.stat().st_size > 10_000, png
            assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = [r for r in read_rows(out) if r["scenario"] == "triangle_line"]
    shown = [figures.Shown(r["follower_controller"], read_npz(out / "runs" / r["run_id"] / "trajectory.npz"))
             for r in rows]
    figs = figures.scenario_figures(shown, "triangle_line")
    labels = [s.label for s in shown]
    for fig in figs.values():  # one figure legend naming every compared law
        assert sorted(t.get_text() for t in fig.legends[0].get_texts()) == sorted(labels) or fig is figs["paths"]
    err = [ax for ax in figs["errors"].axes if ax.get_visible()]
    assert len(err) == 1 + 4  # leader tracking; f1, f2 x distance, bearing
    for ax in err:
        assert len(ax.get_lines()) == len(labels)
        for line in ax.get_lines():
            assert len(line.get_xdata()) > 1
    lengths = sorted(len(line.get_ydata()) for line in err[1].get_lines())
    assert lengths[0] < lengths[-1] == 31  # the failed run stops at step 3
    full = [line.get_ydata() for line in err[1].get_lines() if len(line.get_ydata()) == 31]
    assert not np.allclose(full[0], full[1])  # slower rates: another curve
    for ax in figs["inputs"].axes:
        if ax.get_visible() and "f1" in ax.get_title():
            assert len(ax.get_lines()) == 2 * len(labels), ax.get_title()  # raw trace + moving average each
    paths = [line for ax in figs["paths"].axes for line in ax.get_lines() if (line.get_gid() or "").startswith("path:")]
    assert len(paths) == 3 * len(labels)  # every robot's path for every controller
    assert [ax.get_title() for ax in figs["paths"].axes] == labels
    diag_titles = [ax.get_title() for ax in figs["diagnostics"].axes]
    assert "f1: l (l_psi_fl, batch_test_soft)" in diag_titles and "leader: e1 (kanayama)" in diag_titles


def test_one_rerun_recording_per_run(batch):
    for r in read_rows(batch["out"]):  # failed runs too: their recording shows how they failed
        rrd = batch["root"] / "recordings" / f"{r['run_id']}.rrd"
        assert rrd.is_file() and rrd.stat().st_size > 1000, rrd


def test_rerun_dir_without_the_rerun_module_is_skipped_with_a_message(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "formation_mj.record.rerun_log", None)  # as if not written yet
    out, rec = tmp_path / "out", tmp_path / "rec"
    assert main(["compare", SCENARIOS[0], "--duration", "0.1", "--out", str(out), "--rerun-dir", str(rec),
                 "--quiet"]) == 0
    assert "rerun recordings skipped" in capsys.readouterr().err
    assert not rec.exists()
    assert len(read_rows(out)) == 1


def test_results_are_bit_identical_with_jobs_1_and_jobs_2(batch):
    out = batch["root"] / "jobs1"
    assert compare(out, batch["plugin"], jobs=1) == 3
    a, b = batch["out"], out
    assert (a / "results.csv").read_bytes() == (b / "results.csv").read_bytes()
    assert (a / "results.md").read_bytes() == (b / "results.md").read_bytes()
    for r in read_rows(a):
        ta = read_npz(a / "runs" / r["run_id"] / "trajectory.npz")
        tb = read_npz(b / "runs" / r["run_id"] / "trajectory.npz")
        assert ta.keys() == tb.keys()
        for key in ta:
            assert ta[key].dtype == tb[key].dtype, key
            assert np.array_equal(ta[key], tb[key], equal_nan=ta[key].dtype.kind == "f"), key


@pytest.mark.slow  # resuming is covered by tests/batch/test_batch_resume.py in the default suite
def test_a_second_identical_compare_skips_everything(batch, capsys):
    out = batch["out"]
    mtimes = {p: p.stat().st_mtime_ns for p in (out / "runs").glob("*/row.json")}
    assert compare(out, batch["plugin"], jobs=2) == 3  # the failed row is still in the results
    assert f"skipped {len(mtimes)} of {len(mtimes)} runs" in capsys.readouterr().out
    assert {p: p.stat().st_mtime_ns for p in (out / "runs").glob("*/row.json")} == mtimes


@pytest.mark.parametrize(
    ("args", "words"),
    [(["--controllers", "follower=no_such_law"], ["no_such_law", "robots[1].controller"]),
     (["--controllers", "pilot=l_psi_fl"], ["unknown role 'pilot'"]),
     (["--seeds", "0"], ["--seeds"]),
     (["--duration", "-1"], ["--duration"])],
)
def test_bad_input_exits_2_before_anything_runs(tmp_path, capsys, args, words):
    out = tmp_path / "out"
    assert main(["compare", SCENARIOS[0], "--out", str(out), "--quiet", *args]) == 2
    err = capsys.readouterr().err
    for w in words:
        assert w in err
    assert not out.exists()


def test_dask_engine_missing_exits_2_naming_the_extra(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)  # import fails as if not installed
    out = tmp_path / "out"
    assert main(["sweep", SCENARIOS[0], "--engine", "dask", "--out", str(out), "--quiet"]) == 2
    assert "pip install formation-mj[dask]" in capsys.readouterr().err
    assert not out.exists()
