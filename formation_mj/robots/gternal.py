"""The GTernal: the Robotarium's differential-drive robot (its Python simulator's V2.0.0 constants).

A robot type of its own, kind (2,0) like `diffdrive`, because its robot file carries the
Robotarium's sensors (wheel encoders, IMU, seven time-of-flight rangefinders) that no other robot
has. Its file follows the diffdrive file's element names, so it takes the diffdrive's preset keys
(assets/mjcf/gternal/README.md says which numbers are published and which estimated).
"""

from __future__ import annotations

from formation_mj.kinds import UNICYCLE
from formation_mj.resources import mjcf_dir
from formation_mj.robots.diffdrive import Diffdrive
from formation_mj.robots.drive import Drive
from formation_mj.robots.robot_type import Preset, register_robot_type

PRESETS = {
    "default": Preset("the Robotarium's GTernal: wheel radius 0.016 m, base length 0.11 m, diameter 0.11 m, "
                      "gear 100.37 (published); 0.25 kg and a 6 V gearmotor (estimated)"),
    "robotarium": Preset("the GTernal of the Robotarium simulator V2.0.0; same as default"),
}


@register_robot_type  # the name binds to the registered RobotType
class Gternal:
    name = "gternal"
    kind = UNICYCLE
    description = "the Robotarium's GTernal: differential drive with encoders, IMU and seven rangefinders"
    files = {"fast": mjcf_dir() / "gternal" / "gternal.xml"}
    presets = PRESETS
    preset_keys = Diffdrive.preset_keys
    apply = staticmethod(Diffdrive.apply)
    drive = Drive
