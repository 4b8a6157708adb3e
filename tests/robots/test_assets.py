"""Robot MJCF assets: folder layout, loading, naming contract, README numbers, and a long random-voltage run.

Raw MuJoCo / PyMJCF only. Geometry is read from the compiled models; the README tables are the
documented values the models must agree with. The small helpers at the top are shared with
test_robots_open_loop.py and test_motor_model.py.
"""

from __future__ import annotations

import importlib.util
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")

import mujoco
import numpy as np
import pytest
from dm_control import mjcf

ASSETS = Path(__file__).resolve().parents[2] / "assets" / "mjcf"


@dataclass(frozen=True)
class Contract:
    """What other code relies on in one robot folder."""

    files: tuple[str, ...]
    scenes: tuple[str, ...]
    wheels: tuple[str, ...]  # driven wheel bodies = joints, in actuator order
    motors: tuple[str, ...]
    ground: tuple[str, ...]  # bodies or geoms that touch the floor at rest
    extra_sensors: tuple[str, ...] = ()
    extra_actuators: tuple[str, ...] = ()


OMNI_WHEELS = tuple(f"wheel_{i}" for i in range(4))
CONTRACTS = {
    "diffdrive": Contract(
        files=("diffdrive.xml",), scenes=("scene.xml",), wheels=("wheel_left", "wheel_right"),
        motors=("motor_left", "motor_right"), ground=("wheel_left", "wheel_right", "caster")),
    "omni": Contract(
        files=("omni.xml", "omni_rollers.xml"), scenes=("scene.xml", "scene_rollers.xml"), wheels=OMNI_WHEELS,
        motors=tuple(f"motor_{i}" for i in range(4)), ground=OMNI_WHEELS),
    "carlike": Contract(
        files=("carlike.xml",), scenes=("scene.xml",), wheels=("wheel_rear_left", "wheel_rear_right"),
        motors=("motor_rear_left", "motor_rear_right"), ground=("wheel_rear_left", "wheel_rear_right", "wheel_front"),
        extra_sensors=("steer_pos",), extra_actuators=("steer",)),
    "gternal": Contract(
        files=("gternal.xml",), scenes=("scene.xml",), wheels=("wheel_left", "wheel_right"),
        motors=("motor_left", "motor_right"), ground=("wheel_left", "wheel_right", "caster"),
        extra_sensors=("wheel_left_pos", "wheel_right_pos", "imu_acc", "imu_gyro", "imu_mag",
                       *(f"tof_{j}" for j in range(7)))),
}
ROBOT_FILES = [(robot, f) for robot, c in CONTRACTS.items() for f in c.files]
SCENES = [(robot, f) for robot, c in CONTRACTS.items() for f in c.scenes]


PRIMITIVES = {int(t) for t in (mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_CAPSULE,
                                mujoco.mjtGeom.mjGEOM_ELLIPSOID, mujoco.mjtGeom.mjGEOM_CYLINDER,
                                mujoco.mjtGeom.mjGEOM_BOX)}


def _id(item: tuple[str, str]) -> str:
    return f"{item[0]}/{item[1]}"


def load(robot: str, file: str = "scene.xml") -> mujoco.MjModel:
    """Compile `assets/mjcf/<robot>/<file>`."""
    return mujoco.MjModel.from_xml_path(str(ASSETS / robot / file))


def readme_numbers(robot: str) -> dict[str, float]:
    """Rows "| `key` | value | ..." of the robot README's tables."""
    text = (ASSETS / robot / "README.md").read_text()
    rows = re.findall(r"^\|\s*`(\w+)`\s*\|\s*([-+0-9.eE]+)\s*\|", text, flags=re.MULTILINE)
    numbers = {key: float(value) for key, value in rows}
    assert len(numbers) == len(rows), f"{robot} README repeats a key"
    return numbers


def motor_constants(model: mujoco.MjModel, actuator: str) -> dict[str, float]:
    """Motor-side K, R, N, V_max, I_max of a voltage-form `<general>` DC motor, from its compiled fields.

    gainprm[0] = K/R, biasprm[2] = -K^2/R, gear = N, ctrlrange = +-V_max, forcerange = +-K I_max.
    """
    act = model.actuator(actuator)
    k_over_r = float(act.gainprm[0])
    k = -float(act.biasprm[2]) / k_over_r
    return {"K": k, "R": k / k_over_r, "N": float(act.gear[0]), "V_max": float(act.ctrlrange[1]),
            "I_max": float(act.forcerange[1]) / k}


def mass_matrix(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """Dense joint-space inertia at the current state."""
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    return full


def yaw(data: mujoco.MjData) -> float:
    """Heading of the robot from the `quat` sensor (the chassis is level to within a degree)."""
    w, x, y, z = data.sensor("quat").data
    return float(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


def set_pose(model: mujoco.MjModel, data: mujoco.MjData, heading: float) -> None:
    """Turn the free joint `root` to `heading` about z, keeping the rest pose."""
    adr = model.joint("root").qposadr[0]
    data.qpos[adr + 3:adr + 7] = [np.cos(heading / 2), 0.0, 0.0, np.sin(heading / 2)]
    mujoco.mj_forward(model, data)


# --- layout and loading -------------------------------------------------------------------------------------


def robot_folders() -> list[Path]:
    return sorted(p for p in ASSETS.iterdir() if p.is_dir() and not p.name.startswith((".", "_")))


def test_all_robots_present() -> None:
    assert {p.name for p in robot_folders()} == set(CONTRACTS)


@pytest.mark.parametrize("folder", robot_folders(), ids=lambda p: p.name)
def test_robot_folder_layout(folder: Path) -> None:
    for name in (f"{folder.name}.xml", "scene.xml", "README.md"):
        assert (folder / name).is_file(), f"{folder.name} lacks {name}"
    for scene in CONTRACTS[folder.name].scenes:
        included = ET.parse(folder / scene).getroot().find("include").get("file")
        assert included in CONTRACTS[folder.name].files


@pytest.mark.parametrize("item", ROBOT_FILES, ids=_id)
def test_robot_file_loads_in_mujoco_and_pymjcf(item: tuple[str, str]) -> None:
    robot, file = item
    native = load(robot, file)
    physics = mjcf.Physics.from_mjcf_model(mjcf.from_path(str(ASSETS / robot / file)))
    assert (physics.model.nq, physics.model.nv, physics.model.nu, physics.model.nsensordata) == (
        native.nq, native.nv, native.nu, native.nsensordata)


@pytest.mark.parametrize("item", ROBOT_FILES, ids=_id)
def test_robot_file_leaves_global_settings_to_the_arena(item: tuple[str, str]) -> None:
    root = ET.parse(ASSETS / item[0] / item[1]).getroot()
    for tag in ("option", "size", "visual", "contact", "dcmotor", "include"):
        assert root.find(f".//{tag}") is None, f"{item[1]} contains <{tag}>"
    assert not [g for g in root.iter("geom") if g.get("type") in ("plane", "hfield", "mesh", "sdf")]
    assert root.find("compiler").get("angle") == "radian"


def test_robots_compose_with_pymjcf_like_the_scene_builder() -> None:
    """Freejoint removed, robots attached under prefixes, omni pairs added at arena level."""
    arena = mjcf.RootElement(model="arena")
    arena.compiler.angle = "radian"
    arena.worldbody.add("geom", name="floor", type="plane", size=[0, 0, 0.05])
    friction = None
    for i, robot in enumerate(CONTRACTS):
        model = mjcf.from_path(str(ASSETS / robot / f"{robot}.xml"))
        model.model = f"r{i}"
        model.find("body", "chassis").freejoint.remove()
        frame = arena.worldbody.attach(model)
        frame.pos = [2.0 * i, 0.0, load(robot, f"{robot}.xml").body("chassis").pos[2]]
        frame.add("freejoint")
        if robot == "omni":
            friction = model.custom.numeric[0].data
            for wheel in OMNI_WHEELS:
                arena.contact.add("pair", geom1="floor", geom2=model.find("geom", wheel), condim=3, friction=friction)
    physics = mjcf.Physics.from_mjcf_model(arena)
    assert physics.model.npair == 4
    assert physics.model.actuator("r0/motor_left").trnid[0] == physics.model.joint("r0/wheel_left").id
    physics.step(200)
    assert all(w.number == 0 for w in physics.data.warning)


# --- naming contract ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("item", ROBOT_FILES, ids=_id)
def test_naming_contract(item: tuple[str, str]) -> None:
    robot, file = item
    contract = CONTRACTS[robot]
    model = load(robot, file)
    chassis = model.body("chassis")
    assert chassis.parentid[0] == 0
    root = model.joint("root")
    assert root.type[0] == mujoco.mjtJoint.mjJNT_FREE and root.bodyid[0] == chassis.id

    origin, lookahead = model.site("origin"), model.site("lookahead")
    assert origin.bodyid[0] == chassis.id and lookahead.bodyid[0] == chassis.id
    np.testing.assert_array_equal(origin.pos, 0.0)
    assert lookahead.pos[0] > 0 and lookahead.pos[1] == 0 and lookahead.pos[2] == 0

    geom = model.geom("chassis")
    assert geom.bodyid[0] == chassis.id and geom.type[0] == mujoco.mjtGeom.mjGEOM_CYLINDER
    assert (geom.contype[0], geom.conaffinity[0]) == (2, 3)

    site_sensors = {"pos": mujoco.mjtSensor.mjSENS_FRAMEPOS, "quat": mujoco.mjtSensor.mjSENS_FRAMEQUAT,
                    "vel": mujoco.mjtSensor.mjSENS_VELOCIMETER, "gyro": mujoco.mjtSensor.mjSENS_GYRO}
    for name, kind in site_sensors.items():
        sensor = model.sensor(name)
        assert sensor.type[0] == kind
        assert sensor.objtype[0] == mujoco.mjtObj.mjOBJ_SITE and sensor.objid[0] == origin.id

    assert len(contract.wheels) == len(contract.motors)
    for wheel, motor in zip(contract.wheels, contract.motors, strict=True):
        joint = model.joint(wheel)
        assert joint.type[0] == mujoco.mjtJoint.mjJNT_HINGE and joint.bodyid[0] == model.body(wheel).id
        assert model.body(wheel).parentid[0] == chassis.id
        actuator = model.actuator(motor)
        assert actuator.trntype[0] == mujoco.mjtTrn.mjTRN_JOINT and actuator.trnid[0] == joint.id
        sensor = model.sensor(f"{wheel}_vel")
        assert sensor.type[0] == mujoco.mjtSensor.mjSENS_JOINTVEL and sensor.objid[0] == joint.id

    names = {model.sensor(i).name for i in range(model.nsensor)}
    assert names == set(site_sensors) | {f"{w}_vel" for w in contract.wheels} | set(contract.extra_sensors)
    actuators = [model.actuator(i).name for i in range(model.nu)]
    assert actuators == list(contract.motors) + list(contract.extra_actuators)


def test_carlike_steering_contract() -> None:
    model = load("carlike", "carlike.xml")
    steer = model.joint("steer")
    assert steer.type[0] == mujoco.mjtJoint.mjJNT_HINGE and model.body("steer").id == steer.bodyid[0]
    np.testing.assert_allclose(steer.axis, [0, 0, 1])
    assert model.body("wheel_front").parentid[0] == model.body("steer").id
    actuator = model.actuator("steer")
    assert actuator.trnid[0] == steer.id and actuator.gainprm[0] == 100.0 and actuator.biasprm[1] == -100.0
    np.testing.assert_allclose(actuator.ctrlrange, steer.range)
    np.testing.assert_allclose(model.sensor("steer_pos").objid[0], steer.id)
    assert model.numeric("steer_rate_limit").data[0] > 0
    # Explicit, non-zero steering armature and damping (servo rotor and bearing); dampratio 1 fills kv.
    assert model.dof_armature[steer.dofadr[0]] > 0 and model.dof_damping[steer.dofadr[0]] > 0
    assert actuator.biasprm[2] < 0


@pytest.mark.parametrize("item", ROBOT_FILES, ids=_id)
def test_collision_bits_and_groups(item: tuple[str, str]) -> None:
    """Visuals never collide; wheels, rollers, casters touch only the floor; the chassis touches floor and robots."""
    model = load(*item)
    pair_wheels = item[1] == "omni.xml"
    for i in range(model.ngeom):
        geom = model.geom(i)
        bits = (geom.contype[0], geom.conaffinity[0])
        assert int(geom.type[0]) in PRIMITIVES
        if geom.group[0] == 2:
            assert bits == (0, 0), f"visual geom {i} collides"
        elif geom.name == "chassis":
            assert bits == (2, 3)
        elif pair_wheels:
            # The fast omni wheel touches the floor only through the scene's anisotropic <pair>.
            assert geom.group[0] == 3 and bits == (0, 0) and geom.type[0] == mujoco.mjtGeom.mjGEOM_CAPSULE
        else:
            assert geom.group[0] == 3 and bits == (0, 1), f"geom {geom.name or i}"


# --- scenes at rest -----------------------------------------------------------------------------------------


def _ground_name(model: mujoco.MjModel, geom: int, contract: Contract) -> str:
    """The contract name (a geom or its nearest named ancestor body) a floor contact belongs to."""
    if model.geom(geom).name in contract.ground:
        return model.geom(geom).name
    body = model.geom_bodyid[geom]
    while model.body(body).name not in contract.ground and body != 0:
        body = model.body_parentid[body]
    return model.body(body).name


@pytest.mark.parametrize("item", SCENES, ids=_id)
def test_scene_robot_rests_on_its_wheels(item: tuple[str, str]) -> None:
    """The robot file puts the wheels exactly on z = 0: at qpos0 the floor contacts are the wheels (and caster)."""
    robot, scene = item
    model = load(robot, scene)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    floor = model.geom("floor").id
    contacts = data.contact[:data.ncon]
    assert all(floor in c.geom for c in contacts)
    touching = {_ground_name(model, int(c.geom[0] + c.geom[1] - floor), CONTRACTS[robot]) for c in contacts}
    assert touching == set(CONTRACTS[robot].ground)
    assert np.max(np.abs(contacts.dist)) < 1e-9


@pytest.mark.parametrize("robot", list(CONTRACTS))
def test_readme_geometry_and_inertia_match_model(robot: str) -> None:
    numbers = readme_numbers(robot)
    model = load(robot)
    data = mujoco.MjData(model)
    inertia = mass_matrix(model, data)
    chassis = model.body("chassis").id
    first = model.joint(CONTRACTS[robot].wheels[0])
    dof = first.dofadr[0]
    measured = {
        "mass": inertia[0, 0],
        "inertia_z": inertia[5, 5],  # free-joint yaw dof: whole robot about the origin
        "com_offset": (data.subtree_com[chassis] - data.xpos[chassis])[0],
        "wheel_radius": model.geom(CONTRACTS[robot].wheels[0]).size[0],
        "wheel_spin_inertia": inertia[dof, dof] - model.dof_armature[dof],
        "wheel_damping": model.dof_damping[dof],
        "wheel_frictionloss": model.dof_frictionloss[dof],
        "lookahead": model.site("lookahead").pos[0],
        "body_radius": model.geom("chassis").size[0],
    }
    positions = np.array([model.body(w).pos[:2] for w in CONTRACTS[robot].wheels])
    if robot == "omni":
        measured["wheel_distance"] = float(np.hypot(*positions[0]))
    else:
        measured["half_track"] = abs(positions[0, 1])
    if robot == "carlike":
        measured["wheelbase"] = model.body("steer").pos[0]
        measured["steer_limit"] = model.joint("steer").range[1]
        measured["steer_rate_limit"] = model.numeric("steer_rate_limit").data[0]
    for key, value in measured.items():
        assert key in numbers, f"{robot} README lacks `{key}`"
        assert value == pytest.approx(numbers[key], rel=1e-3, abs=1e-12), key
    assert model.body("chassis").pos[2] == pytest.approx(measured["wheel_radius"])


def test_omni_pair_friction_matches_custom_numeric() -> None:
    robot = load("omni", "omni.xml")
    scene = load("omni")
    friction = robot.numeric("omni_pair_friction").data
    assert scene.npair == len(OMNI_WHEELS)
    floor = scene.geom("floor").id
    assert {scene.geom(int(g)).name for g in scene.pair_geom2} == set(OMNI_WHEELS)
    np.testing.assert_array_equal(scene.pair_geom1, floor)
    np.testing.assert_array_equal(scene.pair_dim, 3)
    np.testing.assert_array_equal(scene.pair_friction, np.tile(friction, (len(OMNI_WHEELS), 1)))
    # The scene runs at the impratio the robot states (the arena uses it for omni-only scenes).
    assert scene.opt.impratio == robot.numeric("arena_impratio").data[0] == 1.0
    # The roller variant uses ordinary contacts and must not carry the pair numbers.
    assert load("omni", "scene_rollers.xml").npair == 0
    assert load("omni", "omni_rollers.xml").nnumeric == 0
    assert load("omni", "scene_rollers.xml").opt.impratio == 10.0


def test_omni_roller_file_is_regenerated_from_the_fast_model() -> None:
    """omni_rollers.xml is generated: it must equal what make_rollers.py writes from the current omni.xml."""
    spec = importlib.util.spec_from_file_location("make_rollers", ASSETS.parents[1] / "tools" / "make_rollers.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.build() == (ASSETS / "omni" / "omni_rollers.xml").read_text()


def test_omni_roller_model_matches_fast_model() -> None:
    """Same names, masses, inertias and motors: the drive layer may use either file unchanged."""
    fast, rollers = load("omni"), load("omni", "scene_rollers.xml")
    assert rollers.opt.jacobian == mujoco.mjtJacobian.mjJAC_SPARSE
    inertia_fast = mass_matrix(fast, mujoco.MjData(fast))
    inertia_rollers = mass_matrix(rollers, mujoco.MjData(rollers))
    np.testing.assert_allclose(inertia_rollers[:6, :6], inertia_fast[:6, :6], rtol=1e-6, atol=1e-9)
    for wheel, motor in zip(OMNI_WHEELS, CONTRACTS["omni"].motors, strict=True):
        a, b = fast.joint(wheel).dofadr[0], rollers.joint(wheel).dofadr[0]
        assert inertia_rollers[b, b] == pytest.approx(inertia_fast[a, a], rel=1e-6)
        np.testing.assert_allclose(rollers.body(wheel).pos, fast.body(wheel).pos)
        np.testing.assert_allclose(rollers.body(wheel).quat, fast.body(wheel).quat)
        for field in ("gear", "gainprm", "biasprm", "ctrlrange", "forcerange"):
            np.testing.assert_array_equal(getattr(rollers.actuator(motor), field), getattr(fast.actuator(motor), field))
    for i in range(fast.nsensor):
        assert rollers.sensor(fast.sensor(i).name).type[0] == fast.sensor(i).type[0]


# --- long run under random voltages (menagerie model_test style) --------------------------------------------


def random_drive(model: mujoco.MjModel, duration: float, seed: int, *, knot_period: float = 0.5,
                 ctrl_period: float = 0.01) -> dict[str, float]:
    """Drive every actuator with a seeded, piecewise-linear random signal over its full ctrlrange.

    Returns the worst chassis tilt [deg], the origin height range [m] and whether the chassis touched the floor.
    """
    data = mujoco.MjData(model)
    rng = np.random.default_rng(seed)
    low, high = model.actuator_ctrlrange.T
    knots = rng.uniform(low, high, size=(int(duration / knot_period) + 2, model.nu))
    chassis, chassis_geom, floor = model.body("chassis").id, model.geom("chassis").id, model.geom("floor").id
    substeps = round(ctrl_period / model.opt.timestep)
    min_up, z_low, z_high, touched = 1.0, np.inf, -np.inf, False
    for i in range(round(duration / ctrl_period)):
        phase = i * ctrl_period / knot_period
        k = int(phase)
        data.ctrl[:] = knots[k] + (phase - k) * (knots[k + 1] - knots[k])
        mujoco.mj_step(model, data, nstep=substeps)
        min_up = min(min_up, data.xmat[chassis][8])
        z_low, z_high = min(z_low, data.xpos[chassis][2]), max(z_high, data.xpos[chassis][2])
        touched |= any({chassis_geom, floor} <= set(c.geom) for c in data.contact[:data.ncon])
    assert all(w.number == 0 for w in data.warning), [(i, w.number) for i, w in enumerate(data.warning) if w.number]
    return {"tilt": float(np.degrees(np.arccos(min(min_up, 1.0)))), "z_low": z_low, "z_high": z_high,
            "touched": touched}


def _check_random_run(robot: str, scene: str, duration: float) -> None:
    model = load(robot, scene)
    result = random_drive(model, duration, seed=7)
    radius = model.body("chassis").pos[2]
    assert not result["touched"], "chassis touched the floor"
    assert result["tilt"] < 15.0
    # Wheels stay on the floor: no bouncing, no sinking.
    assert 0.9 * radius < result["z_low"] and result["z_high"] < 1.2 * radius


@pytest.mark.parametrize("item", SCENES, ids=_id)
def test_scene_survives_5s_of_random_voltages(item: tuple[str, str]) -> None:
    _check_random_run(*item, duration=5.0)


@pytest.mark.slow
@pytest.mark.parametrize("item", SCENES, ids=_id)
def test_scene_survives_60s_of_random_voltages(item: tuple[str, str]) -> None:
    _check_random_run(*item, duration=60.0)
