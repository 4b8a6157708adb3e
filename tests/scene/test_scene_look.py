"""Every composed (and exported) scene carries the robots' colours and the video's cameras."""

from pathlib import Path

import mujoco
import numpy as np

from formation_mj.cli import main
from formation_mj.record.colours import OKABE_ITO, ROBOT_ORDER, robot_rgb, robot_rgba8, variant_rgb
from formation_mj.record.meshes import geom_rgba

ROOT = Path(__file__).resolve().parents[2]


def test_exported_scene_has_the_colours_and_cameras(tmp_path):
    xml = tmp_path / "scene.xml"
    assert main(["export", str(ROOT / "scenarios" / "triangle_line.toml"), str(xml)]) == 0
    model = mujoco.MjModel.from_xml_path(str(xml))
    names = ["leader", "f1", "f2"]
    assert {model.camera(i).name for i in range(model.ncam)} == {"top", *(f"{n}/chase" for n in names)}
    assert model.cam_mode[model.camera("top").id] == mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM
    for i, name in enumerate(names):
        chase = model.camera(f"{name}/chase").id
        assert model.cam_bodyid[chase] == model.body(f"{name}/chassis").id  # turns with the robot
        shell = model.geom(f"{name}/chassis").id
        body_geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == model.geom_bodyid[shell]
                      and model.geom_matid[g] >= 0]
        colours = {tuple(np.round(geom_rgba(model, g)[:3], 6)) for g in body_geoms}
        assert tuple(np.round(robot_rgb(i), 6)) in colours, name


def test_palette_is_okabe_ito_and_robots_differ():
    assert len(set(ROBOT_ORDER)) == len(OKABE_ITO) == 8
    assert robot_rgba8(0) == (0xE6, 0x9F, 0x00, 255)  # orange
    assert len({robot_rgb(i) for i in range(8)}) == 8 and robot_rgb(8) == robot_rgb(0)
    assert robot_rgb(0) != variant_rgb(0)
