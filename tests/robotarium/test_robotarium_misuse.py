"""The facade's argument and call-order checks fail as the original's do: AssertionError with a
message saying what was expected and what was received."""

from __future__ import annotations

import numpy as np
import pytest

from formation_mj.robotarium import Robotarium


def nominal(tmp_path, n=3, **kw):
    ic = np.vstack([np.linspace(-0.5, 0.5, n), np.zeros(n), np.zeros(n)])
    return Robotarium(number_of_robots=n, initial_conditions=ic, plant="nominal", out=tmp_path, **kw)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"number_of_robots": 2.0}, "NumberOfRobots must be an integer. Received type float."),
    ({"number_of_robots": 51}, "Number of robots must be >= 1 and <= 50"),
    ({"number_of_robots": 2, "show_figure": 1}, "show_figure must be a boolean. Received type int."),
    ({"number_of_robots": 2, "sim_in_real_time": "yes"}, "sim_in_real_time must be a boolean. Received type str."),
    ({"number_of_robots": 2, "initial_conditions": [[0, 0, 0]]}, "InitialConditions must be a numpy ndarray"),
    ({"number_of_robots": 2, "initial_conditions": np.zeros((2, 2))}, "Expected a 3 x 2 array but received a 2 x 2"),
    ({"number_of_robots": 2, "obstacles": np.zeros((2, 2))}, "Obstacles must be a numpy ndarray of M x 2 x 2"),
    ({"number_of_robots": 2, "plant": "kinematic"}, "plant must be 'mujoco' or 'nominal'"),
    ({"number_of_robots": 2, "onboard_sensors": {"noise": 1}}, "onboard_sensors takes noise (a boolean)"),
])
def test_bad_constructor_arguments_fail_with_the_originals_kind_of_message(tmp_path, kwargs, message):
    with pytest.raises(AssertionError, match=message.replace("(", r"\(").replace(")", r"\)").replace(".", r"\.")):
        Robotarium(plant=kwargs.pop("plant", "nominal"), out=tmp_path, **kwargs)


def test_unknown_keywords_are_refused(tmp_path):
    with pytest.raises(TypeError, match="unknown keyword"):
        Robotarium(number_of_robots=1, plant="nominal", out=tmp_path, show_figures=True)


def test_get_poses_twice_without_step_fails(tmp_path):
    r = nominal(tmp_path)
    r.get_poses()
    with pytest.raises(AssertionError, match=r"Can only call get_poses\(\) once per call of step\(\)"):
        r.get_poses()


def test_step_without_get_poses_fails_and_the_proper_order_works(tmp_path):
    r = nominal(tmp_path)
    with pytest.raises(AssertionError, match=r"Make sure you call get_poses before calling step\(\)"):
        r.step()
    r.get_poses()
    r.step()
    with pytest.raises(AssertionError, match="get_poses before calling step"):
        r.step()
    r.get_poses()  # after a step, once more


@pytest.mark.parametrize(("ids", "velocities", "message"), [
    (np.arange(3), np.zeros((3, 3)), "Velocities must be a 2 x N numpy ndarray .* Received 3 x 3"),
    (np.arange(3), np.zeros(6), "Velocities must be a 2 x N numpy ndarray .* Received 6"),
    (np.arange(4), np.zeros((2, 4)), r"Column count of velocities \(4\) must be <= number_of_robots \(3\)"),
    (np.arange(2), np.zeros((2, 3)), "ids must be 3 integer robot ids"),
    (np.array([0, 5]), np.zeros((2, 2)), r"Robot id\(s\) \[5\] do not exist: ids must be between 0 and 2"),
    (np.array([-1]), np.zeros((2, 1)), r"Robot id\(s\) \[-1\] do not exist"),
    (np.arange(3), np.full((2, 3), np.nan), "Velocities must be finite"),
])
def test_wrong_shapes_and_unknown_ids_fail(tmp_path, ids, velocities, message):
    r = nominal(tmp_path)
    with pytest.raises(AssertionError, match=message):
        r.set_velocities(ids, velocities)


def test_commands_of_some_robots_hold_until_set_again(tmp_path):
    r = nominal(tmp_path, onboard_sensors={"noise": False})
    r.get_poses()
    r.set_velocities(np.array([1]), np.array([[0.1], [0.0]]))
    r.step()
    x = r.get_poses()
    r.step()  # no new command: robot 1 goes on at 0.1 m/s
    y = r.get_poses()
    assert y[0, 1] - x[0, 1] == pytest.approx(0.1 * Robotarium.TIME_STEP, abs=1e-15)
    assert y[0, 0] == x[0, 0]


def test_the_first_poses_are_the_initial_conditions_on_physics(tmp_path):
    ic = np.array([[0.3, -0.4], [0.2, 0.5], [1.0, -2.0]])
    r = Robotarium(number_of_robots=2, initial_conditions=ic, out=tmp_path)
    np.testing.assert_allclose(r.get_poses(), ic, atol=1e-12)
    r.close()


@pytest.mark.parametrize(("ic", "obstacles", "message"), [
    (np.array([[0.0, 0.05], [0.0, 0.0], [0.0, 0.0]]), None, r"starts inside robot 'robot_0' .*\(column 1\)"),
    (np.zeros((3, 1)), np.array([[[0.0, 0.0], [-1.0, 1.0]]]), r"starts inside obstacle .*\(column 0\)"),
    (np.array([[5.0], [0.0], [0.0]]), None, r"outside the arena.*\(column 0\)"),
])
def test_initial_conditions_the_physics_cannot_place_fail_naming_the_column(tmp_path, ic, obstacles, message):
    with pytest.raises(AssertionError, match="Initial conditions cannot be placed on physics: .*" + message):
        Robotarium(number_of_robots=ic.shape[1], initial_conditions=ic, obstacles=obstacles, out=tmp_path)
