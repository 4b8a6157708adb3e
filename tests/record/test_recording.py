"""Recordings that tell the truth about the run: the effective scenario in /meta/scenario, one
colour per robot shared with the figures, a name label on each robot, no wall-clock time, and
`formation-mj record` rebuilding the same recording from the run folder."""

import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from formation_mj.cli import main
from formation_mj.record.colours import robot_rgba8

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "scenarios" / "triangle_line.toml"


def contents(path: Path) -> dict[str, dict[str, list]]:
    """entity path -> column -> values over all its chunks in order (row ids left out: they are
    unique per write)."""
    store = RrdReader(str(path)).stream().collect()
    out: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    for chunk in store.stream():
        batch = chunk.to_record_batch()
        for name in batch.schema.names:
            if "RowId" not in name:
                col = batch.column(name)
                if pa.types.is_timestamp(col.type):  # wall-clock stamps: as integers
                    col = col.cast(pa.int64())
                out[chunk.entity_path][name].extend(col.to_pylist())
    return {k: dict(v) for k, v in out.items()}


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    root = tmp_path_factory.mktemp("rec")
    out = root / "run"
    assert main(["run", str(SCENARIO), "--duration", "0.3", "--seed", "3", "--controller", "follower=apf", "--out",
                 str(out), "--rerun", str(root / "during.rrd"), "--quiet"]) == 0
    assert main(["record", str(out), "--out", str(root / "rebuilt.rrd")]) == 0
    return root, out, contents(root / "during.rrd"), contents(root / "rebuilt.rrd")


def test_rebuilt_recording_equals_the_one_written_during_the_run(recorded):
    _, _, during, rebuilt = recorded
    assert sorted(during) == sorted(rebuilt) and len(during) > 40
    for entity in during:
        assert during[entity].keys() == rebuilt[entity].keys(), entity
        for column, values in during[entity].items():
            assert values == rebuilt[entity][column], (entity, column)
    assert len(during["/plots/f1/distance_error"]["sim_time"]) == 31  # per-sample values are in the comparison


def test_the_comparison_sees_a_different_run(recorded, tmp_path):
    _, _, during, _ = recorded
    other = tmp_path / "other"
    assert main(["run", str(SCENARIO), "--duration", "0.3", "--out", str(other), "--quiet"]) == 0  # l_psi_fl
    assert main(["record", str(other), "--out", str(tmp_path / "x.rrd")]) == 0
    changed = contents(tmp_path / "x.rrd")
    assert changed["/plots/f1/distance_error"]["Scalars:scalars"] != during["/plots/f1/distance_error"]["Scalars:scalars"]


def test_meta_scenario_is_the_effective_scenario(recorded):
    _, out, during, _ = recorded
    ((text,),) = during["/meta/scenario"]["TextDocument:text"]
    assert text == (out / "scenario.toml").read_text()
    data = tomllib.loads(text)
    assert data["duration_s"] == 0.3 and data["seed"] == 3
    assert {r["controller"] for r in data["robots"] if "follows" in r} == {"apf"}


def test_each_robot_has_its_colour_and_a_label(recorded):
    _, _, during, _ = recorded
    for i, name in enumerate(["leader", "f1", "f2"]):
        label = during[f"/world/robots/{name}/label"]
        assert label["Points3D:labels"] == [[name]]
        colour = robot_rgba8(i)
        packed = (colour[0] << 24) | (colour[1] << 16) | (colour[2] << 8) | colour[3]
        assert label["Points3D:colors"] == [[packed]]
        assert during[f"/world/paths/{name}"]["LineStrips3D:colors"] == [[packed]]
    assert len({str(during[f"/world/paths/{n}"]["LineStrips3D:colors"]) for n in ("leader", "f1", "f2")}) == 3


def test_no_wall_clock_in_the_recording(recorded, tmp_path):
    _, _, during, _ = recorded
    columns = {c for entity in during.values() for c in entity}
    assert not any("log_time" in c or "start_time" in c for c in columns)
    assert {c for c in columns if c in ("sim_time", "log_tick")} == {"sim_time"}
    import rerun as rr  # the check itself sees a stream that stamps wall-clock time

    rec = rr.RecordingStream("wall_clock_check")
    rec.save(tmp_path / "wall.rrd")
    rec.log("x", rr.Scalars(1.0))
    rec.disconnect()
    wall = {c for entity in contents(tmp_path / "wall.rrd").values() for c in entity}
    assert any("log_time" in c or "start_time" in c for c in wall)


def test_record_of_a_folder_that_is_not_a_run_is_bad_input(tmp_path, capsys):
    assert main(["record", str(tmp_path), "--out", str(tmp_path / "x.rrd")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {tmp_path}") and "no scenario.toml" in err and not (tmp_path / "x.rrd").exists()
    assert np.isfinite(1.0)


def test_wheels_turn_with_the_measured_wheel_angle(recorded):
    from formation_mj.record.files import read_npz

    _, out, during, _ = recorded
    traj = read_npz(out / "trajectory.npz")
    angle, rate, t = traj["wheel_angle"], traj["wheel_rate"], traj["t"]
    assert angle.shape == rate.shape
    # the simulated wheel joint angle advances by the integral of the measured wheel rate
    for i in range(3):
        for j in range(2):
            turned = angle[-1, i, j] - angle[0, i, j]
            integral = np.trapezoid(rate[:, i, j], t)
            assert abs(turned) > 0.5 and turned == pytest.approx(integral, rel=0.03, abs=0.02), (i, j)
    wheel = during["/world/robots/f1/wheels/0"]
    quats = np.array([q[0] for q in wheel["Transform3D:quaternion"]], float)
    assert len(quats) == len(t)
    # rotation between consecutive samples = the change of the recorded angle
    dots = np.abs(np.sum(quats[1:] * quats[:-1], axis=1)).clip(0, 1)
    np.testing.assert_allclose(2 * np.arccos(dots), np.abs(np.diff(angle[:, 1, 0])), atol=2e-3)
    assert "/world/robots/f1/wheels/0/body" in during and "/world/robots/f1/body" in during


def test_nominal_wheel_angle_is_the_rolling_angle(tmp_path):
    from formation_mj.runner import run

    traj = run(SCENARIO, duration=0.3, plant="nominal").trajectory
    rate, angle, t = traj["wheel_rate"], traj["wheel_angle"], traj["t"]
    expected = np.concatenate([np.zeros((1, *rate.shape[1:])),
                               np.cumsum(0.5 * np.diff(t)[:, None, None] * (rate[1:] + rate[:-1]), axis=0)])
    np.testing.assert_allclose(angle, expected, rtol=1e-12, atol=1e-12)
    assert np.abs(angle[-1]).max() > 0.5
