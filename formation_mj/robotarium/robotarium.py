"""`Robotarium`: the Robotarium simulator's class (robotarium_python_simulator V2.0.0) on formation-mj.

A script written for the Robotarium runs unchanged but for its import line:

    from formation_mj.robotarium import Robotarium
    r = Robotarium(number_of_robots=4, initial_conditions=poses)
    for _ in range(900):
        x = r.get_poses()
        r.set_velocities(np.arange(4), dxu)
        r.step()
    r.debug()

The robots are GTernals on MuJoCo physics (assets/mjcf/gternal): each step the original's wheel-speed
threshold, then the drive layer tracks (v, omega) with torque-driven wheels for TIME_STEP. The
sensors read the physics. `plant="nominal"` integrates the original's Euler step instead. Misuse
fails with an AssertionError in the original's words. docs/robotarium.md.
"""

from __future__ import annotations

import atexit
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from formation_mj.robotarium import checks, report
from formation_mj.robotarium.constants import Constants, threshold
from formation_mj.robotarium.euler import EulerPlant
from formation_mj.robotarium.physics import PhysicsPlant
from formation_mj.robotarium.sensors import Onboard

FLAGS = ("show_figure", "sim_in_real_time", "use_distance_sensors", "skip_initialization", "show_arena_boundaries",
         "show_robot_patches", "show_distance_endpoints", "show_distance_rays", "show_obstacles")
DEFAULTS: dict[str, Any] = {"number_of_robots": -1, "show_figure": False, "initial_conditions": np.array([]),
                            "use_distance_sensors": False, "obstacles": None, "sim_in_real_time": True,
                            "skip_initialization": False, "show_arena_boundaries": True, "show_robot_patches": True,
                            "show_distance_endpoints": True, "show_distance_rays": False, "show_obstacles": True,
                            # formation-mj's own keywords
                            "plant": "mujoco", "onboard_sensors": None, "out": "robotarium_output"}
SENSOR_KEYS = {"noise": True, "seed": 0}  # `onboard_sensors`: the noise model on or off, its stream's seed


def _fail(message: str) -> None:
    raise AssertionError(message)  # the original's kind of failure (its checks are asserts)


def _check_arguments(k: dict[str, Any]) -> None:
    """The original's checks on the constructor's arguments, in its words, and those of formation-mj's keywords."""
    n = k["number_of_robots"]
    if not isinstance(n, int) or isinstance(n, bool):
        _fail(f"NumberOfRobots must be an integer. Received type {type(n).__name__}.")
    for flag in FLAGS:
        if not isinstance(k[flag], bool):
            _fail(f"{flag} must be a boolean. Received type {type(k[flag]).__name__}.")
    ic = k["initial_conditions"]
    if not isinstance(ic, np.ndarray):
        _fail(f"InitialConditions must be a numpy ndarray. Received type {type(ic).__name__}.")
    if not 1 <= n <= 50:
        _fail(f"Number of robots must be >= 1 and <= 50 (formation-mj needs one robot at least), received {n}")
    if ic.size > 0 and (ic.shape != (3, n) or not np.isfinite(ic).all()):
        _fail(f"Initial conditions must be a finite 3 x N array, where N is the number of robots. Expected a 3 x {n} "
              f"array but received a {' x '.join(map(str, ic.shape))} array.")
    obs = k["obstacles"]
    if obs is not None and (not isinstance(obs, np.ndarray) or obs.ndim != 3 or obs.shape[1:] != (2, 2)):
        got = f"shape {' x '.join(map(str, obs.shape))}" if isinstance(obs, np.ndarray) else f"type {type(obs).__name__}"
        _fail(f"Obstacles must be a numpy ndarray of M x 2 x 2 segments [[x1, x2], [y1, y2]]. Received {got}.")
    if k["plant"] not in ("mujoco", "nominal"):
        _fail(f"plant must be 'mujoco' or 'nominal'. Received {k['plant']!r}.")


def _sensor_options(given: Mapping[str, Any] | None) -> dict[str, Any]:
    options = dict(SENSOR_KEYS)
    if given is None:
        return options
    unknown = sorted(set(given) - set(SENSOR_KEYS))
    if unknown or not isinstance(given.get("noise", True), bool) or \
            not isinstance(given.get("seed", 0), int) or isinstance(given.get("seed", 0), bool):
        _fail(f"onboard_sensors takes noise (a boolean) and seed (an integer). Received {dict(given)!r}.")
    options.update(given)
    return options


def random_poses(n: int, rng: np.random.Generator, spacing: float = 0.5, width: float = 2.75,
                 height: float = 1.75) -> np.ndarray:
    """(3, n) poses at least `spacing` apart in a centred width x height rectangle (the original's
    size for poses it picks), headings uniform; spacing shrinks when n robots cannot fit it."""
    while True:
        points: list[np.ndarray] = []
        for _ in range(200 * n):
            p = rng.uniform([-width / 2, -height / 2], [width / 2, height / 2])
            if all(np.hypot(*(p - q)) >= spacing for q in points):
                points.append(p)
                if len(points) == n:
                    xy = np.array(points).T
                    return np.vstack([xy, rng.uniform(-np.pi, np.pi, n)])
        spacing *= 0.8


class Robotarium(Constants):
    """The Robotarium simulator's interface on formation-mj (module docstring)."""

    def __init__(self, **kwargs: Any):
        unknown = sorted(set(kwargs) - set(DEFAULTS))
        if unknown:
            raise TypeError(f"Robotarium got unknown keyword(s) {unknown}; expected some of {sorted(DEFAULTS)}")
        k = {**DEFAULTS, **kwargs}
        _check_arguments(k)
        self.number_of_robots: int = k["number_of_robots"]
        self.show_figure, self.obstacles = k["show_figure"], k["obstacles"]
        for flag in FLAGS[4:]:
            setattr(self, flag, k[flag])
        sensors = _sensor_options(k["onboard_sensors"])
        self._rng = np.random.default_rng(sensors["seed"])
        poses = k["initial_conditions"].astype(float) if k["initial_conditions"].size else \
            random_poses(self.number_of_robots, self._rng)
        self.plant_name, self.out = k["plant"], Path(k["out"])
        self._segments = np.zeros((0, 2, 2)) if self.obstacles is None else \
            np.array([s for s in np.asarray(self.obstacles, float) if np.isfinite(s).all()]).reshape(-1, 2, 2)
        # the robots are placed at their initial poses, not driven there (docs/robotarium.md, "Initialisation")
        if self.plant_name == "mujoco":
            self._physics: PhysicsPlant | None = PhysicsPlant(poses, self.obstacles, sensors["seed"], self.show_figure,
                                                              k["sim_in_real_time"])
            self._poses = self._physics.poses
        else:
            self._physics, self._euler = None, EulerPlant(poses)
            self._poses = self._euler.poses.copy()
        self._sensors = Onboard(self.number_of_robots, self._rng, sensors["noise"], k["use_distance_sensors"])
        self._sensors.start(self._truth())
        self._velocities = np.zeros((2, self.number_of_robots))
        self._called_step_already, self._checked_poses_already = True, False
        self._errors: dict[str, int] = {}
        self._iteration = 0
        self._history: dict[str, list] = {"poses": [], "commands": [], "applied": []}
        self._closed = False
        atexit.register(self.close)

    # -- the script's calls ---------------------------------------------------------------------
    def get_poses(self) -> np.ndarray:
        """(3, N) poses (x, y, theta) now; once per `step()`."""
        if self._checked_poses_already:
            _fail("Can only call get_poses() once per call of step()!")
        self._called_step_already, self._checked_poses_already = False, True
        return self._poses.copy()

    def set_velocities(self, ids: Any, velocities: np.ndarray) -> None:
        """(v, omega) commands [m/s, rad/s] of robots `ids`, a 2 x len(ids) array; they hold until set again."""
        n = self.number_of_robots
        if not isinstance(velocities, np.ndarray) or velocities.ndim != 2 or velocities.shape[0] != 2:
            got = " x ".join(map(str, np.shape(velocities))) if isinstance(velocities, np.ndarray) else type(velocities).__name__
            _fail(f"Velocities must be a 2 x N numpy ndarray of (v, omega) columns. Received {got}.")
        if velocities.shape[1] > n:
            _fail(f"Column count of velocities ({velocities.shape[1]}) must be <= number_of_robots ({n})")
        rows = np.atleast_1d(np.asarray(ids))
        if rows.dtype.kind not in "iu" or rows.ndim != 1 or rows.size != velocities.shape[1]:
            _fail(f"ids must be {velocities.shape[1]} integer robot ids, one per column of velocities. Received {ids!r}.")
        bad = sorted({int(i) for i in rows if not 0 <= i < n})
        if bad:
            _fail(f"Robot id(s) {bad} do not exist: ids must be between 0 and {n - 1}.")
        if not np.isfinite(velocities).all():
            _fail("Velocities must be finite numbers.")
        self._velocities[:, rows] = velocities

    def step(self) -> None:
        """Check the poses read and the commands set, then advance TIME_STEP."""
        if self._called_step_already:
            _fail("Make sure you call get_poses before calling step()!")
        self._called_step_already, self._checked_poses_already = True, False
        contacts = self._physics.contacts if self._physics is not None else \
            checks.nominal_contacts(self._poses, self._segments)
        checks.count_step(self._errors, self._poses, self._velocities, contacts)
        self._iteration += 1
        applied = threshold(self._velocities)
        for key, value in (("poses", self._poses), ("commands", self._velocities), ("applied", applied)):
            self._history[key].append(value.copy())
        if self._physics is not None:
            self._physics.step(applied)
            self._poses = self._physics.poses.copy()
            self._poses[2] = np.arctan2(np.sin(self._poses[2]), np.cos(self._poses[2]))
        else:
            self._euler.step(applied)
            self._poses = self._euler.poses.copy()
        self._sensors.update(self._poses, self._truth())

    def debug(self) -> None:
        """Print the end-of-script report and write the outputs (once)."""
        print(report.debug_text(self._errors, self._iteration))
        self.close()

    call_at_scripts_end = debug  # the older name

    def close(self) -> None:
        """Write the outputs to `out` (once) and close the viewer; the interpreter's exit calls it too."""
        if self._closed:
            return
        self._closed = True
        report.write(self.out, self._errors, self._iteration, self.plant_name, self._history)
        if self._physics is not None:
            self._physics.write(self.out, self.show_figure and self._physics.viewer is None,
                                report.summary_of(self._errors, self._iteration, self.plant_name))
            self._physics.close()
        atexit.unregister(self.close)

    def __enter__(self) -> Robotarium:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def errors(self) -> dict[str, int]:
        """The counts so far (keys of `checks.COUNTS`, those found)."""
        return dict(self._errors)

    # -- sensors --------------------------------------------------------------------------------
    def _truth(self) -> Any:
        return self._physics.truth() if self._physics is not None else self._euler.truth()

    def get_encoders(self) -> np.ndarray:
        """(2, N) int32 counts (left, right) since the start."""
        return np.int32(self._sensors.encoders)

    def get_accelerations(self) -> np.ndarray:
        return self._sensors.accelerations.copy()

    def get_gyros(self) -> np.ndarray:
        return self._sensors.gyros.copy()

    def get_magnetic_fields(self) -> np.ndarray:
        return self._sensors.magnetic_fields.copy()

    def get_orientations(self) -> np.ndarray:
        return self._sensors.orientations.copy()

    def get_distances(self) -> np.ndarray:
        return self._sensors.distances.copy()

    def get_distance_endpoints(self) -> np.ndarray:
        return self._sensors.endpoints.copy()
