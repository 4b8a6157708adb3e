"""`formation-mj export` writes one MJCF that loads with the same bodies, actuators and options."""

from pathlib import Path

import mujoco

from formation_mj.cli import main
from formation_mj.runner import prepare
from formation_mj.scenario.schema import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def test_exported_scene_matches_the_run(tmp_path):
    for name in ("triangle_line.toml", "omni_wedge_line.toml"):
        out = tmp_path / f"{name}.xml"
        assert main(["export", str(SCENARIOS / name), str(out)]) == 0
        exported = mujoco.MjModel.from_xml_path(str(out))
        model = prepare(load_scenario(SCENARIOS / name)).model
        names = lambda m, kind, n: [mujoco.mj_id2name(m, kind, i) for i in range(n)]  # noqa: E731
        assert names(exported, mujoco.mjtObj.mjOBJ_BODY, exported.nbody) == names(model, mujoco.mjtObj.mjOBJ_BODY, model.nbody)
        assert names(exported, mujoco.mjtObj.mjOBJ_ACTUATOR, exported.nu) == names(model, mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu)
        assert exported.npair == model.npair
        assert exported.opt.timestep == model.opt.timestep
        assert exported.opt.cone == model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
        assert exported.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        # omni-only scenes run at the omni robot's arena_impratio (1), others at the arena's 10
        assert exported.opt.impratio == model.opt.impratio == (1.0 if name.startswith("omni") else 10.0)
