"""The two forms of a law: the one-class array form documented in docs/api.md ("Writing a control
law") and a law written robot by robot (examples/proportional_lpsi.py, run through `StepLaws`) are
the same law and give the same run; the example, in the form plugins were written in before the
array form was the class itself, keeps working unchanged."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from helpers import make_diffdrive

from formation_mj import api
from formation_mj.control.base import BatchObservation, Controller, Observation, RobotState, StepLaws, batch_law
from formation_mj.control.controllers import CONTROLLERS, all_controllers, get_controller
from formation_mj.runner import prepare

ROOT = Path(__file__).resolve().parents[2]
DOC_NAME = "test_doc_proportional_lpsi"


@pytest.fixture(scope="module")
def doc_law() -> type:
    """The class of the first code block of docs/api.md "Writing a control law", registered under
    a test name (the example plugin holds `proportional_lpsi`)."""
    text = (ROOT / "docs" / "api.md").read_text()
    section = text[text.index("## Writing a control law"):]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    assert '@register_controller("proportional_lpsi")' in code
    if DOC_NAME not in CONTROLLERS:
        exec(compile(code.replace('"proportional_lpsi"', f'"{DOC_NAME}"'), "docs/api.md", "exec"), {})
    return get_controller(DOC_NAME)


@pytest.fixture(scope="module")
def example_law() -> type:
    return api.load_plugins([ROOT / "examples" / "proportional_lpsi.py"])[0].ProportionalLPsi


def _run(law: str) -> api.RunResult:
    sc = api.load_scenario(ROOT / "scenarios" / "triangle_line.toml", controllers={"follower": law})
    return api.run(sc, duration=2.0)


def test_the_documented_class_runs_its_array_form_and_the_example_runs_robot_by_robot(doc_law, example_law):
    followers = prepare(api.load_scenario(ROOT / "scenarios" / "triangle_line.toml")).params[1:]
    block = batch_law([doc_law(p, control_period=0.01) for p in followers])
    assert type(block) is doc_law and len(block.members) == len(followers) == 2
    assert isinstance(batch_law([example_law(p, control_period=0.01) for p in followers]), StepLaws)


def test_the_two_forms_give_the_same_run(doc_law, example_law):
    rows, alone = _run(DOC_NAME), _run("proportional_lpsi")
    assert rows.ok and alone.ok
    for key, a in rows.trajectory.items():
        if key == "controllers":  # the registry names, which differ by construction
            continue
        b = alone.trajectory[key]
        if a.dtype.kind == "f":
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-9, equal_nan=True, err_msg=key)
        else:
            assert np.array_equal(a, b), key
    # a law that steers: the followers' commands move, and the signals are the law's l and psi
    assert np.ptp(rows.trajectory["command"][:, 1:, 1]) > 0.1
    l_rec = rows.trajectory["diag/f1/l"]
    assert np.all(np.isfinite(l_rec)) and 0.05 < np.median(l_rec) < 2.0


def test_every_shipped_law_is_one_class() -> None:
    """Each built-in law is its array form alone: no per-robot method of its own, and no second
    class of the law's array form beside it in its module."""
    import inspect

    from formation_mj.control.base import BatchLaw

    shipped = [cls for cls in all_controllers().values() if cls.__module__.startswith("formation_mj.control.laws.")]
    assert len(shipped) == 16  # the 15 laws of the papers and `external` (the caller's commands)
    for cls in shipped:
        assert cls.array_form(), cls.name
        assert not {"step", "reset", "applied", "diagnostics"} & set(vars(cls)), cls.name
        module = inspect.getmodule(cls)
        others = [c for c in vars(module).values() if inspect.isclass(c) and issubclass(c, BatchLaw)
                  and not issubclass(c, Controller)]
        assert not others, (cls.name, others)


def test_robots_one_block_cannot_run_are_each_a_block_of_one_told_what_was_applied() -> None:
    """`stackable` False: `StepLaws` runs each robot's block of one, and its `applied_rows` still
    sees the command after the limits (an observer would otherwise integrate the uncut input)."""

    class Told(Controller):
        command_kind, command_width = "velocity", 2

        @classmethod
        def stackable(cls, laws):
            return False

        def setup(self):
            self.told = []

        def step_rows(self, obs):
            return np.column_stack([obs.own[:, 0], np.zeros(len(obs.own))])

        def applied_rows(self, values):
            self.told.append(values.copy())

    laws = [Told(make_diffdrive(f"r{j}"), control_period=0.01) for j in range(2)]
    block = batch_law(laws)
    assert isinstance(block, StepLaws)
    seen = [Observation(0.0, RobotState(float(j + 1), 0.0, 0.0), None) for j in range(2)]
    obs = BatchObservation(0.0, np.zeros((2, 8)), per_robot=lambda: seen)
    block.reset_rows(obs)
    assert np.array_equal(block.step_rows(obs), [[1.0, 0.0], [2.0, 0.0]])
    block.applied_rows(np.array([[1.0, 0.0], [1.5, 0.0]]))  # robot 1's command cut by a limit
    assert np.array_equal(laws[0]._alone().told, [[[1.0, 0.0]]])
    assert np.array_equal(laws[1]._alone().told, [[[1.5, 0.0]]])
