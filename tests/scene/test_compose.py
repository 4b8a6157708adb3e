"""Scene composition with MjSpec: robots in groups give the same model as robots one by one, the
names follow the `<robot>/` contract, and composing prints nothing and writes no MuJoCo log."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from formation_mj.scenario.schema import RobotSpec
from formation_mj.scene import builder

ROOT = Path(__file__).resolve().parents[2]


def _robots(n: int) -> list[RobotSpec]:
    types = ("diffdrive", "omni", "carlike")
    return [RobotSpec(name=f"r{i}", robot_type=types[i % 3], preset="default", controller="kanayama",
                      pose=(1.0 * (i % 7), 1.0 * (i // 7), 0.1 * i)) for i in range(n)]


def _arrays(model: mujoco.MjModel) -> dict[str, np.ndarray]:
    return {k: getattr(model, k) for k in dir(model) if isinstance(getattr(model, k, None), np.ndarray)}


def test_groups_give_the_model_of_one_robot_at_a_time(monkeypatch):
    assert builder.group_size(20) == 4 and builder.group_size(1) == 1 and builder.group_size(1000) == 31
    robots = _robots(20)
    grouped = builder.compile_scene(builder.compose(robots))
    monkeypatch.setattr(builder, "group_size", lambda n: 1)
    single = builder.compile_scene(builder.compose(robots))
    a, b = _arrays(grouped), _arrays(single)
    assert a.keys() == b.keys()
    assert [k for k in a if a[k].tobytes() != b[k].tobytes()] == []


def test_names_follow_the_robot_prefix():
    model = builder.compile_scene(builder.compose(_robots(10)))
    for i in range(10):
        chassis = model.body(f"r{i}/chassis")
        base = model.body(f"r{i}/")
        assert chassis.parentid[0] == base.id and base.parentid[0] == 0
        assert model.joint(f"r{i}/root").bodyid[0] == base.id
        assert model.jnt_type[model.joint(f"r{i}/root").id] == mujoco.mjtJoint.mjJNT_FREE
    assert model.npair == 4 * len([i for i in range(10) if i % 3 == 1])  # the omni robots' floor pairs


def test_composing_prints_nothing_and_writes_no_log(tmp_path):
    code = ("import mujoco, warnings\n"
            "warnings.simplefilter('error')\n"
            "from formation_mj.scene import builder\n"
            "from formation_mj.scenario.schema import RobotSpec\n"
            "robots = [RobotSpec(f'r{i}', 'diffdrive', 'default', (0.5 * i, 0.0, 0.0), 'kanayama') for i in range(30)]\n"
            "builder.compile_scene(builder.compose(robots))\n"
            "assert mujoco.get_mju_user_warning() is None, 'the warning handler was not restored'\n")
    res = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120,
                         env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert res.returncode == 0, res.stderr
    assert res.stdout == "" and res.stderr == ""
    assert list(tmp_path.iterdir()) == []  # no MUJOCO_LOG.TXT


def test_other_mujoco_warnings_still_reach_the_user():
    with builder._quiet_empty_prefix(), pytest.warns(RuntimeWarning, match="MuJoCo: something else"):
        handler = mujoco.get_mju_user_warning()
        handler("something else")
        handler(f"{builder.EMPTY_PREFIX} may prevent ...")  # dropped
