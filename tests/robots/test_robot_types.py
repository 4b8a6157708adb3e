"""Robot types are one module each in robots/: their capabilities, their drives, and a user type
brought as its own robot file, registered without editing formation_mj."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from formation_mj.control.base import COMMAND_KINDS, Command, Controller, RobotState
from formation_mj.kinds import CAR_LIKE, OMNIDIRECTIONAL, UNICYCLE
from formation_mj.robots.carlike_drive import CarlikeDrive
from formation_mj.robots.drive import Drive
from formation_mj.robots.types import ROBOT_TYPES, Preset, RobotType, get_robot_type, register_robot_type
from formation_mj.runner import prepare, run
from formation_mj.scenario.errors import ScenarioError
from formation_mj.scenario.schema import parse_scenario


def one_robot(robot_type: str, controller: str = "kanayama", duration: float = 0.2) -> dict:
    return {"duration_s": duration, "reference": {"type": "line", "start": [0, 0], "heading": 0, "speed": 0.1},
            "robots": [{"name": "r", "type": robot_type, "pose": [0, 0, 0], "controller": controller}]}


@pytest.fixture
def forget_types():
    """Forget the robot types a test registers (a registry itself forgets nothing)."""
    before = set(ROBOT_TYPES)
    yield
    for name in set(ROBOT_TYPES) - before:
        del ROBOT_TYPES._entries[name]


def test_builtin_capabilities_follow_from_the_campion_kind():
    dd, omni, car = (get_robot_type(n) for n in ("diffdrive", "omni", "carlike"))
    assert ROBOT_TYPES.names()[:3] == ["diffdrive", "omni", "carlike"]
    assert (dd.kind, dd.holonomic, dd.steered, dd.drive) == (UNICYCLE, False, False, Drive)
    assert (omni.kind, omni.holonomic, omni.steered, omni.drive) == (OMNIDIRECTIONAL, True, False, Drive)
    assert (car.kind, car.holonomic, car.steered, car.drive) == (CAR_LIKE, False, True, CarlikeDrive)
    assert omni.fidelities == ("fast", "rollers") and "seed004" in dd.presets


@pytest.mark.parametrize("name", ["diffdrive", "omni", "carlike"])
def test_declared_commands_are_the_ones_the_drive_takes(name):
    """`accepts` says yes exactly where the type's drive turns the command into torques."""
    rtype = get_robot_type(name)
    params = prepare(parse_scenario(one_robot(name))).params[0]
    assert params.holonomic == rtype.holonomic and params.steered == rtype.steered and params.kind == rtype.kind
    n = params.n_wheels
    for kind in COMMAND_KINDS:  # the loop checks other widths before a drive sees them (sim/loop.py)
        for width in (n, n + 1) if kind == "wheel_torque" else (2, 3):
            drive = rtype.drive(params, control_period=0.01)
            state = RobotState(0.0, 0.0, 0.0, u=0.1, wheel_rates=np.zeros(n))
            try:
                tau = drive.torques(Command(kind, np.full(width, 0.01)), state)
            except ValueError:
                taken = False
            else:
                taken = bool(np.all(np.isfinite(tau))) and tau.shape == (n,)
            assert rtype.accepts(kind, width, n) == taken, (name, kind, width)


def test_a_user_type_is_its_robot_file_registered(tmp_path, forget_types):
    """A plugin's robot (here a copy of the diffdrive file) runs with no edit of formation_mj."""
    file = tmp_path / "mybot.xml"
    shutil.copy(get_robot_type("diffdrive").files["fast"], file)
    rtype = register_robot_type(name="test_mybot", kind=UNICYCLE, description="a copy of the diffdrive file",
                                files={"fast": file}, presets={"light": Preset("lighter", {"mass": 0.4})})
    assert isinstance(rtype, RobotType) and list(rtype.presets) == ["light", "default"]
    assert rtype.commands == {"velocity": (2,), "acceleration": (2,), "wrench": (2,)} and rtype.drive is Drive
    assert register_robot_type(name="test_mybot", kind=UNICYCLE, description="a copy of the diffdrive file",
                               files={"fast": file}) is rtype  # the same declaration again: a no-op
    mine, builtin = (prepare(parse_scenario(one_robot(t))).params[0] for t in ("test_mybot", "diffdrive"))
    assert mine.mass == pytest.approx(builtin.mass) and mine.lookahead == pytest.approx(builtin.lookahead)
    res = run(parse_scenario(one_robot("test_mybot")))
    assert res.status == "ok" and res.trajectory["pose"][-1, 0, 0] > 0.0
    with pytest.raises(ValueError, match="'test_mybot' is already registered"):
        register_robot_type(name="test_mybot", kind=OMNIDIRECTIONAL, description="other", files={"fast": file})


def test_a_decorated_class_declares_a_type(tmp_path, forget_types):
    file = tmp_path / "wide.xml"
    shutil.copy(get_robot_type("omni").files["fast"], file)

    @register_robot_type
    class Wide:
        name = "test_wide"
        kind = OMNIDIRECTIONAL
        description = "omni copy"
        files = {"fast": file}

    assert Wide is get_robot_type("test_wide") and Wide.holonomic
    assert Wide.accepts("velocity", 3, 4) and not Wide.accepts("drive_steer", 2, 4)


@pytest.mark.parametrize(("fields", "message"), [
    ({"kind": "(4,0)"}, "unknown Campion kind"),
    ({"files": {"fast": "no/such/file.xml"}}, "no robot file"),
    ({"drive": object}, "drive must be a subclass"),
    ({"wheels": 3}, r"unknown field\(s\) \['wheels'\]"),
])
def test_bad_types_are_rejected(fields, message, forget_types):
    good = {"name": "test_bad", "kind": UNICYCLE, "description": "x", "files": get_robot_type("diffdrive").files}
    with pytest.raises((ValueError, TypeError), match=message):
        register_robot_type(**{**good, **fields})
    assert "test_bad" not in ROBOT_TYPES


def test_laws_state_kinds_and_the_scenario_check_names_what_is_missing():
    data = one_robot("carlike", controller="omni_planner")
    with pytest.raises(ScenarioError, match=r"law 'omni_planner' does not support robot 'r' \(type carlike, car-like "
                                            r"\(1,1\)\): it needs a robot of kind omnidirectional \(3,0\)"):
        parse_scenario(data)
    with pytest.raises(TypeError, match="not robot_types"):
        class Old(Controller):  # the old declaration would be ignored: it is refused
            robot_types = ("diffdrive",)
