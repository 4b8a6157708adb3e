"""Rerun recordings (issue 8): what a .rrd holds, read back with rerun's own reader."""

from __future__ import annotations

import io
import json
from collections import defaultdict
from pathlib import Path

import mujoco
import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from formation_mj.record import rerun_log
from formation_mj.record.meshes import geom_arrays, primitive, robot_mesh
from formation_mj.record.rerun_log import view, write_recording
from formation_mj.scenario.schema import ObstacleSpec

# Two diff-drive robots and a three-wheel omni, as free bodies on a floor. r0 is built like the
# robot assets: collision geoms in group 3 (sphere wheels, a collision-only caster) and visual
# twins in group 2. One wheel of r1 carries an off-axis spoke and a joint `ref`, so drawing it
# anywhere but at qpos0 moves the spoke.
MJCF = """
<mujoco>
  <compiler angle="radian"/>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1"/>
    <body name="r0" pos="0 0 0.021">
      <freejoint/>
      <geom name="r0_shell" type="cylinder" size="0.065 0.02" pos="0 0 0.026" group="3"/>
      <geom type="cylinder" size="0.07 0.02" pos="0 0 0.026" group="2" contype="0" conaffinity="0"
            rgba="0.8 0.6 0.2 1"/>
      <geom type="box" size="0.05 0.03 0.004" pos="0.01 0 0.05" euler="0 0 0.3" group="2" contype="0"
            conaffinity="0"/>
      <geom name="r0_caster" type="sphere" size="0.008" pos="-0.055 0 -0.013" group="3"/>
      <body name="r0_wl" pos="0 0.0525 0">
        <joint type="hinge" axis="0 1 0"/>
        <geom type="sphere" size="0.021" group="3"/>
        <geom type="cylinder" size="0.021 0.005" zaxis="0 1 0" group="2" contype="0" conaffinity="0"/>
      </body>
      <body name="r0_wr" pos="0 -0.0525 0">
        <joint type="hinge" axis="0 1 0"/>
        <geom type="sphere" size="0.021" group="3"/>
        <geom type="cylinder" size="0.021 0.005" zaxis="0 1 0" group="2" contype="0" conaffinity="0"/>
      </body>
    </body>
    <body name="r1" pos="0.5 0 0.021">
      <freejoint/>
      <geom type="box" size="0.06 0.04 0.02" pos="0 0 0.025"/>
      <body pos="0 0.05 0"><joint type="hinge" axis="0 1 0" ref="0.5"/>
        <geom type="cylinder" size="0.021 0.005" zaxis="0 1 0"/>
        <geom type="box" size="0.004 0.007 0.004" pos="0.014 0 0"/></body>
      <body pos="0 -0.05 0"><joint type="hinge" axis="0 1 0"/>
        <geom type="cylinder" size="0.021 0.005" zaxis="0 1 0"/></body>
    </body>
    <body name="r2" pos="1 0 0.03">
      <freejoint/>
      <geom type="ellipsoid" size="0.09 0.09 0.02" pos="0 0 0.02"/>
      <body pos="0.08 0 0" euler="0 0 0"><joint type="hinge" axis="1 0 0"/>
        <geom type="capsule" size="0.025 0.006" zaxis="1 0 0"/></body>
      <body pos="-0.04 0.0693 0" euler="0 0 2.0944"><joint type="hinge" axis="1 0 0"/>
        <geom type="capsule" size="0.025 0.006" zaxis="1 0 0"/></body>
      <body pos="-0.04 -0.0693 0" euler="0 0 -2.0944"><joint type="hinge" axis="1 0 0"/>
        <geom type="capsule" size="0.025 0.006" zaxis="1 0 0"/></body>
    </body>
  </worldbody>
</mujoco>
"""
NAMES = ("r0", "r1", "r2")
WHEELS = (2, 2, 3)
N = 300
DT = 0.01
OBSTACLES = (
    ObstacleSpec("pillar", "cylinder", (0.4, 1.6), radius=0.15, height=0.3),
    ObstacleSpec("crate", "box", (-1.2, 0.3), half_size=(0.2, 0.1, 0.15), yaw=0.4, height=0.3),
)
PER_ROBOT = frozenset({"robot_names", "robot_types", "roles", "leaders", "command_kind", "voltage_limit",
                       "torque_limit"})


def compiled() -> tuple[mujoco.MjModel, dict[str, int]]:
    model = mujoco.MjModel.from_xml_string(MJCF)
    return model, {n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) for n in NAMES}


def circles(n: int = N) -> dict[str, np.ndarray]:
    """Leader on a circle of 1 m, followers on circles of 1.3 m and 1.6 m lagging behind it.

    Every signal differs between robots, so a column mix-up shows.
    """
    t = np.arange(n) * DT
    radius = np.array([1.0, 1.3, 1.6])
    phase = 0.5 * t[:, None] - np.array([0.0, 0.2, 0.4])
    x, y = radius * np.cos(phase), radius * np.sin(phase)
    theta = phase + np.pi / 2
    pos3 = np.stack([x, y, np.broadcast_to([0.021, 0.021, 0.03], x.shape)], axis=-1)
    quat = np.stack([np.cos(theta / 2), 0 * theta, 0 * theta, np.sin(theta / 2)], axis=-1)
    follower = np.array([np.nan, 1.0, 1.0])
    k = np.arange(3)
    traj: dict[str, np.ndarray] = {
        "t": t, "robot_names": np.array(NAMES), "robot_types": np.array(["diffdrive", "diffdrive", "omni"]),
        "roles": np.array(["leader", "follower", "follower"]), "leaders": np.array(["", "r0", "r0"]),
        "pose": np.stack([x, y, theta], axis=-1), "pos3": pos3, "quat": quat,
        "vel": np.broadcast_to(np.array([0.5, 0.0, 0.5]), (n, 3, 3)).copy(),
        "command_kind": np.array(["velocity", "velocity", "velocity"]),
        "voltage_limit": np.array([6.0, 6.0, 12.0]), "torque_limit": np.array([0.1, 0.1, 0.4]),
        "reference": np.stack([np.cos(0.5 * t), np.sin(0.5 * t), 0.5 * t + np.pi / 2], axis=-1),
        "slot": np.stack([x, y], axis=-1) + 0.05 * follower[:, None],
        "tracking_error": 0.01 * np.abs(np.sin(3 * t)),
        "motor_saturated": np.sin(2 * t[:, None] + k) > 0.8, "input_saturated": np.zeros((n, 3), bool),
    }
    command = np.full((n, 3, 3), np.nan)
    command[:, :2, 0], command[:, :2, 1] = 0.5 * radius[:2], 0.5
    command[:, 2] = [0.8, 0.0, 0.5]
    traj["command"] = command
    for key in ("torque_request", "torque_delivered", "voltage", "wheel_rate"):
        a = np.full((n, 3, 3), np.nan)
        for i, w in enumerate(WHEELS):
            a[:, i, :w] = np.sin(t[:, None] + 0.3 * np.arange(w) + i) * (1 + len(key))
        traj[key] = a
    for j, key in enumerate(("l", "psi", "l_d", "psi_d", "distance_error", "bearing_error", "position_error")):
        traj[key] = follower * (0.1 * (j + 1) * np.cos(t[:, None] + k) + k)
    traj["diag/r1/s"] = np.sin(4 * t)
    traj["diag/r2/s"] = np.cos(4 * t)
    traj["diag/r2/d_hat"] = np.where(t < 0.5, np.nan, 0.2 * t)
    return traj


def truncate(traj: dict[str, np.ndarray], k: int) -> dict[str, np.ndarray]:
    """What a run that failed after k samples leaves: every per-sample array cut at k."""
    return {key: a if key in PER_ROBOT else a[:k] for key, a in traj.items()}


def read(path: Path) -> dict[str, list[pa.RecordBatch]]:
    """Record batches of every chunk of the file's recording, by entity path."""
    store = RrdReader(path).stream().collect()
    out: dict[str, list[pa.RecordBatch]] = defaultdict(list)
    for chunk in store.stream():
        out[chunk.entity_path].append(chunk.to_record_batch())
    return out


def series(batches: list[pa.RecordBatch], component: str) -> tuple[np.ndarray, list]:
    """(sim_time [s], values) of one component over all chunks of an entity, in time order."""
    times, values = [], []
    for rb in batches:
        if component in rb.schema.names and "sim_time" in rb.schema.names:
            times.append(rb.column("sim_time").cast(pa.int64()).to_numpy() * 1e-9)
            values.extend(rb.column(component).to_pylist())
    t = np.concatenate(times) if times else np.zeros(0)
    order = np.argsort(t, kind="stable")
    return t[order], [values[i] for i in order]


def static(batches: list[pa.RecordBatch], component: str) -> list:
    """The instances of a static component."""
    for rb in batches:
        if component in rb.schema.names and "sim_time" not in rb.schema.names:
            return rb.column(component).to_pylist()[0]
    raise AssertionError(f"no static {component}")


def close(actual: object, expected: object) -> None:
    # Rerun stores positions and scalars as float32 (scalars as float64): relative 1e-6 covers both.
    np.testing.assert_allclose(np.asarray(actual, dtype=float), np.asarray(expected, dtype=float), rtol=1e-6)


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, np.ndarray], dict]:
    model, bodies = compiled()
    traj = circles()
    path = tmp_path_factory.mktemp("rrd") / "circle.rrd"
    with pytest.MonkeyPatch.context() as mp:
        # Small blocks, so every time series is sent in several send_columns calls.
        mp.setattr(rerun_log, "BLOCK_ROWS", 64)
        write_recording(path, traj, model=model, robot_bodies=bodies, obstacles=OBSTACLES,
                        scenario_text="[leader]\nprofile = 'circle'\n", metrics={"rms": np.float64(0.25), "ok": True},
                        recording_name="circle/l_psi_fl")
    return path, traj, read(path)


def test_documented_entity_paths_exist(recording):
    path, _, _ = recording
    paths = set(RrdReader(path).stream().collect().schema().entity_paths())
    expected = {"/world/floor", "/world/reference", "/world/links", "/world/obstacles/0", "/world/obstacles/1",
                "/meta/scenario", "/meta/metrics", "/plots/r0/tracking_error", "/plots/r1/diag/s",
                "/plots/r2/diag/s", "/plots/r2/diag/d_hat"}
    for r in NAMES:
        expected |= {f"/world/robots/{r}", f"/world/robots/{r}/body", f"/world/paths/{r}",
                     f"/plots/{r}/command/v" if r != "r2" else f"/plots/{r}/command/u"}
        expected |= {f"/plots/{r}/{s}" for s in ("torque_request", "torque_delivered", "voltage", "wheel_rate",
                                                 "torque_limit", "voltage_limit", "motor_saturated")}
    for r in ("r1", "r2"):
        expected |= {f"/world/slots/{r}"}
        expected |= {f"/plots/{r}/{s}" for s in rerun_log.FOLLOWER_SIGNALS}
    assert expected <= paths, sorted(expected - paths)
    # The leader has no slot and no formation errors (its columns are NaN), and no tracking
    # error is filed under a follower.
    assert not {"/world/slots/r0", "/plots/r0/distance_error", "/plots/r1/tracking_error"} & paths


def test_footprints_and_contacts_are_entities(tmp_path):
    model, bodies = compiled()
    traj = circles()
    # r0 touches r1 at samples 10-12 (2, 3, 4 mm deep) and the pillar (body 3) at sample 20
    traj["contact_bodies"] = np.array([*NAMES, "pillar"])
    traj["contact_kinds"] = np.array(["robot", "robot", "robot", "obstacle"])
    traj["contact_events"] = np.array([[10, 0, 1, 0.002], [11, 0, 1, 0.003], [12, 0, 1, 0.004], [20, 0, 3, 0.001]])
    path = write_recording(tmp_path / "contacts.rrd", traj, model=model, robot_bodies=bodies)
    entities = read(path)
    # r0's footprint: its shell, a cylinder of radius 0.065 m (the caster lies inside it)
    (strip,) = static(entities["/world/robots/r0/footprint"], "LineStrips3D:strips")
    xy = np.asarray(strip, float)[:, :2]
    radius = np.hypot(xy[:, 0], xy[:, 1])
    assert radius.max() == pytest.approx(0.065, abs=1e-3) and radius.min() > 0.06
    np.testing.assert_allclose(xy[0], xy[-1])  # closed
    (box,) = static(entities["/world/robots/r1/footprint"], "LineStrips3D:strips")
    box = np.asarray(box, float)
    assert np.abs(box[:, 0]).max() == pytest.approx(0.06, abs=1e-6) and np.abs(box[:, 1]).max() == pytest.approx(0.04)
    t, points = series(entities["/world/contacts"], "Points3D:positions")
    _, labels = series(entities["/world/contacts"], "Points3D:labels")
    np.testing.assert_allclose(t, traj["t"][[10, 11, 12, 13, 20, 21]], atol=2e-9)
    assert [len(p or []) for p in points] == [1, 1, 1, 0, 1, 0]  # cleared after each stretch
    assert labels[0] == ["r0-r1 2.0 mm"] and labels[4] == ["r0-pillar 1.0 mm"]
    mid = 0.5 * (traj["pos3"][10, 0, :2] + traj["pos3"][10, 1, :2])
    close(points[0][0][:2], mid)
    close(points[4][0][:2], traj["pos3"][20, 0, :2])
    t, depth = series(entities["/plots/contacts/r0-r1/depth"], "Scalars:scalars")
    np.testing.assert_allclose(t, traj["t"][10:13], atol=2e-9)
    close([d[0] for d in depth], [0.002, 0.003, 0.004])


def test_pose_samples_match_trajectory(recording):
    _, traj, entities = recording
    for i, r in enumerate(NAMES):
        t, translation = series(entities[f"/world/robots/{r}"], "Transform3D:translation")
        _, quaternion = series(entities[f"/world/robots/{r}"], "Transform3D:quaternion")
        assert len(t) == N
        np.testing.assert_allclose(t, traj["t"], atol=2e-9)
        close([v[0] for v in translation], traj["pos3"][:, i])
        # MuJoCo's w, x, y, z arrives as rerun's x, y, z, w.
        close([v[0] for v in quaternion], traj["quat"][:, i][:, [1, 2, 3, 0]])


def test_errors_and_commands_match_trajectory_at_the_same_time(recording):
    _, traj, entities = recording
    for i, r in ((1, "r1"), (2, "r2")):
        for key in ("distance_error", "bearing_error", "l", "psi_d", "position_error"):
            t, values = series(entities[f"/plots/{r}/{key}"], "Scalars:scalars")
            np.testing.assert_allclose(t, traj["t"], atol=2e-9)
            close([v[0] for v in values], traj[key][:, i])
    t, values = series(entities["/plots/r0/tracking_error"], "Scalars:scalars")
    close([v[0] for v in values], traj["tracking_error"])
    _, omega = series(entities["/plots/r2/command/omega"], "Scalars:scalars")
    close([v[0] for v in omega], traj["command"][:, 2, 2])


def test_wheel_signals_have_one_series_per_driven_wheel(recording):
    _, traj, entities = recording
    for i, (r, wheels) in enumerate(zip(NAMES, WHEELS, strict=True)):
        for key in ("torque_request", "voltage"):
            _, values = series(entities[f"/plots/{r}/{key}"], "Scalars:scalars")
            # NaN padding of the two-wheel robots is not a wheel.
            assert {len(v) for v in values} == {wheels}
            close(values, traj[key][:, i, :wheels])
        _, limit = series(entities[f"/plots/{r}/torque_limit"], "Scalars:scalars")
        close(limit, [[traj["torque_limit"][i], -traj["torque_limit"][i]]] * 2)


def test_saturation_flag_is_sampled_where_it_changes(recording):
    _, traj, entities = recording
    flag = traj["motor_saturated"][:, 1]
    t, values = series(entities["/plots/r1/motor_saturated"], "Scalars:scalars")
    # A step series through these samples reproduces the flag at every instant.
    held = np.asarray([v[0] for v in values])[np.searchsorted(t, traj["t"] + 1e-9) - 1]
    np.testing.assert_array_equal(held, flag.astype(float))
    assert len(t) < N / 4


def test_diag_signals_leave_out_undefined_samples(recording):
    _, traj, entities = recording
    t, values = series(entities["/plots/r2/diag/d_hat"], "Scalars:scalars")
    defined = np.isfinite(traj["diag/r2/d_hat"])
    np.testing.assert_allclose(t, traj["t"][defined], atol=2e-9)
    close([v[0] for v in values], traj["diag/r2/d_hat"][defined])


def test_links_join_each_follower_to_its_leader(recording):
    _, traj, entities = recording
    t, strips = series(entities["/world/links"], "LineStrips3D:strips")
    assert len(t) == N
    pos = traj["pos3"]
    for k in (0, 63, 64, N - 1):
        close(strips[k], [[pos[k, 0], pos[k, 1]], [pos[k, 0], pos[k, 2]]])


def test_slots_follow_the_desired_points(recording):
    _, traj, entities = recording
    t, points = series(entities["/world/slots/r2"], "Points3D:positions")
    assert len(t) == N
    close([p[0][:2] for p in points], traj["slot"][:, 2])


def test_paths_grow_and_end_at_the_robot(recording):
    _, traj, entities = recording
    for i, r in enumerate(NAMES):
        t, strips = series(entities[f"/world/paths/{r}"], "LineStrips3D:strips")
        xy = traj["pos3"][:, i, :2]
        lengths = [len(s[0]) for s in strips]
        assert lengths == sorted(lengths) and len(set(lengths)) == len(lengths)
        for tk, strip in zip(t, strips, strict=True):
            k = round(tk / DT)
            close(strip[0][0][:2], xy[0])
            close(strip[0][-1][:2], xy[k])
        assert t[-1] == pytest.approx(traj["t"][-1], abs=2e-9)


def test_static_scene(recording):
    _, traj, entities = recording
    close(static(entities["/world/obstacles/0"], "Cylinders3D:centers"), [[0.4, 1.6, 0.15]])
    close(static(entities["/world/obstacles/0"], "Cylinders3D:radii"), [0.15])
    close(static(entities["/world/obstacles/1"], "Boxes3D:half_sizes"), [[0.2, 0.1, 0.15]])
    close(static(entities["/world/obstacles/1"], "Boxes3D:quaternions"), [[0, 0, np.sin(0.2), np.cos(0.2)]])
    close(static(entities["/world/reference"], "LineStrips3D:strips")[0][-1][:2], traj["reference"][-1, :2])
    floor = np.asarray(static(entities["/world/floor"], "Mesh3D:vertex_positions"))
    xy = traj["pos3"][..., :2].reshape(-1, 2)
    assert (floor[:, :2].min(axis=0) < xy.min(axis=0)).all() and (floor[:, :2].max(axis=0) > xy.max(axis=0)).all()
    assert (floor[:, 2] == 0.0).all()


def test_logged_body_is_the_robot_mesh(recording):
    _, _, entities = recording
    model, bodies = compiled()
    for r in ("r0", "r2"):
        logged = static(entities[f"/world/robots/{r}/body"], "Mesh3D:vertex_positions")
        close(logged, robot_mesh(model, bodies[r]).vertices)


def test_meta_documents(recording):
    _, _, entities = recording
    assert static(entities["/meta/scenario"], "TextDocument:text") == ["[leader]\nprofile = 'circle'\n"]
    (metrics,) = static(entities["/meta/metrics"], "TextDocument:text")
    assert json.loads(metrics) == {"rms": 0.25, "ok": True}


def test_recording_id_names_the_run(recording, tmp_path):
    path, traj, _ = recording
    model, bodies = compiled()
    again = write_recording(tmp_path / "again.rrd", truncate(traj, 10), model=model, robot_bodies=bodies,
                            application_id="formation_mj", recording_name="circle/l_psi_fl")
    for p in (path, again):
        (entry,) = RrdReader(p).recordings()
        assert (entry.application_id, entry.recording_id) == ("formation_mj", "circle/l_psi_fl")


def test_blueprint_top_view_beside_plots_on_sim_time(recording):
    path, _, _ = recording
    reader = RrdReader(path)
    (bp,) = reader.blueprints()
    views, timelines = [], []
    for chunk in reader.stream(store=bp).collect().stream():
        rb = chunk.to_record_batch()
        if "ViewBlueprint:class_identifier" in rb.schema.names:
            views.append((rb.column("ViewBlueprint:class_identifier").to_pylist()[0][0],
                          rb.column("ViewBlueprint:space_origin").to_pylist()[0][0]))
        if "TimePanelBlueprint:timeline" in rb.schema.names:
            timelines.append(rb.column("TimePanelBlueprint:timeline").to_pylist()[0][0])
    assert ("3D", "/world") in views
    assert {("TimeSeries", "/plots/r1"), ("TimeSeries", "/plots")} <= set(views)
    assert timelines == ["sim_time"]


def test_failed_run_is_recorded_up_to_its_last_sample(tmp_path):
    model, bodies = compiled()
    k = 137
    traj = truncate(circles(), k)
    path = write_recording(tmp_path / "failed.rrd", traj, model=model, robot_bodies=bodies)
    entities = read(path)
    t_end = traj["t"][-1]
    t, translation = series(entities["/world/robots/r1"], "Transform3D:translation")
    assert len(t) == k and t[-1] == pytest.approx(t_end, abs=2e-9)
    close(translation[-1][0], traj["pos3"][-1, 1])
    _, strips = series(entities["/world/paths/r1"], "LineStrips3D:strips")
    close(strips[-1][0][-1][:2], traj["pos3"][-1, 1, :2])
    t, _ = series(entities["/plots/r2/distance_error"], "Scalars:scalars")
    assert len(t) == k
    latest = max(rb.column("sim_time").cast(pa.int64()).to_numpy().max() * 1e-9
                 for batches in entities.values() for rb in batches if "sim_time" in rb.schema.names)
    assert latest == pytest.approx(t_end, abs=2e-9)


def test_no_partial_file_when_writing_fails(tmp_path, monkeypatch):
    model, bodies = compiled()
    path = tmp_path / "run.rrd"
    path.write_bytes(b"previous recording")

    def fail(*args: object, **kwargs: object) -> None:
        raise RuntimeError("disk full")

    # Robots and scene are already logged when the plots fail: the temporary file is half written.
    monkeypatch.setattr(rerun_log, "_log_plots", fail)
    with pytest.raises(RuntimeError, match="disk full"):
        write_recording(path, circles(), model=model, robot_bodies=bodies)
    assert path.read_bytes() == b"previous recording"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.rrd"]
    path.unlink()
    with pytest.raises(RuntimeError):
        write_recording(path, circles(), model=model, robot_bodies=bodies)
    assert list(tmp_path.iterdir()) == []


def test_mismatched_arrays_are_refused(tmp_path):
    model, bodies = compiled()
    traj = circles()
    traj["distance_error"] = traj["distance_error"][:10]
    with pytest.raises(ValueError, match="distance_error"):
        write_recording(tmp_path / "bad.rrd", traj, model=model, robot_bodies=bodies)
    assert list(tmp_path.iterdir()) == []


def _half_extent(kind: int, size: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """Exact half-extents along the root axes of a geom with orientation `rot` in the root frame."""
    axis = rot[:, 2]
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return np.abs(rot) @ size
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return np.full(3, size[0])
    if kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        return np.sqrt(((rot * size) ** 2).sum(axis=1))
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        # A disc of radius r perpendicular to `axis` reaches r sqrt(1 - a_i^2) along axis i.
        return size[1] * np.abs(axis) + size[0] * np.sqrt(1 - axis**2)
    assert kind == mujoco.mjtGeom.mjGEOM_CAPSULE
    return size[1] * np.abs(axis) + size[0]


def _rest_aabbs(model: mujoco.MjModel, root: int, geoms: list[int]) -> np.ndarray:
    """(G, 2, 3) tight bounding boxes of geoms in the root frame at qpos0, from MuJoCo's kinematics."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    rot_root, pos_root = data.xmat[root].reshape(3, 3), data.xpos[root]
    boxes = []
    for g in geoms:
        rot = rot_root.T @ data.geom_xmat[g].reshape(3, 3)
        centre = rot_root.T @ (data.geom_xpos[g] - pos_root)
        half = _half_extent(int(model.geom_type[g]), model.geom_size[g], rot)
        boxes.append([centre - half, centre + half])
    return np.array(boxes)


@pytest.mark.parametrize(("name", "groups"), [("r0", (0, 1, 2)), ("r0", (3,)), ("r1", (0, 1, 2)), ("r2", (0, 1, 2))])
def test_robot_mesh_lies_within_its_geoms(name, groups):
    model, bodies = compiled()
    root = bodies[name]
    drawn = [g for g in range(model.ngeom)
             if model.body_rootid[model.geom_bodyid[g]] == root and model.geom_group[g] in groups]
    boxes = _rest_aabbs(model, root, drawn)
    v = robot_mesh(model, root, groups=groups).vertices
    inside = ((v[:, None] >= boxes[None, :, 0] - 1e-9) & (v[:, None] <= boxes[None, :, 1] + 1e-9)).all(axis=2)
    # Every vertex on some geom of the drawn groups (the twins in the other group and the floor
    # are left out) ...
    assert inside.any(axis=1).all()
    # ... and every drawn geom, wheels at rest included, covered by vertices: facets may cut
    # inside round surfaces by a few per cent of a radius, no more.
    for lo, hi in boxes:
        mine = v[((v >= lo - 1e-9) & (v <= hi + 1e-9)).all(axis=1)]
        np.testing.assert_allclose(mine.min(axis=0), lo, atol=0.03 * (hi - lo).min())
        np.testing.assert_allclose(mine.max(axis=0), hi, atol=0.03 * (hi - lo).min())


def test_default_mesh_is_what_mujocos_viewer_shows():
    model, bodies = compiled()
    shown = np.flatnonzero(mujoco.MjvOption().geomgroup)
    visual = robot_mesh(model, bodies["r0"])
    collision = robot_mesh(model, bodies["r0"], groups=(3,))
    assert tuple(shown) == (0, 1, 2)
    # Visual shell of radius 0.07 m, collision shell 0.065 m; the caster, below the shell at the
    # back, has no visual twin.
    assert visual.vertices[:, 0].max() == pytest.approx(0.07, rel=1e-9)
    assert collision.vertices[:, 0].max() == pytest.approx(0.065, rel=1e-9)
    behind_and_below = [((m.vertices[:, 0] < -0.04) & (m.vertices[:, 2] < 0.0)).any() for m in (collision, visual)]
    assert behind_and_below == [True, False]


GEOMS = """
<mujoco><asset><mesh name="tet" vertex="0 0 0  0.1 0 0  0 0.1 0  0 0 0.1"/></asset><worldbody>
  <body name="b"><freejoint/>
    <geom name="box" type="box" size="0.1 0.2 0.3"/>
    <geom name="sphere" type="sphere" size="0.1"/>
    <geom name="capsule" type="capsule" size="0.05 0.2"/>
    <geom name="ellipsoid" type="ellipsoid" size="0.1 0.2 0.05"/>
    <geom name="cylinder" type="cylinder" size="0.1 0.25"/>
    <geom name="mesh" type="mesh" mesh="tet" pos="0.5 0.5 0.5"/>
  </body>
</worldbody></mujoco>
"""


@pytest.mark.parametrize("kind", ["box", "sphere", "capsule", "ellipsoid", "cylinder"])
def test_primitive_vertices_lie_on_the_surface_with_outward_normals(kind):
    model = mujoco.MjModel.from_xml_string(GEOMS)
    g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, kind)
    size = model.geom_size[g]
    v, faces, n = geom_arrays(model, g)
    assert faces.max() < len(v)
    if kind == "box":
        close(np.abs(v), np.broadcast_to(size, v.shape))
    elif kind in ("sphere", "ellipsoid"):
        axes = size if kind == "ellipsoid" else np.full(3, size[0])
        close(((v / axes) ** 2).sum(axis=1), np.ones(len(v)))
    elif kind == "capsule":
        axis_point = np.c_[np.zeros((len(v), 2)), np.clip(v[:, 2], -size[1], size[1])]
        close(np.linalg.norm(v - axis_point, axis=1), np.full(len(v), size[0]))
    else:
        rho = np.hypot(v[:, 0], v[:, 1])
        cap = np.isclose(np.abs(v[:, 2]), size[1], rtol=1e-12)
        assert (rho <= size[0] * (1 + 1e-12)).all()
        close(rho[~cap], np.full((~cap).sum(), size[0]))
        close(np.abs(v[~cap | (rho > 0.99 * size[0]), 2]).max(), size[1])
    close(np.linalg.norm(n, axis=1), np.ones(len(n)))
    assert ((n * v).sum(axis=1) > 0).all()


def test_mesh_geom_keeps_its_asset_vertices_and_planes_are_skipped():
    model = mujoco.MjModel.from_xml_string(GEOMS)
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "b")
    g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "mesh")
    mesh = robot_mesh(model, body, geoms=[g])
    # MuJoCo re-centres the mesh and moves the geom frame to match: in the body frame the
    # vertices are the asset's, shifted by the geom's pos.
    expected = np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]]) + 0.5
    gap = np.linalg.norm(mesh.vertices[:, None] - expected[None], axis=2)
    assert gap.min(axis=1).max() < 1e-7 and gap.min(axis=0).max() < 1e-7
    assert primitive(int(mujoco.mjtGeom.mjGEOM_PLANE), (1.0, 1.0, 0.1)) is None


def test_view_without_display_prints_how_to_open(tmp_path, monkeypatch):
    path = tmp_path / "run.rrd"
    path.write_bytes(b"")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(rerun_log.sys, "platform", "linux")
    monkeypatch.setattr(rerun_log.subprocess, "Popen", lambda *a, **k: pytest.fail("started a viewer"))
    out = io.StringIO()
    assert view(path, out=out) == 0
    assert f"rerun {path}" in out.getvalue() and "--serve-web" in out.getvalue()
    assert view(tmp_path / "missing.rrd", out=out) == 1


def test_view_with_display_starts_a_detached_viewer(tmp_path, monkeypatch):
    path = tmp_path / "run.rrd"
    path.write_bytes(b"")
    started = []
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(rerun_log, "_viewer_command", lambda: ["/opt/rerun"])
    monkeypatch.setattr(rerun_log.subprocess, "Popen", lambda cmd, **kw: started.append((cmd, kw)))
    assert view(path, out=io.StringIO()) == 0
    (cmd, kw), = started
    # Not waited on: its own session, no pipes to fill.
    assert cmd == ["/opt/rerun", str(path)] and kw["start_new_session"] is True
    assert kw["stdout"] is rerun_log.subprocess.DEVNULL
