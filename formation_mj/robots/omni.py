"""The omni robot type (3,0): four omni wheels at 0/90/180/270 deg (seed 000 eq. 5).

Two fidelities: `fast`, capsule wheels whose floor contact is an anisotropic `<pair>` (low
friction along the axle, as the rollers give), and `rollers`, every passive roller modelled.
"""

from __future__ import annotations

import mujoco

from formation_mj.kinds import OMNIDIRECTIONAL
from formation_mj.resources import mjcf_dir
from formation_mj.robots.robot_type import Preset, register_robot_type


@register_robot_type  # the name binds to the registered RobotType
class Omni:
    name = "omni"
    kind = OMNIDIRECTIONAL
    description = "four omni wheels at 0/90/180/270 deg (seed 000 eq. 5), driven axles, passive rollers"
    files = {"fast": mjcf_dir() / "omni" / "omni.xml", "rollers": mjcf_dir() / "omni" / "omni_rollers.xml"}
    presets = {"default": Preset("seed 000 as chosen in docs/models.md §2.5: D = 0.2 m, r_w = 0.05 m, 20 kg, d = l_c = 0.2 m")}

    @staticmethod
    def floor_pairs(model: mujoco.MjSpec) -> list[mujoco.MjsGeom]:
        """The capsule wheels whose floor contact is an anisotropic `<pair>` (none for rollers)."""
        wheels = (model.geom(f"wheel_{n}") for n in range(4))
        return [g for g in wheels if g is not None and g.type == mujoco.mjtGeom.mjGEOM_CAPSULE]

