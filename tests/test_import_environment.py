"""`import formation_mj` changes no environment variable, and a user's own mujoco.Renderer behaves the
same with and without formation-mj imported (whatever MUJOCO_GL the user set, or none)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

IMPORT_ALL = "import formation_mj, formation_mj.api, formation_mj.runner, formation_mj.cli, formation_mj.batch.worker\n"

RENDER = """
import mujoco
m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size="1"/></worldbody></mujoco>')
try:
    r = mujoco.Renderer(m, 8, 8)
    r.update_scene(mujoco.MjData(m))
    print('rendered', r.render().shape)
except Exception as exc:
    print('failed', type(exc).__name__)
"""


def _python(code: str, gl: str | None, *extra: str) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    if gl is not None:
        env["MUJOCO_GL"] = gl
    return subprocess.run([sys.executable, *extra, "-c", code], env=env, capture_output=True, text=True, timeout=120)


def _environment_change(imports: str, gl: str | None) -> str:
    code = "import os, json\nbefore = dict(os.environ)\n" + imports + \
        "print(json.dumps(sorted(set(os.environ.items()) ^ set(before.items()))))\n"
    res = _python(code, gl, "-W", "error")  # a warning (a renderer probing GLFW without a display) fails
    assert res.returncode == 0, res.stderr
    return res.stdout.strip()


@pytest.mark.parametrize("gl", [None, "egl"])
def test_import_changes_no_environment_variable_and_warns_nothing(gl):
    """Only what importing MuJoCo itself changes (with MUJOCO_GL=egl it sets PYOPENGL_PLATFORM)."""
    mujoco_alone = _environment_change("import mujoco\n", gl)
    with_formation_mj = _environment_change(IMPORT_ALL + f"assert formation_mj.runner.__file__.startswith({str(ROOT)!r})\n", gl)
    assert with_formation_mj == mujoco_alone
    if gl is None:
        assert with_formation_mj == "[]"


@pytest.mark.parametrize("gl", [None, "egl"])
def test_a_users_renderer_is_unaffected_by_importing_formation_mj(gl):
    alone = _python(RENDER, gl)
    after = _python(IMPORT_ALL + RENDER, gl)
    assert alone.returncode == after.returncode == 0, alone.stderr + after.stderr
    assert after.stdout.splitlines()[-1] == alone.stdout.splitlines()[-1]
